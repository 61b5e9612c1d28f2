"""Does ``pinocal check`` see a drift, and name it? (issue 29's "done when")

Simulated: an arm is calibrated once (40 configurations), then checked on ``--seeds`` sets of
8 planned check configurations (``pinocal plan --for check``) measured by the same sensor, the
fixed frame moved a little each time (5 mm, 0.5 deg: it is re-fitted), in three cases: no drift,
the measured frame's mount bumped 1 mm (x) and 0.2 deg (about x), one joint's zero moved
0.5 mrad. For each case: how often the verdict is "drifted" (the false-alarm rate for no drift),
and how often the likeliest cause is the right group (``mount``; ``offset <joint>``); the mean of
the χ² statistic over its degrees of freedom (1 if the band is right: an independent check).

Usage: python scripts/check_study.py [--seeds 200] [--robot ur5] [--observation KIND]
    [--noise-mm 0.8] [--noise-deg 0.1] [--repetitions 10] [--joint elbow_joint] [--level 0.01]
"""

from __future__ import annotations

import argparse
import logging
import time

import numpy as np
import pinocchio as pin

from pinocal.check.drift import drift_model
from pinocal.check.folder import CalibratedArm
from pinocal.check.job import check_measurements
from pinocal.check.plan import plan_check_set
from pinocal.fit.robust import RobustOptions
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.error_models.levels import level_model
from pinocal.model.robot import load_robot
from pinocal.plan.candidates import Setup, View, tracker_view
from pinocal.simulation.camera import NoiseModel, Plate
from pinocal.simulation.sensors import default_tracker
from pinocal.workflows.pipeline import place_plate, random_errors, run_calibration, simulate_dataset


def parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", type=int, default=200)
    p.add_argument("--robot", default="ur5")
    p.add_argument(
        "--observation", default="target-in-camera", choices=("target-in-camera", "tool-in-tracker")
    )
    p.add_argument("--noise-mm", type=float, default=0.8, help="per measurement [mm]")
    p.add_argument("--noise-deg", type=float, default=0.1, help="per measurement [deg]")
    p.add_argument("--repetitions", type=int, default=10, help="measurements per configuration")
    p.add_argument("--calibration-poses", type=int, default=40)
    p.add_argument("--n-poses", type=int, default=8, help="check configurations")
    p.add_argument("--joint", default="elbow_joint", help="the joint whose zero moves")
    p.add_argument("--level", type=float, default=0.01, help="the check's false-alarm level")
    p.add_argument("--seed", type=int, default=0, help="the arm, its calibration, the plan")
    return p.parse_args()


def drifts(model: GenericErrorModel, joint: str) -> dict[str, tuple[np.ndarray, str | None]]:
    """The three cases: the change of the generic errors, and the group a check should name."""
    names, frame = model.names, model.robot.camera_frame
    mount = np.zeros(model.size)
    mount[names.index(f"{frame}_mount.tx")] = 1e-3
    mount[names.index(f"{frame}_mount.rx")] = np.deg2rad(0.2)
    offsets = level_model(model.robot, "offsets")
    offset = offsets.T[:, offsets.names.index(f"{joint}.offset")] * 0.5e-3  # type: ignore[attr-defined]
    return {
        "none": (np.zeros(model.size), None),
        "mount 1 mm / 0.2 deg": (mount, "mount"),
        f"{joint} zero 0.5 mrad": (offset, f"offset {joint}"),
    }


def moved(frame: pin.SE3, rng: np.random.Generator) -> pin.SE3:
    """The fixed frame moved by ~5 mm and ~0.5 deg (the check re-fits it)."""
    twist = np.r_[rng.normal(0, 5e-3, 3), rng.normal(0, np.deg2rad(0.5), 3)]
    return frame * pin.exp6(twist)


def main() -> None:
    args = parse()
    logging.basicConfig(level=logging.ERROR)
    rng = np.random.default_rng(args.seed)
    robot = load_robot(args.robot)
    model = GenericErrorModel(robot)
    kind = args.observation
    noise = NoiseModel(args.noise_mm * 1e-3, float(np.deg2rad(args.noise_deg)))
    p_true = random_errors(model, rng, 1e-3, np.deg2rad(0.2))
    camera = kind == "target-in-camera"
    plate = place_plate(robot, rng) if camera else Plate(default_tracker(robot, rng))
    clock = time.perf_counter()
    data = simulate_dataset(
        model, p_true, plate, args.calibration_poses, args.repetitions, noise, rng, kind
    )
    cal = run_calibration(
        model,
        data.measurements(),
        "plate",
        "lm",
        noise,
        rng,
        observation=kind,
        robust=RobustOptions("off"),
    )
    arm = CalibratedArm.from_calibration(cal)
    drift = drift_model(arm)
    fit_s = time.perf_counter() - clock
    clock = time.perf_counter()
    view = View() if camera else tracker_view()
    setup = Setup(kind, plate.oMc, view)
    averaged = NoiseModel(
        noise.sigma_position / np.sqrt(args.repetitions),
        noise.sigma_angle / np.sqrt(args.repetitions),
    )
    calibrated_robot = model.apply(arm.p)
    plan = plan_check_set(calibrated_robot, setup, args.n_poses, rng, 2000, averaged, args.level)
    plan_s = time.perf_counter() - clock
    print(
        f"{args.robot}, {kind}, noise {args.noise_mm:g} mm / {args.noise_deg:g} deg per "
        f"measurement, {args.repetitions} repetitions; calibrated once on "
        f"{args.calibration_poses} configurations ({fit_s:.1f} s), check plan of "
        f"{args.n_poses} ({plan_s:.1f} s); {args.seeds} seeds per case, level {args.level:g}"
    )
    print(plan.words())
    print(
        f"{'case':28s} {'drifted':>9s} {'right group':>12s} {'mean T/dof':>10s}  "
        "most named groups   [s]"
    )
    for case, (delta, group) in drifts(model, args.joint).items():
        clock = time.perf_counter()
        verdicts, named, ratios = 0, {}, []
        for seed in range(args.seeds):
            r = np.random.default_rng(10_000 + seed)
            shifted = Plate(moved(plate.oMc, r))
            check = simulate_dataset(
                model, p_true + delta, shifted, 0, args.repetitions, noise, r, kind, qs=plan.qs
            )
            result = check_measurements(arm, check.measurements(), args.level, drift=drift)
            ratios.append(result.statistic / result.dof)
            if result.drifted:
                verdicts += 1
                name = result.cause.group if result.cause else "?"
                named[name] = named.get(name, 0) + 1
        right = named.get(group, 0) if group else None
        top = ", ".join(f"{k} {v}" for k, v in sorted(named.items(), key=lambda kv: -kv[1])[:3])
        right_words = "" if right is None else f"{right / args.seeds:.1%}"
        print(
            f"{case:28s} {verdicts / args.seeds:9.1%} {right_words:>12s} "
            f"{np.mean(ratios):10.3f}  {top or '-':18s} "
            f"{time.perf_counter() - clock:5.1f}"
        )


if __name__ == "__main__":
    main()
