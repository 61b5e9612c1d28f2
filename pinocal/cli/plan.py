"""The ``plan`` subcommand: which configurations to record, written as a plan file and plan.json."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
from typing import TYPE_CHECKING

from pinocal.cli.arguments import (
    DeprecatedAlias,
    add_error_model,
    add_force,
    add_out,
    add_quiet,
    add_robot_arguments,
    add_seed,
    add_target_arguments,
    check_outputs,
    numbers,
)
from pinocal.exceptions import InvalidInput

if TYPE_CHECKING:  # numpy and pinocchio load when plan runs, not for --help
    import numpy as np

log = logging.getLogger("pinocal")
KIND_CHOICES = ("target-in-camera", "tool-in-tracker", "point-in-tracker")
#: The levels a plan can be made for (``auto`` needs data to choose: calibrate only).
ERROR_MODELS = ("frames", "offsets", "dh", "generic")


def markers(text: str) -> np.ndarray:
    """Parse ``x,y,z;x,y,z;...`` marker positions in the measured frame [m]."""
    import numpy as np

    return np.array([numbers(3)(part) for part in text.split(";") if part.strip()])


def floor(text: str) -> float | None:
    """Parse the floor height [m], or ``none``."""
    if text.strip().lower() == "none":
        return None
    value = numbers(1)(text)[0]
    return float(value)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``plan``."""
    p = sub.add_parser("plan", help="plan the calibration configurations: safe and informative")
    add_robot_arguments(p)
    add_target_arguments(p)
    add_error_model(p, ERROR_MODELS)
    p.add_argument("--observation", default="target-in-camera", choices=KIND_CHOICES)
    p.add_argument(
        "--plate",
        type=numbers(6),
        metavar="X,Y,Z,R,P,Y",
        help="target (or tracker) pose in the base [m, rad] (default: chosen automatically)",
    )
    p.add_argument(
        "--marker-positions",
        "--markers",
        dest="marker_positions",
        action=DeprecatedAlias,
        old=("--markers",),
        type=markers,
        default="0,0,0",  # a string default goes through type=markers: no numpy at import
        metavar="X,Y,Z;...",
        help="point-in-tracker: marker positions in the measured frame [m] (default 0,0,0); "
        "--markers is a deprecated alias",
    )
    p.add_argument("--n-poses", type=int, default=20, help="configurations to plan (default 20)")
    p.add_argument(
        "--for",
        dest="purpose",
        choices=("calibration", "check"),
        default="calibration",
        help="calibration (default), or check: a short set for pinocal check, most sensitive "
        "to a bumped mount and moved joint zeros (8 is typical)",
    )
    add_seed(p, "the candidates, the fixed frame and the random set compared with")
    p.add_argument(
        "--criterion",
        default="pose",
        choices=("D", "E", "A", "pose"),
        help="pose (default): the predicted mean squared held-out position error in the "
        "sensor's frame [mm^2] at uniformly sampled safe visible configurations held apart; or "
        "D (log det), E (smallest eigenvalue, O1^2), A (sum of variances) of the information of "
        "the scaled parameters (dimensionless)",
    )
    p.add_argument("--candidates", type=int, default=5000, help="candidate pool (default 5000)")
    p.add_argument("--fov", type=float, help="full view-cone angle [deg] (camera 60, tracker 90)")
    p.add_argument(
        "--range",
        type=numbers(2),
        metavar="MIN,MAX",
        help="distance range of the seen points [m] (camera 0.3,1.5; tracker 0.5,far side)",
    )
    p.add_argument("--max-tilt", type=float, help="largest target tilt [deg] (60; tracker 80)")
    p.add_argument(
        "--floor", type=floor, default=0.0, help="floor height in the base [m], or none (default 0)"
    )
    p.add_argument("--existing", type=Path, help="measurement or plan file to add to")
    p.add_argument("--noise-mm", type=float, default=0.8, help="sensor position noise [mm]")
    p.add_argument("--noise-deg", type=float, default=0.1, help="sensor angle noise [deg]")
    add_out(p, "plan CSV to write; <stem>.json and the report <stem>.html go beside it")
    p.add_argument(
        "--error-curve",
        action="store_true",
        help="also plan 10, 15, 20, 30, 40 configurations and plot the predicted error against N "
        "for planned and random sets in plan.html (about 20 s)",
    )
    add_force(p)
    add_quiet(p)
    p.set_defaults(run=run_plan)


def json_path(out: Path) -> Path:
    """Where ``plan`` writes its record: ``<stem>.json`` beside the plan CSV."""
    return out.with_name(out.stem + ".json")


def output_paths(out: Path, error_curve: bool = False) -> list[Path]:
    """Every file ``plan --out OUT`` writes: the plan, its record, its report (and figure)."""
    paths = [out, json_path(out), out.with_name(out.stem + ".html")]
    return paths + ([out.with_name(out.stem + "_error_curve.png")] if error_curve else [])


def _setup(args: argparse.Namespace, robot, rng: np.random.Generator):  # noqa: ANN001, ANN202
    import numpy as np
    import pinocchio as pin

    from pinocal.plan.candidates import Setup, View, tracker_view
    from pinocal.plan.plan import default_fixed_frame

    camera = args.observation == "target-in-camera"
    defaults = View() if camera else tracker_view()
    if args.plate is not None:
        oMt = pin.SE3(pin.rpy.rpyToMatrix(*args.plate[3:]), args.plate[:3])
        far = defaults.max_range
    else:
        oMt, far = default_fixed_frame(robot, args.observation, rng)
        far = defaults.max_range if camera else far
    low, high = args.range if args.range is not None else (defaults.min_range, far)
    view = View(
        fov=np.deg2rad(args.fov) if args.fov is not None else defaults.fov,
        min_range=float(low),
        max_range=float(high),
        max_tilt=np.deg2rad(args.max_tilt) if args.max_tilt is not None else defaults.max_tilt,
    )
    return Setup(args.observation, oMt, view, markers=args.marker_positions, floor=args.floor)


def run_plan(args: argparse.Namespace) -> int:
    """``pinocal plan``: plan.csv (pose + joint columns, in visiting order) and plan.json."""
    import numpy as np

    from pinocal.io import labelled_pose, write_json_atomic
    from pinocal.model.error_models.by_name import make_error_model
    from pinocal.model.robot import load_robot
    from pinocal.plan.plan import plan_calibration, plan_record
    from pinocal.plan.planfile import read_plan, write_plan
    from pinocal.simulation.camera import NoiseModel

    if args.purpose == "check":
        return run_check_plan(args)
    record_path = json_path(args.out)
    check_outputs(output_paths(args.out, args.error_curve), args.force)
    if args.noise_mm <= 0 or args.noise_deg <= 0:
        raise InvalidInput("--noise-mm and --noise-deg must be > 0 to plan")
    robot = load_robot(
        args.robot or args.urdf,
        args.camera_frame,
        args.camera_offset,
        args.target_frame,
        args.target_offset,
    )
    model = make_error_model(robot, args.error_model)
    rng = np.random.default_rng(args.seed)
    setup = _setup(args, robot, rng)
    existing = read_plan(args.existing, robot) if args.existing else None
    noise = NoiseModel(args.noise_mm * 1e-3, float(np.deg2rad(args.noise_deg)))
    plan = plan_calibration(
        model, setup, args.n_poses, rng, args.criterion, args.candidates, existing, noise
    )
    record = plan_record(plan, model)
    if args.error_curve:  # planned and random sets of 10..40 configurations: slow (~20 s)
        from pinocal.report.plan_curve import error_curve

        curve_rng = np.random.default_rng(args.seed + 1)
        record["error_curve"] = error_curve(model, setup, curve_rng, args.criterion, noise)
    record.update(
        robot=robot.name,
        urdf=str(args.urdf) if args.urdf else None,
        offset=None if args.camera_offset is None else [float(v) for v in args.camera_offset],
        measured_frame=robot.camera_frame,
        offset_frame=None if args.camera_offset is None else _offset_frame(robot),
        target_frame=args.target_frame,  # a target on the robot: fixed_frame_pose is in it
        target_offset=None
        if args.target_offset is None
        else [float(v) for v in args.target_offset],
        fixed_frame_pose=labelled_pose(setup.oMt),
        seed=args.seed,
        existing=str(args.existing) if args.existing else None,
        noise={"sigma_position_mm": args.noise_mm, "sigma_angle_deg": args.noise_deg},
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_plan(args.out, robot, plan.qs)
    write_json_atomic(record_path, record)
    from pinocal.report.html import write_plan_report

    report = write_plan_report(args.out, record)
    if not args.quiet:
        print(summary(record))
        print(f"plan report: {report}")
        print(f"wrote {len(plan.qs)} configurations to {args.out}; predictions in {record_path}")
    return 0


def _offset_frame(robot) -> str:  # noqa: ANN001
    """The frame of the URDF that carries the measured frame added at ``--offset``."""
    return robot.model.frames[robot.model.frames[robot.camera_frame_id].parentFrame].name


def run_check_plan(args: argparse.Namespace) -> int:
    """``pinocal plan --for check``: the check set (CSV) and its predicted power (JSON)."""
    import numpy as np

    from pinocal.check.plan import plan_check_set
    from pinocal.io import labelled_pose, write_json_atomic
    from pinocal.model.robot import load_robot
    from pinocal.plan.planfile import write_plan
    from pinocal.simulation.camera import NoiseModel

    record_path = json_path(args.out)
    check_outputs([args.out, record_path], args.force)
    if args.noise_mm <= 0 or args.noise_deg <= 0:
        raise InvalidInput("--noise-mm and --noise-deg must be > 0 to plan")
    robot = load_robot(args.robot or args.urdf, args.camera_frame, args.camera_offset)
    rng = np.random.default_rng(args.seed)
    setup = _setup(args, robot, rng)
    noise = NoiseModel(args.noise_mm * 1e-3, float(np.deg2rad(args.noise_deg)))
    plan = plan_check_set(robot, setup, args.n_poses, rng, min(args.candidates, 2000), noise)
    record = {
        **plan.as_dict(),
        "robot": robot.name,
        "observation": args.observation,
        "measured_frame": robot.camera_frame,
        "fixed_frame_pose": labelled_pose(setup.oMt),
        "noise": {"sigma_position_mm": args.noise_mm, "sigma_angle_deg": args.noise_deg},
        "seed": args.seed,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_plan(args.out, robot, plan.qs)
    write_json_atomic(record_path, record)
    if not args.quiet:
        print(plan.words())
        print(f"wrote {len(plan.qs)} configurations to {args.out}; predictions in {record_path}")
    return 0


def summary(record: dict) -> str:
    """Plan against random: criterion and predicted pose error."""
    from pinocal.plan.criteria import criterion_value, criterion_words

    p, r, name = record["planned"], record["random"], record["criterion"]
    pe, re = p["predicted_pose_error"], r["predicted_pose_error"]
    return "\n".join(
        [
            f"{record['robot']}: {record['n_poses']} planned configurations "
            f"({record['observation']}, criterion {record['criterion']}, "
            f"{len(record['identified'])} identified parameters, "
            f"{record['n_candidates']} candidates)",
            f"criterion {criterion_words(name)}: planned "
            f"{criterion_value(name, p['criterion'])}, random "
            f"{criterion_value(name, r['criterion'])}; O1 (smallest singular value of "
            f"the scaled Jacobian, dimensionless) {p['o1']:.3g} vs {r['o1']:.3g}",
            f"predicted RMS pose error of the measured frame: planned {pe['position_rms_mm']:.3f} "
            f"mm, {pe['orientation_rms_mrad']:.3f} mrad; random {re['position_rms_mm']:.3f} mm, "
            f"{re['orientation_rms_mrad']:.3f} mrad",
            f"predicted held-out position error in view (sensor frame): planned "
            f"{p['predicted_held_out_error']['position_rms_mm']:.3f} mm, random "
            f"{r['predicted_held_out_error']['position_rms_mm']:.3f} mm",
        ]
    )
