"""Two chains with plain flags (issue 26.4): TIAGo's head camera sees a board in its hand.

A truth with one large joint offset (``--offset-deg`` on ``--joint``) and small generic errors
elsewhere, ``--n-poses`` postures of one measurement each with ``--noise-mm`` / ``--noise-deg``
per axis (a consumer depth camera's PnP); ``pinocal calibrate`` with plain flags (the default
ladder, compliance ``auto``, the noise estimated from the residual). Printed per seed: the exit
code, the fitted model, the estimated noise, the offset the fit gives that joint (its zero
offset where the fitted level has one) against the truth, the training residual, and the
aligned and relative views against the truth (20 reference configurations).

Usage: python scripts/two_chains_offset.py [--seeds 3] [--offset-deg 8] [--noise-mm 15]
[--flags '--tolerance-deg 20']
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin

from pinocal.cli import main
from pinocal.model.robot import load_robot
from pinocal.observations.datafile import write_measurements
from pinocal.simulation.camera import NoiseModel, Plate
from pinocal.workflows.pipeline import make_error_model, random_errors, simulate_dataset

CAMERA, TARGET = "xtion_rgb_optical_frame", "arm_tool_link"
#: A board pose in arm_tool_link that the head camera sees (tests/test_two_chains.py).
BOARD = (0.0, 0.0, 0.0, 1.619, 0.0, -1.716)


def simulate(folder: Path, args: argparse.Namespace, seed: int) -> tuple[Path, float]:
    """The data file of one seed, and the true offset [rad]."""
    robot = load_robot("tiago", CAMERA, target_frame=TARGET)
    model, offsets = make_error_model(robot, "generic"), make_error_model(robot, "offsets")
    rng = np.random.default_rng(seed)
    p = random_errors(model, rng, 0.5e-3, np.deg2rad(0.1))
    offset = np.deg2rad(args.offset_deg)
    big = offsets.zeros()
    big[offsets.names.index(f"{args.joint}.offset")] = offset
    p = p + offsets.to_generic(big)  # the joint's zero offset, in the generic parameters
    truth = {"true_parameters": dict(zip(model.names, map(float, p), strict=True))}
    (folder / f"seed{seed}.truth.json").write_text(json.dumps(truth))
    board = Plate(pin.SE3(pin.rpy.rpyToMatrix(*BOARD[3:]), np.array(BOARD[:3])))
    noise = NoiseModel(args.noise_mm * 1e-3, float(np.deg2rad(args.noise_deg)))
    data = simulate_dataset(model, p, board, args.n_poses, 1, noise, rng)
    path = folder / f"seed{seed}.csv"
    write_measurements(path, data.qs, data.raw, robot)
    return path, offset


def fitted_offset(record: dict, joint: str) -> tuple[float, float | None]:
    """The zero offset [rad] the fit gives the joint, and its standard error."""
    for name in (f"{joint}.offset",):
        if name in record["parameters"]:
            return record["parameters"][name], record["standard_errors"].get(name)
    return float("nan"), None


def main_(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--joint", default="arm_2_joint")
    parser.add_argument("--offset-deg", type=float, default=8.0)
    parser.add_argument("--n-poses", type=int, default=20)
    parser.add_argument("--noise-mm", type=float, default=15.0)
    parser.add_argument("--noise-deg", type=float, default=1.5)
    parser.add_argument(
        "--flags", default="", help="more calibrate flags, e.g. '--tolerance-deg 20' (quoted)"
    )
    args = parser.parse_args(argv)
    flags = ["--robot", "tiago", "--frame", CAMERA, "--target-frame", TARGET, "-q", "--no-report"]
    flags += args.flags.split()
    print(
        f"TIAGo head camera -> board in {TARGET}: {args.offset_deg:g} deg on {args.joint}, "
        f"{args.n_poses} postures x 1, noise {args.noise_mm:g} mm, {args.noise_deg:g} deg"
    )
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.seeds):
            data, truth = simulate(Path(tmp), args, seed)
            out = Path(tmp) / f"out{seed}"
            truth_file = str(data.with_suffix(".truth.json"))
            code = main(
                ["calibrate", *flags, "--data", str(data), "--truth", truth_file, "--out", str(out)]
            )
            record = json.loads((out / "calibration.json").read_text())
            value, se = fitted_offset(record, args.joint)
            noise = record["noise"]
            fit = record["fit"]["residuals"]
            errors = record["truth_comparison"]["errors"]
            label = record["error_model"] + (" + compliance" if record["compliance"] else "")
            print(
                f"seed {seed}: exit {code}, {label}; noise {noise['sigma_position_mm']:.3g} mm, "
                f"{noise['sigma_angle_deg']:.3g} deg; {args.joint} offset "
                f"{np.rad2deg(value):.3f} deg"
                + (f" ± {np.rad2deg(se):.3f}" if se else "")
                + f" (truth {np.rad2deg(truth):.3f}); training position RMS "
                f"{fit['nominal']['position_rms_mm']:.2f} -> "
                f"{fit['calibrated']['position_rms_mm']:.2f} mm; against the truth "
                + ", ".join(
                    f"{view} {errors['nominal'][view]['position_rms_mm']:.2f} -> "
                    f"{errors['identified'][view]['position_rms_mm']:.2f} mm"
                    for view in ("aligned", "relative")
                )
            )
    return 0


if __name__ == "__main__":
    sys.exit(main_())
