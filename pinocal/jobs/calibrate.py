"""Calibrating an arm from measurement files: the job behind ``pinocal calibrate``.

:func:`calibrate_job` is the job: a function of its :class:`CalibrateOptions` (the command's
options, by the names of its flags, ``--noise-mm`` as ``noise_mm``), which the CLI makes from its
flags; :func:`calibrate_files` is its keyword form. Both return a :class:`FileCalibration`,
which holds what ``calibration.json`` holds and the corrected URDF text; nothing is written until
:meth:`FileCalibration.write`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pinocal.exceptions import InvalidInput
from pinocal.io import speaks_python
from pinocal.jobs import options
from pinocal.jobs.keywords import normalise, options_from_keywords, robot_values
from pinocal.jobs.option_table import defaults
from pinocal.jobs.options import (
    check_noise,
    check_payload,
    check_prior,
    check_robot,
    check_tolerance,
    portable_path,
)
from pinocal.workflows.pipeline import Calibration

if TYPE_CHECKING:
    from pinocal.fit.prior import Prior
    from pinocal.model.error_models import ErrorModel
    from pinocal.workflows.crossval import Candidate, Selection

# what a calibration can end as, and the exit code of ``pinocal calibrate`` for each
STATUSES = {
    "calibrated": 0,
    "not converged": 1,
    "implausible": 1,
    "frame changed": 1,
    "inconsistent": 1,
}


_DEFAULT = defaults("calibrate")


@dataclass(frozen=True)
class CalibrateOptions:
    """The options of ``pinocal calibrate``, by the names of its flags (units in the names: ``_mm``,
    ``_deg``; the rest in :data:`pinocal.jobs.option_table.TABLE`, with their help).

    Values are converted as the command line converts them (numbers, paths, poses as six numbers)
    and checked once, here, with the messages the command prints.
    """

    data: Path
    robot: str | None = None
    urdf: Path | None = None
    camera_frame: str | None = None
    camera_offset: tuple[float, ...] | None = None  # x, y, z [m], roll, pitch, yaw [rad]
    target_frame: str | None = None
    target_offset: tuple[float, ...] | None = None  # x, y, z [m], roll, pitch, yaw [rad]
    observation: str = _DEFAULT["observation"]
    error_model: str = _DEFAULT["error_model"]
    start: str = _DEFAULT["start"]
    method: str = _DEFAULT["method"]
    formulation: str = _DEFAULT["formulation"]
    validate: tuple[Path, ...] | None = None
    select_on: tuple[Path, ...] | None = None
    cv: int | None = None
    prior_mm: float | None = None
    prior_deg: float | None = None
    prior: Path | None = None
    truth: Path | None = None
    noise_mm: float | None = None
    noise_deg: float | None = None
    tolerance_mm: float = _DEFAULT["tolerance_mm"]
    tolerance_deg: float = _DEFAULT["tolerance_deg"]
    repair_flips: bool = False
    target: Path | None = None
    intrinsics: Path | None = None
    sigma_px: float | None = None
    estimate_intrinsics: bool = False
    robust: str = _DEFAULT["robust"]
    robust_threshold: float = _DEFAULT["robust_threshold"]  # [noise units]
    scale_errors: bool = False
    compliance: str = _DEFAULT["compliance"]
    payload_kg: float | None = None
    payload_com: tuple[float, ...] | None = None  # x, y, z [m]
    seed: int = _DEFAULT["seed"]
    max_iterations: int | None = None
    out: Path | None = None
    force: bool = False
    quiet: bool = False
    no_report: bool = False

    def __post_init__(self) -> None:
        from pinocal.fit.solvers import check_method

        normalise(self, "calibrate")
        check_robot(self)
        if self.data is None:
            raise InvalidInput("data= (the measurement file) is required")
        check_method(self.method, self.robust)  # a combination that needs no data fails at once
        check_noise(self)
        check_tolerance(self)
        check_prior(self)
        check_payload(self)


@dataclass(frozen=True)
class Fitted:
    """The model selection's pick and its fit (:func:`calibrate_job`)."""

    candidate: Candidate
    selection: Selection | None
    model: ErrorModel
    prior: Prior | None
    truth: dict | None
    cal: Calibration


@dataclass(frozen=True)
class FileCalibration:
    """One calibration of measurement files.

    ``record`` is ``calibration.json``'s content; ``urdf`` the corrected URDF text (None when the
    result is not one to use: see ``status`` and ``message``); ``files`` the other texts written
    beside it (the UR kinematics YAML, estimated intrinsics). ``calibration`` is the fit itself
    (problem, result, identifiability) for scripted use.
    """

    record: dict
    calibration: Calibration
    status: str
    message: str
    urdf: str | None
    files: dict[str, str] = field(default_factory=dict)
    stages_s: dict[str, float] = field(default_factory=dict)
    inputs: dict[str, Any] = field(default_factory=dict)  # absolute paths, for write()

    @property
    def ok(self) -> bool:
        """Whether the corrected model is one to use (converged, plausible, consistent)."""
        return self.status == "calibrated"

    @property
    def exit_code(self) -> int:
        """``pinocal calibrate``'s exit code for this result (0 calibrated, 1 otherwise)."""
        return STATUSES[self.status]

    @property
    def error_model(self) -> str:
        """The error model the fit used (after ``auto``'s choice)."""
        return str(self.record["error_model"])

    @property
    def parameters(self) -> dict[str, float]:
        """The estimated parameter errors [m, rad], by name."""
        return dict(self.record["parameters"])

    @property
    def standard_errors(self) -> dict[str, float]:
        """Their standard errors [m, rad], by name."""
        return dict(self.record["standard_errors"])

    @property
    def held_out(self) -> dict | None:
        """The held-out errors of the ``validate`` files (nominal and calibrated), if any."""
        return self.record.get("validation")

    def held_out_rms_mm(self) -> float:
        """The calibrated model's held-out position RMS [mm] on the ``validate`` files."""
        if self.held_out is None:
            raise InvalidInput("no held-out data: pass validate=[...] to calibrate_files")
        return float(self.held_out["calibrated"]["position_rms_mm"])

    @speaks_python
    def write(
        self,
        out: str | Path,
        force: bool = False,
        report: bool = True,
        keep: tuple[str | Path | None, ...] = (),
    ) -> Path:
        """Write ``calibration.json``, the corrected URDF (when ``ok``), the files beside it,
        ``report.html`` (unless ``report=False``) and ``timing.json`` into the folder ``out``,
        all at once; an existing non-empty folder is replaced as a whole only with ``force``,
        the input files in it (data, held-out files, URDF, and ``keep``) kept."""
        from pinocal.io import staged_output_dir, write_json_atomic, write_text_atomic

        out = Path(out)
        record = with_paths(self.record, self.inputs, out)
        stages = dict(self.stages_s)
        clock = time.perf_counter()
        given = self.inputs
        inputs = (given.get("data"), *given.get("validate", ()), given.get("urdf"), *keep)
        with staged_output_dir(out, force, inputs) as staging:
            if self.urdf is not None:
                write_text_atomic(staging / record["corrected_urdf"], self.urdf)
            for name, text in self.files.items():
                write_text_atomic(staging / name, text)
            write_json_atomic(staging / "calibration.json", record)
            stages["write"] = time.perf_counter() - clock
            if report:
                from pinocal.report.html import write_calibration_report

                clock = time.perf_counter()
                write_calibration_report(staging)
                stages["report"] = time.perf_counter() - clock
            timing = {
                "time_s": self.calibration.result.time_s,
                "nit": self.calibration.result.nit,
                "stages_s": stages,
            }
            write_json_atomic(staging / "timing.json", timing)
        return out


@speaks_python
def calibrate_files(
    data: str | Path,
    *,
    robot: str | None = None,
    urdf: str | Path | None = None,
    frame: str | None = None,
    offset: tuple[float, float, float, float, float, float] | None = None,
    observation: str = "target-in-camera",
    validate: list[str | Path] | tuple[str | Path, ...] = (),
    error_model: str = "auto",
    out: str | Path | None = None,
    force: bool = False,
    report: bool = True,
    **options: Any,  # noqa: ANN401 - any other option of ``pinocal calibrate``
) -> FileCalibration:
    """Calibrate ``robot`` (an example-robot-data name or ``space_arm``) or ``urdf`` from the
    measurement file ``data``, as ``pinocal calibrate`` does; write into ``out`` when given.

    ``frame``/``offset`` are the measured frame and its nominal mount [m, rad]; ``validate`` the
    held-out measurement files. Every other flag of ``pinocal calibrate`` is a keyword named
    after it (``noise_mm=0.5``, ``cv=5``, ``tolerance_deg=0.3``, ``truth="data.truth.json"``,
    ``robust="cauchy"``, ``seed=1``, ...); see ``pinocal calibrate --help``. Raises
    :class:`pinocal.InvalidInput` for bad input, as the command exits 2.

    >>> result = calibrate_files("data.csv", robot="ur5", validate=["data.holdout.csv"])
    >>> result.ok, result.error_model, result.held_out_rms_mm()  # doctest: +SKIP
    """
    values = {
        "data": data,
        **robot_values(robot, urdf, frame, offset, observation),
        "validate": list(validate) or None,
        "error_model": error_model,
        "out": out,
        "force": force,
        "no_report": not report,
        "quiet": options.pop("quiet", True),
        **options,
    }
    args = options_from_keywords(CalibrateOptions, "calibrate", values)
    if out is not None:
        from pinocal.io import check_output_dir

        check_output_dir(Path(out), force)  # fail before the work, not after
    result = calibrate_job(args)
    if out is not None:
        result.write(out, force, report)
    return result


def calibrate_job(args: CalibrateOptions) -> FileCalibration:
    """Identify, fit and validate as ``pinocal calibrate`` does with its options ``args``;
    the result holds everything to write (:meth:`FileCalibration.write`), nothing is written."""
    from pinocal.fit.robust import RobustOptions
    from pinocal.report.truth import record_truth_comparison, truth_model
    from pinocal.workflows.crossval import choose, concatenate
    from pinocal.workflows.held_out import not_used_for_choice, session_records
    from pinocal.workflows.pipeline import calibration_record, make_error_model, run_calibration

    stages, clock = {}, time.perf_counter()  # wall time of each stage [s], in timing.json

    def lap(stage: str) -> None:
        nonlocal clock
        stages[stage], clock = time.perf_counter() - clock, time.perf_counter()

    folder = Path.cwd() if args.out is None else Path(args.out)
    robot = options.robot_of(args)
    lap("robot")
    kind = args.observation
    measurements = _read(args.data, robot, kind, args)
    files: tuple[Path, ...] = args.validate or ()
    sessions = [(path.name, _read(path, robot, kind, args)) for path in files]
    choosers = [(path.name, _read(path, robot, kind, args)) for path in args.select_on or []]
    used = tuple(label for label, _ in choosers)
    held = [(label, data) for label, data in sessions if label not in used]  # truly held out
    validation = concatenate([data for _, data in held]) if held else None
    robust = RobustOptions(args.robust, args.robust_threshold)
    lap("read")

    def select_and_fit(measurements, repair: bool) -> Fitted:  # noqa: ANN001
        """The model selection, then the fit of its pick (with ``--repair-flips``, ``repair``)."""
        if args.error_model == "auto":  # the data must identify what the arm allows, first
            from pinocal.workflows.pipeline import check_configurations

            check_configurations(
                robot, measurements, kind, args.formulation, np.random.default_rng(args.seed)
            )
        source, noise = options.noise_source(args, measurements), options.noise_of(args)
        estimate = None
        if source == "estimated":  # once: for the model selection and the fit of its pick
            from pinocal.workflows.pipeline import estimate_noise

            estimate = estimate_noise(robot, measurements, kind, args.formulation, robust, noise)
            noise = estimate.noise
        tolerance = options.tolerance_of(args)
        spec = options.prior_spec(args, noise.sigma_position)
        candidate, selection = choose(
            robot,
            measurements,
            kind,
            noise,
            args.error_model,
            spec,
            args.cv,
            np.random.default_rng(args.seed),
            sessions,
            args.formulation,
            args.seed,
            tolerance,
            robust,
            options.compliance_options(args),
            choosers,
        )
        level, spec = candidate.level, candidate.prior
        model = make_error_model(robot, level, candidate.compliance, options.payload_of(args))
        prior = None if spec is None else spec.build(model, measurements.repetitions)
        truth = options.read_truth(args.truth, truth_model(model).names)
        cal = run_calibration(
            model,
            measurements,
            args.formulation,
            args.method,
            noise,
            np.random.default_rng(args.seed),
            validation,
            not args.quiet,
            args.max_iterations,
            kind,
            args.start,
            prior,
            robust,
            args.scale_errors,
            source,
            tolerance,
            candidate.directions,
            repair,
            signed_compliance=args.compliance == "signed",
            noise_estimate=estimate,
        )
        return Fitted(candidate, selection, model, prior, truth, cal)

    fitted = select_and_fit(measurements, args.repair_flips)
    if fitted.cal.repaired and args.error_model == "auto":  # choose again on the data fitted
        from pinocal.fit.relabelling import repaired

        clusters = fitted.cal.clusters
        fitted = select_and_fit(repaired(measurements, clusters), False)
        fitted = replace(fitted, cal=replace(fitted.cal, clusters=clusters, repaired=True))
    candidate, selection, model, prior, truth, cal = (
        fitted.candidate,
        fitted.selection,
        fitted.model,
        fitted.prior,
        fitted.truth,
        fitted.cal,
    )
    extra: dict[str, Any] = {
        "data": str(Path(args.data).resolve()),
        "validate": None,
        "validate_files": [str(Path(path).resolve()) for path in files],
        "prior": options.prior_record(model, prior),
        "model_selection": None if selection is None else selection.as_dict(),
        "validation_files": session_records(cal, held + choosers, used),
        "noise": cal.noise_record(),
        "tolerance": {"length_mm": args.tolerance_mm, "angle_deg": args.tolerance_deg},
        "seed": args.seed,
        "true_parameters": truth,
    }
    if used and extra["model_selection"] is not None:  # a figure not used for the choice
        extra["model_selection"]["not_used_for_choice"] = not_used_for_choice(candidate, cal)
    info = {**options.robot_record(args, robot, folder), "error_model": candidate.level}
    if candidate.directions is not None:
        info["directions"] = candidate.directions
    record = calibration_record(cal, info, extra)
    if truth is not None:  # the errors against the truth, in the kind's and the level's terms
        record["truth_comparison"] = record_truth_comparison(model, record, truth)
    record["frame_clusters"] = {
        "repaired": cal.repaired,
        "clusters": [c.as_dict() for c in cal.clusters],
    }
    lap("fit")
    status, message = verdict(cal)
    if status in ("inconsistent", "implausible"):  # test the commonest causes on the data
        from pinocal.workflows.diagnosis import diagnosis_text, try_hypotheses

        tested = diagnosis_text(*try_hypotheses(args.data, robot, kind, cal.noise_model), robot)
        message = message.replace("\nNo corrected URDF", f"\n{tested}\nNo corrected URDF", 1)
        message += "" if not tested or tested in message else f"\n{tested}"
    urdf, texts = None, dict[str, str]()
    if status == "calibrated":
        urdf, texts = _corrected_files(cal, robot, record)
    if kind == "pixels" and getattr(args, "estimate_intrinsics", False):
        import yaml

        from pinocal.vision.intrinsics import camera_info_dict

        fitted = cal.problem.nuisance(cal.result.x).intrinsics  # type: ignore[attr-defined]
        texts["camera_info.yaml"] = yaml.safe_dump(
            camera_info_dict(fitted, "camera"), sort_keys=False
        )
        record["estimated_intrinsics_file"] = "camera_info.yaml"
    lap("urdf")
    inputs = {"data": Path(args.data).resolve(), "validate": [Path(p).resolve() for p in files]}
    if not options.by_name(args):
        inputs["urdf"] = options.urdf_path(args).resolve()
    result = FileCalibration(record, cal, status, message, urdf, texts, stages, inputs)
    return replace(result, record=with_paths(record, inputs, folder))


def _read(path: Path, robot, kind: str, args: CalibrateOptions):  # noqa: ANN001, ANN202
    """The measurements of one file (the pixels kind needs the target and the intrinsics)."""
    if kind == "pixels":
        from pinocal.jobs import pixels

        return pixels.read(path, robot, args)
    from pinocal.observations import datafile

    return datafile.read_measurements(path, robot, kind)


def verdict(cal: Calibration) -> tuple[str, str]:
    """Whether a calibration is one to use, and if not why: (status, message)."""
    changed = any(c.kind == "mid-run change" for c in cal.clusters) and not cal.repaired
    if cal.implausible:
        return "implausible", (
            "the fit still gives physically implausible parameters after dropping them twice: "
            + "; ".join(f"{name}: {why}" for name, why in cal.implausible.items())
            + ". The data cannot determine this model: use a smaller --error-model or spread "
            "the configurations. No corrected URDF written."
        )
    if changed:
        return "frame changed", (
            "the measured frame changed during the run; a fit of both parts as one is not a "
            "calibration. No corrected URDF written."
        )
    if cal.goodness is not None and not cal.goodness.passed:
        first = ""
        if cal.clusters and not cal.repaired:  # the likeliest cause, found by name
            n = sum(len(c.rows) for c in cal.clusters)
            first = (
                f"{n} rows were measured in other frames (the clusters above), the likeliest "
                "cause of the misfit: --repair-flips gives each cluster its own measured-frame "
                "transform.\n"
            )
        return "inconsistent", f"{first}{cal.goodness.message()}\nNo corrected URDF written."
    if not cal.result.success:
        return "not converged", (
            f"the fit did not converge ({cal.result.message}); no corrected URDF written"
        )
    return "calibrated", ""


def _corrected_files(cal: Calibration, robot, record: dict) -> tuple[str, dict[str, str]]:  # noqa: ANN001
    """The corrected URDF text and the files beside it; ``record`` gains their names."""
    from pinocal.model.ur_kinematics import ur_kinematics_yaml
    from pinocal.model.urdf_writer import add_marker_links, corrected_urdf

    text, camera = corrected_urdf(robot, cal.calibrated)
    if record.get("points"):
        text = add_marker_links(text, camera, record["points"])
    if "target_frame" in record:  # two chains: the fitted board in its link
        from pinocal.io import pose_from_record
        from pinocal.model.urdf_writer import add_target_link

        board = pose_from_record(record["plate_pose"], "plate_pose")
        text, record["corrected_target_frame"] = add_target_link(
            text, record["target_frame"], board
        )
    record.update(
        corrected_urdf=f"{robot.name}_calibrated.urdf",
        corrected_camera_frame=camera,
        corrected_frame=camera,
    )
    files = {}
    ur_yaml = ur_kinematics_yaml(cal.calibrated, robot)
    if ur_yaml is not None:  # what ROS ur_description reads (kinematics_params)
        files[f"{robot.name}_kinematics.yaml"] = ur_yaml
        record["ur_kinematics"] = f"{robot.name}_kinematics.yaml"
    return text, files


def with_paths(record: dict, inputs: dict[str, Any], folder: str | Path) -> dict:
    """``record`` with its input paths as a record in ``folder`` refers to them (relative)."""
    if not inputs:
        return record
    validate = [portable_path(p, folder) for p in inputs["validate"]]
    paths = {
        "data": portable_path(inputs["data"], folder),
        "validate": ", ".join(validate) if validate else None,
        "validate_files": validate,
    }
    robot = dict(record["robot"])
    if "urdf" in inputs:
        robot["urdf"] = portable_path(inputs["urdf"], folder)
    return {**record, **paths, "robot": robot}
