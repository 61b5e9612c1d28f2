"""Planning the configurations to record: the job behind ``pinocal plan``.

:func:`plan_job` chooses the configurations (safe, seeing the fixed frame, informative for the
error model; or, ``purpose="check"``, a short set most sensitive to a bumped mount and moved joint
zeros) and predicts what they give; nothing is written until :meth:`PlannedConfigurations.write`
(the plan CSV, ``<stem>.json`` and, for a calibration plan, the report ``<stem>.html``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from pinocal.exceptions import InvalidInput
from pinocal.jobs import option_table as text
from pinocal.jobs.base_options import OutputOptions, RobotOptions, TargetOnRobot
from pinocal.jobs.declare import option
from pinocal.jobs.keywords import normalise
from pinocal.jobs.options import check_robot

if TYPE_CHECKING:  # numpy and pinocchio load when the job runs
    import numpy as np

KIND_CHOICES = ("target-in-camera", "tool-in-tracker", "point-in-tracker")
#: The levels a plan can be made for (``auto`` needs data to choose: calibrate only).
ERROR_MODELS = ("frames", "offsets", "dh", "generic")
CRITERIA = ("D", "E", "A", "pose")
PURPOSES = ("calibration", "check")


@dataclass(frozen=True, kw_only=True)
class PlanOptions(RobotOptions, TargetOnRobot, OutputOptions):
    """The options of ``pinocal plan``, each declared once as a field (:mod:`pinocal.jobs.declare`)
    by the name of its flag (``purpose`` is ``--for``; ``camera_frame``/``camera_offset`` are
    ``--frame``/``--offset``; ``target_frame``/``target_offset`` a target on the robot: the
    bases' fields, :mod:`pinocal.jobs.base_options`).

    Values are converted as the command line converts them (paths, poses as six numbers) and
    checked once, here, with the messages the command prints.
    """

    job: ClassVar[str] = "plan"
    error_model: str = option(
        "--error-model",
        default="generic",
        choices=ERROR_MODELS,
        help=text.error_model_help(ERROR_MODELS, "generic"),
    )
    observation: str = option(
        "--observation", default="target-in-camera", choices=KIND_CHOICES, help=""
    )
    #: the target (or tracker) pose in the base, x, y, z [m], roll, pitch, yaw [rad]
    plate: tuple[float, ...] | None = option(
        "--plate",
        default=None,
        kind="numbers6",
        unit="m, rad",
        metavar="X,Y,Z,R,P,Y",
        help="target (or tracker) pose in the base [m, rad] (default: chosen automatically)",
    )
    #: point-in-tracker: marker positions in the measured frame [m]
    marker_positions: tuple[tuple[float, ...], ...] = option(
        "--marker-positions",
        "--markers",
        default="0,0,0",  # a string default goes through the parser's type: no numpy at import
        kind="markers",
        unit="m",
        metavar="X,Y,Z;...",
        deprecated=("--markers",),
        help="point-in-tracker: marker positions in the measured frame [m] (default 0,0,0); "
        "--markers is a deprecated alias",
    )
    n_poses: int = option("--n-poses", default=20, help="configurations to plan (default 20)")
    purpose: str = option(
        "--for",
        default="calibration",
        choices=PURPOSES,
        help="calibration (default), or check: a short set for pinocal check, most sensitive "
        "to a bumped mount and moved joint zeros (8 is typical)",
    )
    seed: int = option(
        "--seed",
        default=0,
        help=f"{text.SEED_HELP}; seeds the candidates, the fixed frame and the random set "
        "compared with",
    )
    criterion: str = option(
        "--criterion",
        default="pose",
        choices=CRITERIA,
        help="pose (default): the predicted mean squared held-out position error in the "
        "sensor's frame [mm^2] at uniformly sampled safe visible configurations held apart; or "
        "D (log det), E (smallest eigenvalue, O1^2), A (sum of variances) of the information of "
        "the scaled parameters (dimensionless)",
    )
    candidates: int = option("--candidates", default=5000, help="candidate pool (default 5000)")
    fov: float | None = option(
        "--fov",
        default=None,
        unit="deg",
        help="full view-cone angle [deg] (camera 60, tracker 90)",
    )
    #: distance range of the seen points (min, max) [m]
    range: tuple[float, ...] | None = option(
        "--range",
        default=None,
        kind="numbers2",
        unit="m",
        metavar="MIN,MAX",
        help="distance range of the seen points [m] (camera 0.3,1.5; tracker 0.5,far side)",
    )
    max_tilt: float | None = option(
        "--max-tilt", default=None, unit="deg", help="largest target tilt [deg] (60; tracker 80)"
    )
    floor: float | None = option(
        "--floor",
        default=0.0,
        kind="floor",
        unit="m",
        help="floor height in the base [m], or none (default 0)",
    )
    existing: Path | None = option(
        "--existing", default=None, help="measurement or plan file to add to"
    )
    noise_mm: float = option(
        "--noise-mm", default=0.8, unit="mm", help="sensor position noise [mm]"
    )
    noise_deg: float = option(
        "--noise-deg", default=0.1, unit="deg", help="sensor angle noise [deg]"
    )
    out: Path = option(
        "--out", help="plan CSV to write; <stem>.json and the report <stem>.html go beside it"
    )
    error_curve: bool = option(
        "--error-curve",
        default=False,
        help="also plan 10, 15, 20, 30, 40 configurations and plot the predicted error against N "
        "for planned and random sets in plan.html (about 20 s)",
    )

    #: The ``--help`` order's head (the bases' fields would come first); then force, quiet.
    help_order: ClassVar[tuple[str, ...]] = (
        "robot", "urdf", "camera_frame", "camera_offset", "target_frame", "target_offset",
        "error_model", "observation", "plate", "marker_positions", "n_poses", "purpose", "seed",
        "criterion", "candidates", "fov", "range", "max_tilt", "floor", "existing", "noise_mm",
        "noise_deg", "out", "error_curve",
    )  # fmt: skip

    def __post_init__(self) -> None:
        normalise(self)
        object.__setattr__(self, "marker_positions", _markers(self.marker_positions))
        object.__setattr__(self, "floor", _floor(self.floor))
        check_robot(self)
        if not (self.noise_mm > 0 and self.noise_deg > 0):
            raise InvalidInput("--noise-mm and --noise-deg must be > 0 to plan")


def _markers(value: Any) -> tuple[tuple[float, ...], ...]:  # noqa: ANN401
    """Marker positions from ``x,y,z;x,y,z`` text or a sequence of points [m]."""
    points = [p for p in value.split(";") if p.strip()] if isinstance(value, str) else value
    return tuple(_point(p) for p in points)


def _point(value: Any) -> tuple[float, ...]:  # noqa: ANN401
    """One marker position x, y, z [m]."""
    items = value.split(",") if isinstance(value, str) else value
    try:
        point = tuple(float(v) for v in items)
    except (TypeError, ValueError):
        point = ()
    if len(point) != 3 or not all(math.isfinite(v) for v in point):
        raise InvalidInput(f"marker_positions: three numbers x, y, z expected, got {value!r}")
    return point


def _floor(value: Any) -> float | None:  # noqa: ANN401
    """The floor height [m] from a number or its text, None for ``none`` (no floor)."""
    if value is None or (isinstance(value, str) and value.strip().lower() == "none"):
        return None
    try:
        return float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"floor={value!r}: a height [m] or none expected") from exc


@dataclass(frozen=True)
class PlannedConfigurations:
    """A plan: the configurations, their record (plan.json) and what the command prints.

    Attributes:
        out: The plan CSV :meth:`write` writes (``<stem>.json`` and ``<stem>.html`` beside it).
        qs: The configurations in visiting order, shape (N, nq) [rad or m].
        record: plan.json's content: the criterion and the predictions for the plan and for a
            random set (``purpose="check"``: the check set's predicted power).
        summary: The plan against random, in words (what ``pinocal plan`` prints first).
        robot: The robot the configurations are for (:class:`pinocal.model.robot.Robot`).
        purpose: ``calibration`` (the report is written too) or ``check``.
    """

    out: Path
    qs: np.ndarray
    record: dict
    summary: str
    robot: Any
    purpose: str = "calibration"

    @property
    def record_path(self) -> Path:
        """Where :meth:`write` puts plan.json: ``<stem>.json`` beside the plan CSV."""
        return json_path(self.out)

    @property
    def report_path(self) -> Path | None:
        """Where :meth:`write` puts the report ``<stem>.html`` (None for a check set)."""
        return self.out.with_name(self.out.stem + ".html") if self.purpose != "check" else None

    def write(self, force: bool = False) -> Path:
        """Write the plan CSV, its record and (calibration plans) its report; an existing file
        is replaced only with ``force``. Returns the plan CSV's path."""
        from pinocal.io import check_outputs, write_json_atomic
        from pinocal.plan.planfile import write_plan

        curve = "error_curve" in self.record
        paths = [self.out, self.record_path] if self.purpose == "check" else None
        check_outputs(paths or output_paths(self.out, curve), force)
        self.out.parent.mkdir(parents=True, exist_ok=True)
        write_plan(self.out, self.robot, self.qs)
        write_json_atomic(self.record_path, self.record)
        if self.purpose != "check":
            from pinocal.report.html import write_plan_report

            write_plan_report(self.out, self.record)
        return self.out


def json_path(out: Path) -> Path:
    """Where ``plan`` writes its record: ``<stem>.json`` beside the plan CSV."""
    return out.with_name(out.stem + ".json")


def output_paths(out: Path, error_curve: bool = False) -> list[Path]:
    """Every file ``plan --out OUT`` writes: the plan, its record, its report (and figure)."""
    paths = [out, json_path(out), out.with_name(out.stem + ".html")]
    return paths + ([out.with_name(out.stem + "_error_curve.png")] if error_curve else [])


def plan_job(args: PlanOptions) -> PlannedConfigurations:
    """``pinocal plan``: plan the configurations (``args``: its options); write nothing."""
    import numpy as np

    from pinocal.io import check_outputs, labelled_pose
    from pinocal.model.error_models.by_name import make_error_model
    from pinocal.model.robot import load_robot
    from pinocal.plan.plan import plan_calibration, plan_record
    from pinocal.plan.planfile import read_plan

    if args.purpose == "check":
        return _check_plan(args)
    check_outputs(output_paths(args.out, args.error_curve), args.force)  # before the work
    robot = load_robot(
        _source(args),
        args.camera_frame,
        args.camera_offset,
        args.target_frame,
        args.target_offset,
    )
    model = make_error_model(robot, args.error_model)
    rng = np.random.default_rng(args.seed)
    setup = _setup(args, robot, rng)
    existing = read_plan(args.existing, robot) if args.existing else None
    noise = _noise(args)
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
    return PlannedConfigurations(args.out, plan.qs, record, summary(record), robot)


def _check_plan(args: PlanOptions) -> PlannedConfigurations:
    """``purpose="check"``: the check set and its predicted power."""
    import numpy as np

    from pinocal.check.plan import plan_check_set
    from pinocal.io import check_outputs, labelled_pose
    from pinocal.model.robot import load_robot

    check_outputs([args.out, json_path(args.out)], args.force)
    robot = load_robot(_source(args), args.camera_frame, args.camera_offset)
    rng = np.random.default_rng(args.seed)
    setup = _setup(args, robot, rng)
    noise = _noise(args)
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
    return PlannedConfigurations(args.out, plan.qs, record, plan.words(), robot, "check")


def _source(args: PlanOptions) -> str | Path:
    """``robot`` or ``urdf``, whichever was given (one of them: :class:`PlanOptions`)."""
    source = args.robot or args.urdf
    if source is None:
        raise InvalidInput("give one of robot= (a name) or urdf= (a path)")
    return source


def _noise(args: PlanOptions):  # noqa: ANN202
    """The sensor noise of ``noise_mm`` / ``noise_deg`` [m, rad]."""
    import numpy as np

    from pinocal.simulation.camera import NoiseModel

    return NoiseModel(args.noise_mm * 1e-3, float(np.deg2rad(args.noise_deg)))


def _setup(args: PlanOptions, robot, rng: np.random.Generator):  # noqa: ANN001, ANN202
    """The fixed frame (given or chosen) and the view limits of the sensor."""
    import numpy as np
    import pinocchio as pin

    from pinocal.plan.candidates import Setup, View, tracker_view
    from pinocal.plan.plan import default_fixed_frame

    camera = args.observation == "target-in-camera"
    defaults = View() if camera else tracker_view()
    if args.plate is not None:
        plate = np.array(args.plate)
        oMt = pin.SE3(pin.rpy.rpyToMatrix(*plate[3:]), plate[:3])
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
    markers = np.array(args.marker_positions, dtype=float)
    return Setup(args.observation, oMt, view, markers=markers, floor=args.floor)


def _offset_frame(robot) -> str:  # noqa: ANN001
    """The frame of the URDF that carries the measured frame added at ``--offset``."""
    return robot.model.frames[robot.model.frames[robot.camera_frame_id].parentFrame].name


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
