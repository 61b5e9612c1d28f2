"""simulate (noise-free) -> calibrate -> corrected URDF vs the true robot on 100 new configurations.

For each robot it runs the CLI in a temporary folder and prints the worst camera-pose error of the
corrected URDF against the true robot, after the best constant base change (the gauge that
relative-pose and plate calibrations cannot see), and the worst relative-pose error (no gauge).

Usage: python scripts/corrected_urdf_check.py [--robots ur5,panda,space_arm] [--formulation plate]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from pinocal.cli import main as pinocal
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.robot import camera_pose, load_robot
from pinocal.report.validation import base_aligned_errors, pose_errors, relative_poses


def check(robot: str, formulation: str, folder: Path) -> str:
    data = folder / f"{robot}.csv"
    pinocal(["simulate", "--robot", robot, "--n-poses", "30", "--repetitions", "1", "--noise-mm",
             "0", "--noise-deg", "0", "--seed", "2", "--out", str(data)])
    out = folder / f"{robot}-cal"
    pinocal(["calibrate", "--robot", robot, "--data", str(data), "--formulation", formulation,
             "--out", str(out), "--quiet"])
    record = json.loads((out / "calibration.json").read_text())
    corrected = load_robot(out / record["corrected_urdf"], record["corrected_camera_frame"])
    nominal = load_robot(robot)
    model = GenericErrorModel(nominal)
    truth = json.loads((folder / f"{robot}.truth.json").read_text())["true_parameters"]
    true_robot = model.apply(model.vector(truth))
    rng = np.random.default_rng(11)
    qs = [rng.uniform(nominal.model.lowerPositionLimit, nominal.model.upperPositionLimit)
          for _ in range(100)]
    true = [camera_pose(true_robot, true_robot.model.createData(), q) for q in qs]
    cal = [camera_pose(corrected, corrected.model.createData(), q) for q in qs]
    position, orientation, _ = base_aligned_errors(true, cal)
    rel_p, rel_o = pose_errors(relative_poses(true), relative_poses(cal))
    n = len(record["identified"])
    return (f"{robot:10} {formulation:9} identified {n:2}: base-aligned max "
            f"{position.max() * 1e3:.2e} mm {orientation.max():.2e} rad; relative max "
            f"{rel_p.max() * 1e3:.2e} mm {rel_o.max():.2e} rad")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="ur5,panda,space_arm")
    parser.add_argument("--formulation", default="plate")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        for robot in args.robots.split(","):
            print(check(robot, args.formulation, Path(folder)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
