"""Simulating measurement files: the job behind ``pinocal simulate``."""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pinocal.exceptions import InvalidInput
from pinocal.io import make_folders, speaks_python
from pinocal.jobs.keywords import options_from_keywords, robot_values
from pinocal.jobs.options import noise_of as _noise
from pinocal.jobs.options import payload_of
from pinocal.jobs.options import robot_of as _robot
from pinocal.jobs.options import robot_record as _robot_info
from pinocal.jobs.simulate_options import SimulateOptions

if TYPE_CHECKING:
    import numpy as np

log = logging.getLogger("pinocal")


@dataclass(frozen=True)
class SimulatedFiles:
    """What :func:`simulate_job` wrote: the measurement file, its truth, the held-out file; how
    many configurations and measurements of each; how many images (``--images``) if any."""

    data: Path
    truth: Path
    holdout: Path | None
    n_poses: int = 0
    repetitions: int = 0
    n_holdout: int = 0
    images: int | None = None


@speaks_python
def simulate_files(
    out: str | Path,
    *,
    robot: str | None = None,
    urdf: str | Path | None = None,
    frame: str | None = None,
    offset: tuple[float, float, float, float, float, float] | None = None,
    observation: str = "target-in-camera",
    force: bool = False,
    **options: Any,  # noqa: ANN401 - any other option of ``pinocal simulate``
) -> SimulatedFiles:
    """Write a simulated measurement file ``out`` (and ``<stem>.truth.json``, and with
    ``holdout=N`` ``<stem>.holdout.csv``) as ``pinocal simulate`` does; every other flag of the
    command is a keyword named after it (``n_poses=40``, ``repetitions=10``, ``seed=1``, ...)."""
    values = {
        "out": out,
        **robot_values(robot, urdf, frame, offset, observation),
        "force": force,
        "quiet": options.pop("quiet", True),
        **options,
    }
    return simulate_job(options_from_keywords(SimulateOptions, values))


def truth_path(data: Path) -> Path:
    """Where ``simulate`` puts the truth of a data file: ``<stem>.truth.json`` beside it."""
    return data.with_name(data.stem + ".truth.json")


def holdout_path(data: Path) -> Path:
    """Where ``simulate --holdout`` puts held-out measurements: ``<stem>.holdout.csv``."""
    return data.with_name(data.stem + ".holdout.csv")


def simulate_job(args: SimulateOptions) -> SimulatedFiles:
    """``pinocal simulate``: a measurement file of a robot with random (or the paper's) errors,
    its truth file and, with ``holdout``, a held-out file; ``args`` are the command's options."""
    import numpy as np
    import pinocchio as pin

    from pinocal.io import (
        check_output_dir,
        check_outputs,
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
    check_outputs((args.out, truth, holdout) if args.holdout else (args.out, truth),
                            args.force)  # fmt: skip
    if args.observation == "pixels" and args.images is not None:
        check_output_dir(args.images, args.force)  # rendered images and joints.csv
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
        plate = Plate(pin.SE3(pin.rpy.rpyToMatrix(*args.plate[3:]), np.array(args.plate[:3])))
    elif robot.target_frame is not None and args.target_offset is not None:
        plate = Plate(pin.SE3.Identity())  # the board at the frame --target-offset added
    elif kind in ("target-in-camera", "pixels"):
        plate = place_plate(robot, rng)
    else:
        plate = Plate(default_tracker(robot, rng))
    markers = random_markers(args.n_markers, rng) if kind == "point-in-tracker" else None
    noise = _noise(args)

    planned, n_poses, rendered = None, args.n_poses, None
    if args.plan is not None:
        from pinocal.plan.planfile import read_plan

        planned = read_plan(args.plan, robot)
        n_poses = len(planned)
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
        if qs is None and kind == "target-in-camera" and n >= 2:  # the search, with its bar
            qs = _visible_configurations(model.apply(p_true), plate, n, rng, free, args.quiet)
        return simulate_dataset(
            model, p_true, plate, n, args.repetitions, noise, rng, kind, markers, qs, free
        )

    def text(data) -> str:  # noqa: ANN001
        if kind == "point-in-tracker":
            return format_points(data.qs, data.raw, robot)
        return format_measurements(data.qs, data.raw, robot)

    make_folders(args.out.parent, args.out)
    camera_extra: dict = {}
    if kind == "pixels":  # samples its own configurations: the whole board in the image
        true = model.apply(p_true)
        camera_extra, rendered = _pixels().simulate(
            args, true, robot, plate, rng, planned, holdout
        )
    else:
        write_text_atomic(args.out, text(dataset(n_poses, planned)))
        if args.holdout:
            write_text_atomic(holdout, text(dataset(args.holdout)))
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
            "n_poses": n_poses,
            "repetitions": args.repetitions,
            "seed": args.seed,
        },
    )
    log.info("wrote %s and %s", args.out, truth)
    kept = holdout if args.holdout else None
    return SimulatedFiles(
        args.out, truth, kept, n_poses, args.repetitions, args.holdout, rendered
    )


def _visible_configurations(true, plate, n: int, rng, free, quiet: bool):  # noqa: ANN001, ANN202
    """The n configurations :func:`~pinocal.workflows.pipeline.simulate_dataset` would sample
    (the same draws), with a progress bar: thousands of them take seconds."""
    from pinocal.progress import Progress
    from pinocal.simulation.camera import sample_calibration_configurations

    with Progress(n, "configurations that see the target", not quiet) as bar:
        return sample_calibration_configurations(true, plate, n, rng, free=free, progress=bar)


def _with_compliance(args: SimulateOptions, model, p_true: np.ndarray, rng):  # noqa: ANN001, ANN202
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
    assert args.compliance is not None  # the other of the two (neither returned above)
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


def _pixels():  # noqa: ANN202
    """The pixels kind's module (imported when used)."""
    from pinocal.jobs import pixels

    return pixels
