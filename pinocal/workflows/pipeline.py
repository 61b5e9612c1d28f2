"""The two user workflows behind the CLI: simulate a data set, and calibrate from one.

The calibration's pieces live beside it: the starting parameters in
:mod:`~pinocal.workflows.start`, the noise estimate in :mod:`~pinocal.workflows.noise_estimate`,
the implausible-estimate guard in :mod:`~pinocal.workflows.guard`, the errors (held out, sensor,
predicted) in :mod:`~pinocal.workflows.errors`, and calibration.json's record in
:mod:`~pinocal.workflows.records`.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pinocal.exceptions import InvalidInput, NotIdentifiable
from pinocal.fit import compliance as physical
from pinocal.fit.goodness import GoodnessOfFit, assess
from pinocal.fit.identifiability import (
    Identifiability,
    analyse,
    consistent_problem,
    minimum_configurations,
    reference_identifiability,
)
from pinocal.fit.noise import NoiseEstimate, residual_noise
from pinocal.fit.path import chosen_subset
from pinocal.fit.precision import Tolerance
from pinocal.fit.prior import Prior, free_with_prior
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.relabelling import Cluster, mid_run_change, relabellings, repaired
from pinocal.fit.robust import (
    KEEP,
    RobustFit,
    RobustOptions,
    configuration_weights,
    robust_calibrate,
)
from pinocal.fit.solvers import CalibrationResult, LMOptions, PSOOptions
from pinocal.fit.uncertainty import Uncertainty, covariance
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.error_models.base import ErrorModel

# the level's error model and the simulated target's placement, where pipeline's users find them
from pinocal.model.error_models.by_name import ERROR_MODELS as ERROR_MODELS
from pinocal.model.error_models.by_name import make_error_model as make_error_model
from pinocal.model.error_models.compliance import CompliantErrorModel
from pinocal.model.error_models.directions import restricted
from pinocal.model.robot import Robot
from pinocal.observations import POSE_KINDS
from pinocal.observations.measurements import Measurements, PointMeasurements, average_poses
from pinocal.simulation.camera import (
    NoiseModel,
    Plate,
    sample_calibration_configurations,
    sample_reference_configurations,
    simulate_raw,
)
from pinocal.simulation.placement import place_plate as place_plate
from pinocal.simulation.sensors import simulate_sensor
from pinocal.workflows.errors import PREDICT_SEED, _stats, held_out_errors, predicted_errors
from pinocal.workflows.errors import sensor_errors as sensor_errors
from pinocal.workflows.guard import MAX_GUARD_ROUNDS, implausible_estimates, with_precision, without
from pinocal.workflows.noise_estimate import estimate_noise as estimate_noise
from pinocal.workflows.noise_estimate import fit_noise, renoised
from pinocal.workflows.records import calibration_record as calibration_record
from pinocal.workflows.start import mount_columns as mount_columns
from pinocal.workflows.start import start_parameters

log = logging.getLogger(__name__)


def random_errors(
    model: ErrorModel, rng: np.random.Generator, sigma_length: float, sigma_angle: float
) -> np.ndarray:
    """Gaussian parameter errors: sigma_length [m] on lengths, sigma_angle [rad] on angles."""
    sigma = np.array([sigma_length if u == "m" else sigma_angle for u in model.units])
    return rng.normal(0.0, 1.0, model.size) * sigma


@dataclass(frozen=True)
class SimulatedData:
    """A simulated data set: configurations, every raw measurement, and the truth.

    Attributes:
        qs: Configurations, shape (N, nq).
        raw: Per configuration, the raw measurements (see :func:`simulate_sensor`).
        p_true: True parameter errors [m, rad].
        plate: The fixed frame (``plate.oMc``: target pose, or tracker pose for tracker kinds).
        noise: Sensor noise.
        observation: The observation kind.
        markers: Marker positions in the measured frame, shape (K, 3) [m] (point kind).
    """

    qs: np.ndarray
    raw: list
    p_true: np.ndarray
    plate: Plate
    noise: NoiseModel
    observation: str = "target-in-camera"
    markers: np.ndarray | None = None

    def measurements(self) -> Measurements | PointMeasurements:
        """The averaged measurements, as the file reader gives them (poses on SE(3))."""
        if self.observation == "point-in-tracker":
            K = 0 if self.markers is None else len(self.markers)
            rows = [
                (k, i, [x for j, x in group if j == i])
                for k, group in enumerate(self.raw)
                for i in range(K)
            ]
            return PointMeasurements(
                self.qs,
                np.array([k for k, _, _ in rows], dtype=int),
                np.array([i for _, i, _ in rows], dtype=int),
                np.array([np.mean(v, axis=0) for _, _, v in rows]).reshape(-1, 3),
                np.array([len(v) for _, _, v in rows], dtype=int),
                point_ids=tuple(range(K)),
            )
        T = np.array([average_poses(group).homogeneous for group in self.raw])
        return Measurements(self.qs, T, np.array([len(group) for group in self.raw]))


def simulate_dataset(
    model: ErrorModel,
    p_true: np.ndarray,
    plate: Plate,
    n_poses: int,
    repetitions: int,
    noise: NoiseModel,
    rng: np.random.Generator,
    observation: str = "target-in-camera",
    markers: np.ndarray | None = None,
    qs: np.ndarray | None = None,
    free: Callable[[np.ndarray], bool] | None = None,
) -> SimulatedData:
    """Configurations and noisy measurements of the robot with errors p_true.

    A camera's configurations see the target (:func:`sample_calibration_configurations`, each
    passing ``free`` if given, e.g. free of self-collision); a tracker's are spread over the joint
    range, away from singularities. ``qs`` overrides both. A compliant model's arm is measured
    where gravity bends it, at the readings qs.
    """
    if qs is None and n_poses < 2:
        raise InvalidInput(f"--n-poses must be at least 2, got {n_poses}")
    true = model.apply(p_true)  # the real camera sees the target with its true mount
    if qs is not None:
        qs = np.asarray(qs, dtype=float)
    elif observation == "target-in-camera":
        qs = sample_calibration_configurations(true, plate, n_poses, rng, free=free)
    else:
        qs = sample_reference_configurations(true, n_poses, rng)
    seen = model.deflect(p_true, qs) if isinstance(model, CompliantErrorModel) else qs
    if observation == "target-in-camera":
        raw = simulate_raw(true, plate, seen, rng, noise, repetitions)
    else:
        raw = simulate_sensor(observation, true, seen, plate.oMc, rng, noise, repetitions, markers)
    return SimulatedData(qs, raw, p_true, plate, noise, observation, markers)


@dataclass(frozen=True)
class Calibration:
    """Everything ``pinocal calibrate`` computed."""

    problem: Problem
    identifiability: Identifiability
    result: CalibrationResult
    uncertainty: Uncertainty
    fit: dict
    validation: dict | None
    calibrated: Robot
    predicted: dict
    goodness: GoodnessOfFit | None = None
    robust: RobustFit | None = None
    noise: NoiseEstimate | None = None
    implausible: dict[str, str] = dataclasses.field(default_factory=dict)
    clusters: tuple[Cluster, ...] = ()
    repaired: bool = False

    @property
    def noise_model(self) -> NoiseModel:
        """The noise the fit used (assumed if none was given or estimated)."""
        return NoiseModel() if self.noise is None else self.noise.noise

    def noise_record(self) -> dict:
        """The noise the fit used and its source, for calibration.json."""
        unit = self.problem.kind.length_unit
        if self.noise is None:
            return NoiseEstimate(NoiseModel(), "assumed").as_dict(unit)
        return self.noise.as_dict(unit)


def check_identifiable(problem: Problem, ident: Identifiability, rng: np.random.Generator) -> None:
    """Raise NotIdentifiable if the configurations identify less than the arm allows."""
    best = reference_identifiability(problem, rng)
    if ident.rank >= best.rank:
        return
    n, need = len(problem.measurements), minimum_configurations(best.rank, problem.formulation)
    lost = [name for name in ident.dropped if name not in best.dropped] or list(ident.dropped)
    advice = (
        f"at least {need} well-spread configurations are needed"
        if n < need
        else "spread the configurations over the workspace, moving every joint"
    )
    raise NotIdentifiable(
        f"the {n} calibration configurations identify only {ident.rank} of the {best.rank} "
        f"parameters this arm allows with the {problem.formulation!r} formulation; {advice}. "
        f"Not identifiable here (beyond the structural {len(best.dropped)}): " + ", ".join(lost)
    )


def run_calibration(
    model: ErrorModel,
    measurements: Measurements | PointMeasurements,
    formulation: str,
    method: str,
    noise: NoiseModel,
    rng: np.random.Generator,
    validation: Measurements | PointMeasurements | None = None,
    show_progress: bool = False,
    max_iterations: int | None = None,
    observation: str = "target-in-camera",
    start: str = "hand-eye",
    prior: Prior | None = None,
    robust: RobustOptions = RobustOptions(),
    scale_errors: bool = False,
    noise_source: str = "given",
    tolerance: Tolerance = Tolerance(),
    directions: str | None = None,
    repair_flips: bool = False,
    signed_compliance: bool = False,
    noise_estimate: NoiseEstimate | None = None,
) -> Calibration:
    """Identify, fit, and assess a calibration from measurements.

    Args:
        model: The error model.
        measurements: Calibration data of kind ``observation``.
        formulation: ``plate`` (absolute), or a relative one (target-in-camera only).
        method: Solver (``lm``, ``pso``, ``pso+lm``).
        noise: The sensor noise: given, assumed, or the start of its estimate (``noise_source``).
        rng: Random generator (PSO, reference identifiability).
        validation: Held-out data of the same kind.
        show_progress: Show progress bars.
        max_iterations: Solver iteration budget.
        observation: The observation kind.
        start: ``hand-eye`` (mount and fixed frame from a closed-form hand-eye solution of the
            data, when it explains them better than the nominal mount) or ``nominal``.
        prior: Tolerances of the parameter errors (MAP fit); every parameter with a tolerance
            is then estimated, identifiable or not (:func:`pinocal.fit.prior.free_with_prior`).
        robust: The robust loss (:mod:`pinocal.fit.robust`; off: plain least squares).
        scale_errors: Scale the covariance by the fitted residual (residual_scale^2).
        noise_source: ``given`` or ``assumed`` (``noise`` is used as it is, and the fit is
            judged against it), or ``estimated`` (from the fit's residual,
            :mod:`pinocal.fit.noise`).
        tolerance: What a parameter error could plausibly be: parameters the data determine
            worse are dropped (:mod:`pinocal.fit.precision`).
        directions: Estimate only these directions of the model
            (:data:`pinocal.workflows.crossval.DIRECTIONS`), None for all.
        repair_flips: Give each cluster of rows measured in one other frame
            (:mod:`pinocal.fit.relabelling`) its own frame, and fit again.
        signed_compliance: Allow a negative joint compliance (``--compliance signed``); by
            default a compliance is estimated only where the data see it, is >= 0, and is held
            at 0 under 2 standard errors (:mod:`pinocal.fit.compliance`).
        noise_estimate: With ``noise_source="estimated"``, the estimate already made of these
            data (:func:`~pinocal.workflows.noise_estimate.estimate_noise`, for the model
            selection): the fit is weighted by it, not estimated again. None: estimated here.

    Raises:
        NotIdentifiable: The configurations identify fewer parameters than the arm allows.
    """
    p0 = start_parameters(model, measurements, observation, start)
    full = Problem(
        model, measurements, formulation, None, default_kw(noise), p0, observation, None, prior
    )
    # Identifiability from the configurations, not the residuals: at zero residual, so that
    # inconsistent data cannot create rank through the residual-dependent Jlog6 factors.
    ident = analyse(consistent_problem(full))
    check_identifiable(full, ident, rng)
    lm, pso = LMOptions(), PSOOptions()
    if max_iterations is not None:
        lm = LMOptions(max_iterations=max_iterations)
        pso = PSOOptions(max_iterations=max_iterations)
    estimate = NoiseEstimate(noise, noise_source)
    if noise_source == "estimated":
        estimate = noise_estimate or fit_noise(
            full.with_free(free_with_prior(ident.free, prior)), robust, noise, lm
        )
        noise = estimate.noise
        full = renoised(full, noise)
    free = restricted(model, free_with_prior(ident.free, full.prior), directions)
    pool = restricted(model, range(model.size), directions)  # stand-ins for near-gauge ones
    precision = chosen_subset(full, free, noise, tolerance, pool)
    unseen = physical.visible(full, precision.free, noise)[1]  # compliances the data cannot see
    precision = physical.dropping(precision, full, unseen)
    rounds = 0
    while True:
        problem = full.with_free(precision.free)
        fitted = robust_calibrate(
            problem, noise, robust, method, rng=rng, lm=lm, pso=pso, show_progress=show_progress
        )
        problem, result = fitted.problem, fitted.result  # with the robust row weights, if any
        uncertainty = covariance(problem, result.x, noise)
        implausible_ = implausible_estimates(problem, result.x, uncertainty, tolerance)
        held = {}
        if not implausible_:  # judged at the noise the errors will be quoted at
            judged = uncertainty
            if noise_source == "estimated" and isinstance(model, CompliantErrorModel):
                kept = None
                if robust.loss != "off":
                    kept = np.flatnonzero(fitted.units <= robust.threshold)
                refined = residual_noise(problem, result.x, kept)
                judged = covariance(problem, result.x, refined.noise)
            held = physical.held(problem, result.x, judged, signed_compliance)
        if held:  # a negative compliance or one under 2 SE: held at 0, and fitted again
            log.info("joint compliance held at 0: %s", physical.words(held))
            precision = physical.dropping(precision, problem, held)
            continue
        rounds += 1
        if not implausible_ or rounds >= MAX_GUARD_ROUNDS:
            break
        precision = without(precision, problem, implausible_)
    clusters = frame_clusters(problem, result.x)
    if repair_flips and clusters and isinstance(measurements, Measurements):
        log.warning("repairing: %s", "; ".join(c.words() for c in clusters))
        again = run_calibration(
            model,
            repaired(measurements, clusters),
            formulation,
            method,
            noise,
            rng,
            validation,
            show_progress,
            max_iterations,
            observation,
            start,
            prior,
            robust,
            scale_errors,
            noise_source,
            tolerance,
            directions,
            signed_compliance=signed_compliance,
        )
        return dataclasses.replace(again, clusters=clusters, repaired=True)
    if noise_source == "estimated":  # the noise this fit's residual gives, for its errors
        rows = np.flatnonzero(fitted.units <= robust.threshold) if robust.loss != "off" else None
        estimate = residual_noise(problem, result.x, rows)
        noise = estimate.noise
        uncertainty = covariance(problem, result.x, noise)
    outliers = fitted.units > robust.threshold if robust.loss != "off" else None
    goodness = assess(problem, result.x, noise, uncertainty.residual_scale, outliers, estimate)
    if scale_errors:
        uncertainty = uncertainty.scaled()
    predicted = predicted_errors(
        problem, result.x, uncertainty, np.random.default_rng(PREDICT_SEED)
    )
    fit = {
        "nominal": _stats(problem.errors(problem.x0())),
        "calibrated": _stats(problem.errors(result.x)),
    }
    calibrated = model.apply(result.parameters)
    held_out = None
    if validation is not None:
        held_out = held_out_errors(problem, result.x, validation)
    return Calibration(
        problem,
        with_precision(ident, precision),
        result,
        uncertainty,
        fit,
        held_out,
        calibrated,
        predicted,
        goodness,
        fitted,
        estimate,
        implausible_,
        clusters,
    )


def frame_clusters(problem: Problem, x: np.ndarray) -> tuple[Cluster, ...]:
    """Rows of a pose kind measured in one other frame: relabelled outliers, a mid-run change."""
    if problem.observation not in POSE_KINDS or problem.formulation != "plate":
        return ()
    outliers = configuration_weights(problem) < KEEP
    clusters = relabellings(problem, x, outliers)
    change = mid_run_change(problem, x, outliers)
    return clusters + (() if change is None else (change,))


def check_configurations(
    robot: Robot,
    measurements: Measurements | PointMeasurements,
    observation: str,
    formulation: str,
    rng: np.random.Generator,
) -> None:
    """Raise NotIdentifiable if the configurations identify less of the generic model than the
    arm allows (before a model is chosen: the message then names the arm's parameters)."""
    model = GenericErrorModel(robot)
    full = Problem(model, measurements, formulation, None, None, None, observation)
    check_identifiable(full, analyse(consistent_problem(full)), rng)
