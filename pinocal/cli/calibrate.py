"""The ``simulate`` and ``calibrate`` subcommands of the CLI."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from pinocal.cli import arguments
from pinocal.cli.arguments import vector6
from pinocal.cli.options import DEFAULT_NOISE_DEG, DEFAULT_NOISE_MM, payload_of
from pinocal.cli.options import noise_of as _noise
from pinocal.cli.options import robot_of as _robot
from pinocal.cli.options import robot_record as _robot_info
from pinocal.exceptions import InvalidInput

if TYPE_CHECKING:  # numpy and pinocchio load when a subcommand runs, not for --help
    import numpy as np

log = logging.getLogger("pinocal")
OBSERVATIONS = ("target-in-camera", "tool-in-tracker", "point-in-tracker", "pixels")


def _add_robot_arguments(parser: argparse.ArgumentParser) -> None:
    arguments.add_robot_arguments(parser)
    arguments.add_target_arguments(parser)
    parser.add_argument(
        "--observation",
        default="target-in-camera",
        choices=OBSERVATIONS,
        help="what a row measures: target-in-camera (target pose seen by a camera on the arm, "
        "default), tool-in-tracker (measured frame's pose in a fixed tracker), point-in-tracker "
        "(marker positions in a fixed tracker; columns point, x, y, z), pixels (target points in "
        "the image of a camera on the arm; columns point, u, v; needs --target, --intrinsics)",
    )
    parser.add_argument(
        "--error-model",
        default="generic",
        choices=("frames", "offsets", "dh", "generic", "auto"),
        help="how much to calibrate: frames (measured-frame mount only), offsets (+ joint zero "
        "offsets), dh (+ D-H lengths and twists of each axis pair; the space arm: the paper's "
        "table), generic (6-D error per joint placement; simulate's default), auto (calibrate's "
        "default: the model of the ladder with the lowest held-out error, by leave-one-"
        "configuration-out errors, or --cv K folds, or the --validate sessions)",
    )


def _add_noise_arguments(parser: argparse.ArgumentParser, estimated: bool) -> None:
    """``--noise-mm`` and ``--noise-deg`` of the sensor, whatever its kind; ``estimated``: without
    them, calibrate estimates the noise (data without repetitions) or assumes the default (data
    with repetitions)."""
    how = (
        "default: estimated from the fit's residual if no configuration is measured twice, "
        "else {} assumed and tested"
        if estimated
        else "default {}"
    )
    parser.add_argument(
        "--noise-mm",
        type=float,
        default=None if estimated else DEFAULT_NOISE_MM,
        metavar="MM",
        help="sensor position noise sigma per axis [mm]: of the measured pose (camera or tracker) "
        f"or of each marker position; pixels: --sigma-px ({how.format(DEFAULT_NOISE_MM)})",
    )
    parser.add_argument(
        "--noise-deg",
        type=float,
        default=None if estimated else DEFAULT_NOISE_DEG,
        metavar="DEG",
        help="sensor angle noise sigma per rpy angle [deg] of a measured pose (target-in-camera, "
        f"tool-in-tracker; the point and pixel kinds measure no angle) "
        f"({how.format(DEFAULT_NOISE_DEG)})",
    )


def _add_tolerance_arguments(parser: argparse.ArgumentParser) -> None:
    """``--tolerance-mm`` and ``--tolerance-deg`` (:class:`pinocal.fit.precision.Tolerance`)."""
    parser.add_argument(
        "--tolerance-mm",
        type=float,
        default=5.0,
        metavar="MM",
        help="what a length error of the arm could plausibly be [mm] (default 5): a parameter "
        "the data determine worse (standard error at the noise) is not estimated, and an "
        "estimate beyond 10 tolerances is refused",
    )
    parser.add_argument(
        "--tolerance-deg",
        type=float,
        default=0.5,
        metavar="DEG",
        help="the same for an angle error [deg] (default 0.5)",
    )


def _add_payload_arguments(parser: argparse.ArgumentParser) -> None:
    """``--payload-kg`` and ``--payload-com``: a known body on the measured frame, whose weight
    the joints carry (:class:`pinocal.model.error_models.compliance.Payload`)."""
    parser.add_argument(
        "--payload-kg",
        type=float,
        metavar="M",
        help="mass of a payload carried by the measured frame (tool, camera, marker body) [kg], "
        "added to the URDF's inertias for the joints' gravity torques (joint compliance)",
    )
    parser.add_argument(
        "--payload-com",
        type=arguments.numbers(3, "x,y,z"),
        metavar="X,Y,Z",
        help="its centre of mass in the measured frame [m] (default 0,0,0; needs --payload-kg)",
    )


def add_parsers(sub: argparse._SubParsersAction) -> None:
    """Register ``simulate`` and ``calibrate``."""
    sim = sub.add_parser("simulate", help="write a simulated measurement file (and its truth)")
    _add_robot_arguments(sim)
    sim.add_argument(
        "--n-poses", type=int, default=40, help="calibration configurations (default 40)"
    )
    sim.add_argument(
        "--repetitions", type=int, default=10, help="measurements per configuration (default 10)"
    )
    _add_noise_arguments(sim, estimated=False)
    _pixels().add_arguments(sim, simulate=True)
    sim.add_argument(
        "--error-mm",
        type=float,
        default=1.0,
        help="sigma of the injected length errors [mm] (default 1)",
    )
    sim.add_argument(
        "--error-deg",
        type=float,
        default=0.2,
        help="sigma of the injected angle errors [deg] (default 0.2)",
    )
    sim.add_argument(
        "--plate",
        "--fixed-frame",
        dest="plate",
        type=vector6,
        metavar="X,Y,Z,R,P,Y",
        help="target (camera kinds) or tracker (tracker kinds) pose in the base "
        "(default: chosen automatically)",
    )
    sim.add_argument(
        "--plan",
        type=Path,
        metavar="PLAN.csv",
        help="simulate at the configurations of a 'pinocal plan' file (overrides --n-poses); "
        "use the --plate it was planned with",
    )
    sim.add_argument(
        "--n-markers",
        "--markers",
        dest="n_markers",
        action=arguments.DeprecatedAlias,
        old=("--markers",),
        type=int,
        default=3,
        metavar="N",
        help="point-in-tracker: number of markers on the measured frame (default 3); --markers "
        "is a deprecated alias",
    )
    sim.add_argument(
        "--mount-error-deg",
        type=float,
        default=None,
        metavar="DEG",
        help="rotate the true mount of the measured frame by DEG about its x axis (a mount known "
        "only roughly)",
    )
    sim.add_argument(
        "--holdout",
        type=int,
        default=0,
        metavar="N",
        help="also write N held-out configurations of the same robot to <stem>.holdout.csv",
    )
    truth_bend = sim.add_mutually_exclusive_group()
    truth_bend.add_argument(
        "--compliance-scale",
        type=float,
        metavar="K",
        help="inject joint compliance under gravity: each joint's of about K mrad RMS deflection "
        "over the joint range (drawn in [0.5 K, 1.5 K]; K = 1: the order of a geared arm under "
        "its own weight)",
    )
    truth_bend.add_argument(
        "--compliance",
        type=Path,
        metavar="FILE",
        help='inject this joint compliance: JSON {"<joint>": c [rad/(N m) or m/N], ...} or a '
        "calibration.json's compliance block (joints not named are rigid)",
    )
    _add_payload_arguments(sim)
    arguments.add_seed(sim, "the injected errors, the configurations and the noise")
    arguments.add_out(sim, "measurement CSV to write; the truth goes to <stem>.truth.json")
    arguments.add_force(sim)
    arguments.add_quiet(sim)
    sim.set_defaults(run=run_simulate)

    cal = sub.add_parser("calibrate", help="identify the geometric errors from a measurement file")
    _add_robot_arguments(cal)
    cal.add_argument(
        "--data",
        type=Path,
        required=True,
        help="measurement CSV (pose, joints, x,y,z,qx,qy,qz,qw; point-in-tracker: pose, joints, "
        "point, x,y,z)",
    )
    cal.add_argument(
        "--start",
        default="hand-eye",
        choices=("hand-eye", "nominal"),
        help="starting mount: from a closed-form hand-eye solution of the data (default) or the "
        "nominal one",
    )
    cal.add_argument(
        "--method",
        default="lm",
        choices=("lm", "pso", "pso+lm"),
        help="solver: lm (Levenberg-Marquardt, default), pso (the paper's particle swarm; needs "
        "--robust off), pso+lm (PSO, then LM from its best particle)",
    )
    cal.add_argument(
        "--formulation",
        default="plate",
        choices=("adjacent", "all-pairs", "plate"),
        help="residuals: absolute, with the fixed frame's pose estimated (the target's, or the "
        "tracker's; default plate), or relative poses of adjacent configurations (the paper's) "
        "or of all pairs (target-in-camera only)",
    )
    cal.add_argument(
        "--validate",
        type=Path,
        nargs="+",
        metavar="FILE",
        help="held-out measurement CSV(s) of the same kind (one or several sessions), judged "
        "with the fixed frames of the fit; also tabulates every error-model level",
    )
    cal.add_argument(
        "--cv",
        type=int,
        metavar="K",
        help="K-fold cross-validation over the configurations (seeded by --seed): held-out "
        "errors of every error-model level (and prior) in calibration.json and the report",
    )
    cal.add_argument(
        "--prior-mm",
        type=float,
        metavar="MM",
        help="Gaussian tolerance of every length error of the arm [mm] (MAP fit; not the mount)",
    )
    cal.add_argument(
        "--prior-deg",
        type=float,
        metavar="DEG",
        help="Gaussian tolerance of every angle error of the arm [deg] (MAP fit; not the mount)",
    )
    cal.add_argument(
        "--prior",
        type=Path,
        metavar="FILE",
        help='per-parameter tolerances, JSON {"<parameter>": mm or deg} (instead of --prior-mm '
        "and --prior-deg)",
    )
    cal.add_argument(
        "--truth", type=Path, help="truth file written by 'pinocal simulate' (for reports)"
    )
    _add_noise_arguments(cal, estimated=True)
    _add_tolerance_arguments(cal)
    cal.add_argument(
        "--repair-flips",
        action="store_true",
        help="give each cluster of rows measured in one other frame (a relabelled marker body, a "
        "symmetric board seen turned, a body redefined mid-run) its own measured-frame "
        "transform, so that its rows count again (the clusters are always reported)",
    )
    _pixels().add_arguments(cal, simulate=False)
    cal.add_argument(
        "--robust",
        default="huber",
        choices=("off", "huber", "cauchy"),
        help="robust loss against gross errors (flipped target poses, joints logged while "
        "moving): huber (default: no change on clean data), cauchy (rejects them outright), or "
        "off (plain least squares; the only choice with --method pso, which minimises the plain "
        "cost); down-weighted measurements are listed in calibration.json",
    )
    cal.add_argument(
        "--robust-threshold",
        type=float,
        default=3.0,
        metavar="U",
        help="residual beyond which a measurement is down-weighted, in noise units (RMS "
        "standard deviations of the assumed noise; default 3)",
    )
    cal.add_argument(
        "--scale-errors",
        action="store_true",
        help="scale the standard errors and predicted errors by the fitted residual "
        "(residual_scale), for a noise assumption that is only roughly right",
    )
    cal.add_argument(
        "--compliance",
        default="auto",
        choices=("auto", "on", "off"),
        help="joint compliance under gravity (q' = q + c * tau_g(q), from the URDF's inertias): "
        "auto (default: a rung of --error-model auto's ladder, taken only where the held-out "
        "error is lower by more than the 2%% tie rule), on (on the chosen or given level), off",
    )
    _add_payload_arguments(cal)
    arguments.add_seed(cal, "PSO and the --cv folds")
    cal.add_argument(
        "--max-iterations",
        type=int,
        help="iteration budget of the solver (default: LM 100, PSO 500)",
    )
    arguments.add_out(cal, "output folder (calibration.json, the corrected URDF, report.html)")
    arguments.add_force(cal)
    arguments.add_quiet(cal)
    cal.add_argument(
        "--no-report",
        action="store_true",
        help="write no report.html and no figures (calibration.json, URDF and timing.json only)",
    )
    cal.set_defaults(run=run_calibrate, error_model="auto")


def _pixels():  # noqa: ANN202
    """The pixels kind's CLI module (imported when used)."""
    from pinocal.cli import pixels

    return pixels


def truth_path(data: Path) -> Path:
    """Where ``simulate`` puts the truth of a data file: ``<stem>.truth.json`` beside it."""
    return data.with_name(data.stem + ".truth.json")


def holdout_path(data: Path) -> Path:
    """Where ``simulate --holdout`` puts held-out measurements: ``<stem>.holdout.csv``."""
    return data.with_name(data.stem + ".holdout.csv")


def run_simulate(args: argparse.Namespace) -> int:
    """``pinocal simulate``: a measurement file of a robot with random (or the paper's) errors."""
    import numpy as np
    import pinocchio as pin

    from pinocal.io import (
        check_output_dir,
        labelled_pose,
        pose_from_record,
        write_json_atomic,
        write_text_atomic,
    )
    from pinocal.observations.datafile import format_measurements, format_points
    from pinocal.simulation.camera import Plate
    from pinocal.simulation.scenario import paper_scenario
    from pinocal.simulation.sensors import default_tracker, random_markers
    from pinocal.workflows.pipeline import (
        make_error_model,
        place_plate,
        random_errors,
        simulate_dataset,
    )

    truth, holdout = truth_path(args.out), holdout_path(args.out)
    arguments.check_outputs((args.out, truth, holdout) if args.holdout else (args.out, truth),
                            args.force)  # fmt: skip
    if args.observation == "pixels" and args.images is not None:
        check_output_dir(args.images, args.force)  # rendered images and joints.csv
    if args.repetitions < 1:
        raise InvalidInput(f"--repetitions must be at least 1, got {args.repetitions}")
    robot = _robot(args)
    model = make_error_model(robot, args.error_model)
    rng = np.random.default_rng(args.seed)
    if args.error_model == "auto":
        raise InvalidInput("--error-model auto is for calibrate; simulate needs a level")
    if args.error_model == "dh" and robot.name == "space_arm":
        p_true = paper_scenario().p_true
    else:
        p_true = random_errors(model, rng, args.error_mm * 1e-3, np.deg2rad(args.error_deg))
    p_true = _with_mount_error(model, p_true, args.mount_error_deg)
    model, p_true = _with_compliance(args, model, p_true, rng)
    kind = args.observation
    if args.plate is not None:
        plate = Plate(pin.SE3(pin.rpy.rpyToMatrix(*args.plate[3:]), args.plate[:3]))
    elif robot.target_frame is not None and args.target_offset is not None:
        plate = Plate(pin.SE3.Identity())  # the board at the frame --target-offset added
    elif kind in ("target-in-camera", "pixels"):
        plate = place_plate(robot, rng)
    else:
        plate = Plate(default_tracker(robot, rng))
    markers = random_markers(args.n_markers, rng) if kind == "point-in-tracker" else None
    noise = _noise(args)

    planned = None
    if args.plan is not None:
        from pinocal.plan.planfile import read_plan

        planned = read_plan(args.plan, robot)
        args.n_poses = len(planned)
        record = args.plan.with_name(args.plan.stem + ".json")  # written by 'pinocal plan'
        if args.plate is None and record.is_file():
            fixed = json.loads(record.read_text()).get("fixed_frame_pose")
            if fixed is not None:  # the target or tracker the plan was made for
                plate = Plate(pose_from_record(fixed, f"{record}: fixed_frame_pose"))

    free = None  # a target on the robot: the arm holding it must not pass through the body
    if robot.target_frame is not None and kind == "target-in-camera":
        from pinocal.plan.self_collision import SelfCollision

        free = SelfCollision(robot, rng).free

    def dataset(n: int, qs=None):  # noqa: ANN001, ANN202
        return simulate_dataset(
            model, p_true, plate, n, args.repetitions, noise, rng, kind, markers, qs, free
        )

    def text(data) -> str:  # noqa: ANN001
        if kind == "point-in-tracker":
            return format_points(data.qs, data.raw, robot)
        return format_measurements(data.qs, data.raw, robot)

    args.out.parent.mkdir(parents=True, exist_ok=True)
    camera_extra: dict = {}
    if kind == "pixels":  # samples its own configurations: the whole board in the image
        true = model.apply(p_true)
        camera_extra = _pixels().simulate(args, true, robot, plate, rng, planned, holdout)
    else:
        write_text_atomic(args.out, text(dataset(args.n_poses, planned)))
        if args.holdout:
            write_text_atomic(holdout, text(dataset(args.holdout)))
    if args.holdout and not args.quiet:
        print(f"wrote {args.holdout} held-out configurations to {holdout}")
    fixed = plate.oMc  # a target on the robot: its pose in the link that carries it
    if robot.target_frame is not None:
        from pinocal.model.robot import target_in_link

        fixed = target_in_link(robot, plate.oMc)
        if "target_pose" in camera_extra:  # the pixels kind's board frame, in the link too
            board = pose_from_record(camera_extra["target_pose"], "target_pose")
            camera_extra["target_pose"] = labelled_pose(target_in_link(robot, board))
    write_json_atomic(
        truth,
        {
            "robot": _robot_info(args, robot, truth.parent),
            **_truth_parameters(model, p_true, args.error_model),
            "observation": kind,
            "plate_pose": [float(v) for v in pin.SE3ToXYZQUAT(fixed)],
            "fixed_frame_pose": labelled_pose(fixed),
            "compliance": _truth_compliance(model, p_true),
            "markers": None if markers is None else markers.tolist(),
            **camera_extra,
            "noise": {"sigma_position_mm": args.noise_mm, "sigma_angle_deg": args.noise_deg},
            "n_poses": args.n_poses,
            "repetitions": args.repetitions,
            "seed": args.seed,
        },
    )
    log.info("wrote %s and %s", args.out, truth)
    if not args.quiet:
        n = f"{args.n_poses} x {args.repetitions}"
        print(f"wrote {n} measurements to {args.out}; truth in {truth}")
    return 0


def _with_compliance(args: argparse.Namespace, model, p_true: np.ndarray, rng):  # noqa: ANN001, ANN202
    """(model, p_true) with the joint compliance of ``--compliance-scale`` or ``--compliance``
    (and the payload) appended; unchanged without either."""
    import numpy as np

    from pinocal.model.error_models.compliance import CompliantErrorModel
    from pinocal.simulation.compliance import inject_compliance

    payload = payload_of(args)
    if args.compliance_scale is None and args.compliance is None:
        if payload is not None:
            raise InvalidInput("--payload-kg needs --compliance-scale or --compliance")
        return model, p_true
    if args.observation == "pixels":
        raise InvalidInput("simulated compliance is for the pose and point kinds, not pixels")
    if args.compliance_scale is not None:
        if not args.compliance_scale >= 0:
            raise InvalidInput(f"--compliance-scale must be >= 0, got {args.compliance_scale}")
        return inject_compliance(model, p_true, rng, args.compliance_scale, payload)
    bent = CompliantErrorModel(model, payload)
    return bent, np.concatenate([p_true, _read_compliance(args.compliance, bent)])


def _read_compliance(path: Path, model) -> np.ndarray:  # noqa: ANN001
    """The compliance of each of ``model``'s joints from a ``--compliance`` file."""
    import numpy as np

    from pinocal.compliance import read_compliance_record
    from pinocal.io import read_text_file

    try:
        record = json.loads(read_text_file(path, "compliance file"))
    except ValueError as exc:
        raise InvalidInput(f"{path}: not a JSON file ({exc})") from exc
    if isinstance(record, dict) and isinstance(record.get("compliance"), dict):
        record = record["compliance"]  # a calibration.json
    if isinstance(record, dict) and "joints" not in record:
        record = {"joints": {name: {"value": value} for name, value in record.items()}}
    compliance = read_compliance_record(record, str(path))
    c = compliance.vector(model.robot)  # raises for a joint the robot does not have
    return np.array([c[jmodel.idx_v] for jmodel in model.robot.model.joints[1:]])


def _truth_compliance(model, p_true: np.ndarray) -> dict | None:  # noqa: ANN001
    """The truth file's ``compliance`` block (that of calibration.json), None without."""
    from pinocal.compliance import compliance_of, compliance_record
    from pinocal.model.error_models.compliance import CompliantErrorModel

    if not isinstance(model, CompliantErrorModel):
        return None
    return compliance_record(compliance_of(model, p_true), model.robot)


def _with_mount_error(model, p_true: np.ndarray, degrees: float | None) -> np.ndarray:  # noqa: ANN001
    """p_true with the measured frame's mount turned by ``degrees`` about its x axis."""
    import numpy as np
    import pinocchio as pin

    from pinocal.workflows.pipeline import mount_columns

    if degrees is None:
        return p_true
    columns = mount_columns(model)
    if columns is None:
        raise InvalidInput("--mount-error-deg needs the generic error model")
    p = p_true.copy()
    turn = pin.SE3(pin.rpy.rpyToMatrix(np.deg2rad(degrees), 0.0, 0.0), np.zeros(3))
    p[columns] = pin.log6(turn * pin.exp6(p[columns])).vector
    return p


def _truth_parameters(model, p_true: np.ndarray, level: str) -> dict:  # noqa: ANN001
    """The truth file's parameters: ``true_parameters`` in the model every calibration compares
    in (a level's generic placement errors, exactly; :func:`pinocal.report.truth.truth_model`),
    so that ``calibrate --truth`` works with every ``--error-model``; a level's own parameters
    also, under ``true_level_parameters``."""
    from pinocal.report.truth import truth_model

    generic = truth_model(model)
    if generic is model:
        return {"true_parameters": model.as_dict(p_true)}
    return {
        "true_parameters": generic.as_dict(model.to_generic(p_true)),
        "true_level_parameters": {"error_model": level, "parameters": model.as_dict(p_true)},
    }


def run_calibrate(args: argparse.Namespace) -> int:
    """``pinocal calibrate``: identify, write calibration.json and the corrected URDF
    (the job is :func:`pinocal.cli.api.calibrate_args`; this prints and exits)."""
    from pinocal.cli.api import calibrate_args
    from pinocal.fit.solvers import check_method
    from pinocal.io import check_output_dir

    check_method(args.method, args.robust)  # a combination that needs no data fails at once
    check_output_dir(args.out, args.force)  # fail before the work, not after
    result = calibrate_args(args)
    inputs = (args.data, *(args.validate or ()), args.truth)  # kept in the folder --force replaces
    result.write(args.out, args.force, report=not args.no_report, keep=inputs)
    cal, record = result.calibration, result.record
    where = f"the record is in {args.out / 'calibration.json'}"
    if result.status == "implausible":
        print(f"pinocal calibrate: error: {result.message} ({where})", file=sys.stderr)
        return 1
    if cal.clusters and not cal.repaired:
        print(
            "pinocal calibrate: found rows measured in another frame (not a logger fault):\n"
            + "\n".join(f"  {c.words()}" for c in cal.clusters)
            + "\n  --repair-flips gives each cluster its own measured-frame transform.",
            file=sys.stderr,
        )
    if result.status in ("frame changed", "inconsistent"):
        print(f"pinocal calibrate: error: {result.message} ({where})", file=sys.stderr)
        return 1
    if not args.quiet:
        print(summary(record))
    if result.status == "not converged":
        print(f"pinocal calibrate: {result.message}")
    return result.exit_code


def _selection_lines(selection: dict | None, fitted: str) -> list[str]:
    """The ladder table of held-out errors, one line per candidate, and the pick.

    ``fitted`` is the label of the model the fit used: when it is not the table's pick (the user
    named ``--error-model``), the table is informational and the fitted row is the marked one.
    """
    if not selection:
        return []
    how = {
        "cv": f"{selection['folds']}-fold CV",
        "validate": "--validate",
        "loo": "leave-one-configuration-out, PRESS",
    }[selection["protocol"]]
    unit = selection.get("unit", "mm")
    picked = selection["chosen"] == fitted
    lines = [f"held-out errors per error model ({how}, score [{unit}]: {selection['score']}):"]
    for row in selection["rows"]:
        ori = row["orientation_rms_mrad"]
        mark = ("chosen" if picked else "fitted") if row["label"] == fitted else ""
        lines.append(
            f"  {row['label']:<34} {row['n_estimated']:>3} parameters  score {row['score_mm']:.4f}"
            f" {unit}  {'reprojection' if unit == 'px' else 'position'}"  # px: image points
            f" {row['position_rms_mm']:.4f} {unit}"
            + (f"  orientation {ori:.4f} mrad" if ori is not None else "")
            + (f"  ({mark})" if mark else "")
        )
    if picked:
        lines.append(f"best by held-out error: {selection['reason']}")
    else:
        lines.append(
            f"fitted: {fitted}, as --error-model asked (the table is for information; the "
            f"pick by held-out error would be {selection['reason']})"
        )
    return lines


def _errors_text(nominal: dict, calibrated: dict) -> str:
    if "pixel_rms_px" in calibrated:  # reprojection errors
        text = f"reprojection {nominal['pixel_rms_px']:.3f} -> {calibrated['pixel_rms_px']:.3f} px"
        if "target_rms_mm" in calibrated:
            text += (
                f" (at the target {nominal['target_rms_mm']:.3f} -> "
                f"{calibrated['target_rms_mm']:.3f} mm)"
            )
        return text
    text = f"position {nominal['position_rms_mm']:.3f} -> {calibrated['position_rms_mm']:.3f} mm"
    if "orientation_rms_mrad" in calibrated:
        text += (
            f", orientation {nominal['orientation_rms_mrad']:.3f} -> "
            f"{calibrated['orientation_rms_mrad']:.3f} mrad"
        )
    return text


def _noise_words(noise: dict, spec: str, observation: str) -> str:
    """A noise record in the kind's units: ``0.5 px``, ``0.8 mm`` or ``0.8 mm, 0.1 deg``."""
    from pinocal.observations.words import noise_words

    if "sigma_px" in noise:
        return f"{noise['sigma_px']:{spec}} px"
    return noise_words(noise["sigma_position_mm"], noise.get("sigma_angle_deg"), observation, spec)


def _goodness_lines(record: dict) -> list[str]:
    """The goodness of fit and the down-weighted measurements, for the summary."""
    lines = []
    g = record.get("goodness_of_fit")
    noise = record.get("noise") or {}
    kind = record["observation"]
    if g and noise.get("source") == "estimated":
        lines.append(
            f"noise: {_noise_words(noise, '.3g', kind)}, estimated from the fit's residual "
            f"({noise.get('n_rows')} rows; no --noise-* given and no repeated measurements): "
            "the standard errors use it"
        )
        g = None  # the chi-square test of a noise the residual gave says nothing
    if g and g["dof"] > 0 and g["residual_scale"] == g["residual_scale"]:  # not NaN
        noise = _noise_words(g["assumed_noise"], "g", kind)
        text = (
            f"goodness of fit: residual {g['residual_scale']:.3g} x the assumed noise "
            f"({noise}; "
            f"chi2 {g['chi2']:.4g} / {g['dof']} dof, p = {g['p_value']:.2g})"
        )
        if g["estimated_noise"]:
            text += (
                f"; from the repetitions: noise {_noise_words(g['estimated_noise'], '.3g', kind)}, "
                f"residual {g['estimated_residual_scale']:.3g} x"
            )
        lines.append(text)
    if record.get("standard_errors_scaled_by", 1.0) != 1.0:
        lines.append(
            f"standard errors scaled by the residual ({record['standard_errors_scaled_by']:.3g})"
        )
    robust = record.get("robust")
    if robust and robust["loss"] != "off":
        down = robust["downweighted"]
        lines.append(
            f"robust {robust['loss']} loss (threshold {robust['threshold_noise_units']:g} noise "
            f"units): {len(down)} measurement(s) down-weighted"
            + (
                f" by {robust['iterations']} reweighted LM fit(s)"
                if robust.get("iterations")
                else ""
            )
            + (":" if down else "")
        )
        lines += [f"  {_downweighted_line(d)}" for d in down[:20]]
        if len(down) > 20:
            lines.append(f"  ... and {len(down) - 20} more (calibration.json)")
    return lines


def _downweighted_line(d: dict) -> str:
    which = " & ".join(str(c) for c in d["configurations"])
    return (
        f"pose {which}: {d['noise_units']:.3g} noise units, weight {d['weight']:.2g}: {d['reason']}"
    )


def _header(record: dict) -> str:
    """The summary's first line: robot, what was measured, how it was fitted, by which solver."""
    from pinocal.observations.words import formulation_words, solver_words, words
    from pinocal.report.labels import fitted_label

    kind = record["observation"]
    return (
        f"{record['robot']['name']}, {words(kind).measured} ({kind}): "
        f"{record['n_configurations']} configurations ({record['n_measurements']} measurements); "
        f"{fitted_label(record)} error model, {formulation_words(record['formulation'], kind)}; "
        f"solver {solver_words(record['method'])}: "
        f"{'converged' if record['success'] else 'NOT converged'} ({record['message']})"
    )


def summary(record: dict) -> str:
    """A short human-readable account of a calibration.json record."""
    from pinocal.observations.words import words
    from pinocal.report.labels import fitted_label

    fit = record["fit"]["residuals"]
    w = words(record["observation"])
    lines = [
        _header(record),
        f"identified {len(record['identified'])} parameters; dropped {len(record['dropped'])}: "
        + ", ".join(record["dropped"]),
        f"fit residual RMS: {_errors_text(fit['nominal'], fit['calibrated'])}",
        *_goodness_lines(record),
    ]
    predicted = record.get("predicted_error", {}).get("workspace")
    if predicted:
        lines.append(
            f"predicted RMS pose error of the {w.measured_frame} from the parameter covariance "
            f"(workspace): {predicted['position_rms_mm']:.3f} mm, "
            f"{predicted['orientation_rms_mrad']:.3f} mrad"
        )
    if record["validation"]:
        v = record["validation"]
        lines.append(
            f"held-out RMS of {w.measured}: " + _errors_text(v["nominal"], v["calibrated"])
        )
        if "relative" in v:
            r = v["relative"]
            lines.append(
                "held-out relative pose RMS: " + _errors_text(r["nominal"], r["calibrated"])
            )
    comparison = record.get("truth_comparison")
    if comparison:
        n, errors = comparison["reference"]["n_configurations"], comparison["errors"]
        for view in ("absolute", "aligned", "relative"):
            lines.append(
                f"against the truth, pose of the {w.measured_frame} at {n} reference "
                f"configurations ({view}): "
                + _errors_text(errors["nominal"][view], errors["identified"][view])
            )
    lines += _selection_lines(record.get("model_selection"), fitted_label(record))
    lines += [
        f"warning: {row['warning']}" for row in record.get("parameter_table", []) if row["warning"]
    ]
    if "corrected_urdf" in record:
        frame = record.get("corrected_frame", record.get("corrected_camera_frame"))
        lines.append(f"corrected URDF: {record['corrected_urdf']} ({w.measured_frame} {frame})")
    return "\n".join(lines)
