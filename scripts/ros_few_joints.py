"""Geometric compensation on an arm with fewer than 6 joints (so101 by default), no ROS needed.

Captures a plan on the virtual-time simulated arm (``pinocal.ros.simulated_arm.SimulatedLink``),
calibrates it, and compensates 10 held-out configurations in the pose mode (the least-squares
pose: refused, with its residual) and with ``position_only`` (the position reached, the orientation
left reported).

    python scripts/ros_few_joints.py [--robot so101] [--n-poses 15] [--seed 0]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from pinocal.cli import main
from pinocal.geometric_compensation import IkOptions, compensate_geometry, load_calibrated_arm
from pinocal.model.robot import load_robot
from pinocal.plan.planfile import write_plan
from pinocal.plan.self_collision import SelfCollision
from pinocal.ros.capture import CaptureOptions, capture
from pinocal.ros.matching import MatchOptions
from pinocal.ros.settle import SettleOptions
from pinocal.ros.simulated_arm import ArmSimulation, SimulatedLink, make_truth
from pinocal.simulation.camera import sample_reference_configurations


def run(name: str, n: int, seed: int) -> None:
    """Print the held-out error and both modes' residuals."""
    robot = load_robot(name)
    checker = SelfCollision(robot, np.random.default_rng(seed))
    candidates = sample_reference_configurations(robot, 6 * n, np.random.default_rng(seed + 1))
    qs = np.array([q for q in candidates if checker.free(q)][: n + 10])
    rng = np.random.default_rng(seed)
    arm = ArmSimulation(make_truth(robot, rng), np.zeros(robot.model.nq), rng)
    link = SimulatedLink(arm)
    options = dict(
        robot=name,
        observation="tool-in-tracker",
        repetitions=3,
        max_speed=20.0,
        min_duration=0.05,
        settle=SettleOptions(1e-4, 0.05, 2.0),
        match=MatchOptions(0.5, 0.05, 1.0),
        check_collisions=False,
    )
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        write_plan(t / "plan.csv", robot, qs[:n])
        write_plan(t / "hold.csv", robot, qs[n:])
        capture(CaptureOptions(t / "plan.csv", t / "data.csv", **options), link)  # type: ignore[arg-type]
        capture(CaptureOptions(t / "hold.csv", t / "hold_data.csv", **options), link)  # type: ignore[arg-type]
        argv = f"calibrate --robot {name} --observation tool-in-tracker --data {t}/data.csv"
        argv += f" --validate {t}/hold_data.csv --out {t}/cal -q"
        assert main(argv.split()) == 0
        calibrated = load_calibrated_arm(t / "cal")
    print(f"{name}: {robot.model.nv} joints, calibrated on {n} postures, 10 held out")
    for label, ik in (("pose", IkOptions()), ("position only", IkOptions(position_only=True))):
        r = compensate_geometry(calibrated, qs[n:], ik)
        print(
            f"  {label}: {int(r.ok.sum())} of 10 ok; position residual "
            f"{r.position_residuals.min() * 1e3:.3g}-{r.position_residuals.max() * 1e3:.3g} mm, "
            f"orientation {r.orientation_residuals.min() * 1e3:.3g}-"
            f"{r.orientation_residuals.max() * 1e3:.3g} mrad"
        )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="so101")
    parser.add_argument("--n-poses", type=int, default=15)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    run(args.robot, args.n_poses, args.seed)
