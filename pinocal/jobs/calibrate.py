"""Calibrating an arm from measurement files: the job behind ``pinocal calibrate``.

:func:`calibrate_job` is the job: a function of its :class:`CalibrateOptions` (the command's
options, by the names of its flags, ``--noise-mm`` as ``noise_mm``; declared in
:mod:`pinocal.jobs.calibrate_options`), which the CLI makes from its flags;
:func:`calibrate_files` is its keyword form. Both return a :class:`FileCalibration`
(:mod:`pinocal.jobs.calibrate_result`), which holds what ``calibration.json`` holds and the
corrected URDF text; nothing is written until :meth:`FileCalibration.write`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pinocal.io import speaks_python
from pinocal.jobs import options
from pinocal.jobs.calibrate_options import CalibrateOptions
from pinocal.jobs.calibrate_result import (
    STATUSES,
    FileCalibration,
    corrected_files,
    verdict,
    with_paths,
)
from pinocal.jobs.keywords import options_from_keywords, robot_values

if TYPE_CHECKING:
    from pinocal.fit.prior import Prior
    from pinocal.model.error_models import ErrorModel
    from pinocal.workflows.crossval import Candidate, Selection
    from pinocal.workflows.pipeline import Calibration

__all__ = [
    "STATUSES",
    "CalibrateOptions",
    "FileCalibration",
    "calibrate_files",
    "calibrate_job",
    "verdict",
]


@dataclass(frozen=True)
class Fitted:
    """The model selection's pick and its fit (:func:`calibrate_job`)."""

    candidate: Candidate
    selection: Selection | None
    model: ErrorModel
    prior: Prior | None
    truth: dict | None
    cal: Calibration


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
    args = options_from_keywords(CalibrateOptions, values)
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
    import numpy as np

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
        urdf, texts = corrected_files(cal, robot, record)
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
