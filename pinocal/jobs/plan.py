"""Planning the configurations to record: the job behind ``pinocal plan``.

:func:`plan_job` chooses the configurations (safe, seeing the fixed frame, informative for the
error model; or, ``purpose="check"``, a short set most sensitive to a bumped mount and moved joint
zeros) and predicts what they give; nothing is written until :meth:`PlannedConfigurations.write`
(the plan CSV, ``<stem>.json`` and, for a calibration plan, the report ``<stem>.html``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pinocal.io import make_folders, speaks_python
from pinocal.jobs.options import robot_source
from pinocal.jobs.plan_options import CRITERIA, ERROR_MODELS, KIND_CHOICES, PURPOSES, PlanOptions

__all__ = [
    "CRITERIA",
    "ERROR_MODELS",
    "KIND_CHOICES",
    "PURPOSES",
    "PlanOptions",
    "PlannedConfigurations",
    "json_path",
    "output_paths",
    "outputs",
    "plan_job",
    "summary",
]

if TYPE_CHECKING:  # numpy and pinocchio load when the job runs
    import numpy as np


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

    @speaks_python
    def write(self, force: bool = False) -> Path:
        """Write the plan CSV, its record and (calibration plans) its report; an existing file
        is replaced only with ``force``. Returns the plan CSV's path."""
        from pinocal.io import check_outputs, write_json_atomic
        from pinocal.plan.planfile import write_plan

        curve = "error_curve" in self.record
        paths = [self.out, self.record_path] if self.purpose == "check" else None
        check_outputs(paths or output_paths(self.out, curve), force)  # --force's spelling
        make_folders(self.out.parent, self.out)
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


def outputs(args: PlanOptions) -> list[Path]:
    """Every file the plan of ``args`` writes (a check set: no report)."""
    if args.purpose == "check":
        return [args.out, json_path(args.out)]
    return output_paths(args.out, args.error_curve)


@speaks_python
def plan_job(args: PlanOptions) -> PlannedConfigurations:
    """``pinocal plan``: plan the configurations (``args``: its options); write nothing."""
    import numpy as np

    from pinocal.io import check_outputs, labelled_pose
    from pinocal.model.error_models.by_name import make_error_model
    from pinocal.model.robot import load_robot
    from pinocal.plan.plan import plan_calibration, plan_record
    from pinocal.plan.planfile import read_plan

    check_outputs(outputs(args), args.force)  # before the work
    if args.purpose == "check":
        return _check_plan(args)
    robot = load_robot(
        robot_source(args),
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
    from pinocal.io import labelled_pose
    from pinocal.model.robot import load_robot

    robot = load_robot(robot_source(args), args.camera_frame, args.camera_offset)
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
