"""The two user workflows behind the CLI: simulate a data set, and calibrate from one."""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import pinocchio as pin

from pinocal.exceptions import InvalidInput, InvalidName, NotIdentifiable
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
from pinocal.fit.precision import Precision, Tolerance, implausible, limits
from pinocal.fit.prior import Prior, free_with_prior, prior_scale
from pinocal.fit.problem import Problem, default_kw, make_kind
from pinocal.fit.relabelling import Cluster, mid_run_change, relabellings, repaired
from pinocal.fit.robust import (
    KEEP,
    RobustFit,
    RobustOptions,
    configuration_weights,
    robust_calibrate,
)
from pinocal.fit.solvers import CalibrationResult, LMOptions, PSOOptions, calibrate
from pinocal.fit.uncertainty import Uncertainty, covariance
from pinocal.io import labelled_pose
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.error_models.base import ErrorModel

# the level's error model and the simulated target's placement, where pipeline's users find them
from pinocal.model.error_models.by_name import ERROR_MODELS as ERROR_MODELS
from pinocal.model.error_models.by_name import make_error_model as make_error_model
from pinocal.model.error_models.compliance import SUFFIX, CompliantErrorModel
from pinocal.model.error_models.directions import restricted
from pinocal.model.kinematics import Kinematics
from pinocal.model.robot import Robot, target_in_link, target_link
from pinocal.observations import POSE_KINDS, Nuisance
from pinocal.observations.handeye import hand_eye_B, hand_eye_residual, solve_hand_eye
from pinocal.observations.measurements import Measurements, PointMeasurements, average_poses
from pinocal.observations.target_in_camera import pairs, relative_measurements, relative_residuals
from pinocal.report.significance import parameter_table
from pinocal.report.validation import ErrorStats
from pinocal.simulation.camera import (
    NoiseModel,
    Plate,
    random_configurations,
    sample_calibration_configurations,
    sample_reference_configurations,
    simulate_raw,
)
from pinocal.simulation.placement import place_plate as place_plate
from pinocal.simulation.sensors import simulate_sensor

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
        estimate = fit_noise(full.with_free(free_with_prior(ident.free, prior)), robust, noise, lm)
        noise = estimate.noise
        full = renoised(full, noise)
    free = restricted(model, free_with_prior(ident.free, full.prior), directions)
    precision = chosen_subset(full, free, noise, tolerance)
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


#: Fits at most, each after the implausible estimates of the one before were dropped.
MAX_GUARD_ROUNDS = 3


def fit_noise(
    problem: Problem, robust: RobustOptions, noise: NoiseModel, lm: LMOptions, rounds: int = 4
) -> NoiseEstimate:
    """The noise the residual of ``problem``'s fit gives (its robust loss's outliers left out).

    The first fit has the Cauchy loss at the starting noise (gross errors, such as flipped
    rows, lose their influence whatever the noise), its noise from the median row (robust to up
    to half the rows being gross errors); each next fit has the user's robust loss at the
    estimate before it, whose inliers give the next estimate, until it moves by less than 5 %.
    """
    estimate = NoiseEstimate(noise, "estimated")
    options = RobustOptions("cauchy", robust.threshold)  # gross errors lose all influence
    for k in range(rounds):
        weighted = renoised(problem, estimate.noise)
        fitted = robust_calibrate(weighted, estimate.noise, options, "lm", lm=lm)
        rows = None  # the first estimate from the median row: the noise may be far off
        if k and options.loss != "off":
            rows = np.flatnonzero(fitted.units <= options.threshold)
        new = residual_noise(fitted.problem, fitted.result.x, rows, robust=rows is None)
        close = np.allclose(
            [new.noise.sigma_position, new.noise.sigma_angle],
            [estimate.noise.sigma_position, estimate.noise.sigma_angle],
            rtol=0.05,
        )
        estimate = new
        if k and close:
            break
        options = robust
    log.info("noise estimated from the residual: %s", estimate.words(problem.kind.length_unit))
    return estimate


def frame_clusters(problem: Problem, x: np.ndarray) -> tuple[Cluster, ...]:
    """Rows of a pose kind measured in one other frame: relabelled outliers, a mid-run change."""
    if problem.observation not in POSE_KINDS or problem.formulation != "plate":
        return ()
    outliers = configuration_weights(problem) < KEEP
    clusters = relabellings(problem, x, outliers)
    change = mid_run_change(problem, x, outliers)
    return clusters + (() if change is None else (change,))


def renoised(problem: Problem, noise: NoiseModel) -> Problem:
    """``problem`` weighted for ``noise``: its k_w, and its prior's row scale."""
    prior = problem.prior
    if prior is not None:
        scale = prior_scale(noise.sigma_position, problem.measurements.repetitions)
        prior = dataclasses.replace(prior, scale=scale)
    k_w = default_kw(noise) if noise.sigma_angle > 0 else problem.k_w
    return problem._with(k_w=k_w, prior=prior)  # noqa: SLF001


def implausible_estimates(
    problem: Problem, x: np.ndarray, uncertainty: Uncertainty, tolerance: Tolerance
) -> dict[str, str]:
    """The estimated parameters beyond :data:`pinocal.fit.precision.BOUND_FACTOR` tolerances
    (the measured frame's mount excepted: it may be anything; a revolute joint's zero offset
    excepted where the data determine it: :data:`pinocal.fit.precision.DETERMINED_SE`)."""
    model = problem.error_model
    free = list(problem.free)
    names = [model.names[i] for i in free]
    units = [model.units[i] for i in free]
    offsets = [n for n, u in zip(names, units, strict=True) if n.endswith(".offset") and u == "rad"]
    return implausible(
        names,
        units,
        problem.parameters(x)[free],
        uncertainty.standard_errors[: len(free)],
        tolerance,
        [name for name in names if "_mount." in name],
        limits(tolerance, problem)[free],
        offsets,
    )


def without(precision: Precision, problem: Problem, bad: dict[str, str]) -> Precision:
    """``precision`` with the parameters ``bad`` dropped, each for its reason."""
    names = problem.error_model.names
    drop = [names.index(name) for name in bad]
    reasons = {
        **precision.reasons,
        **{
            name: f"the fit gave an implausible value ({why}): dropped" for name, why in bad.items()
        },
    }
    log.warning("dropped after the fit (implausible): %s", ", ".join(bad))
    return dataclasses.replace(
        precision,
        free=tuple(i for i in precision.free if i not in drop),
        dropped=precision.dropped + tuple(drop),
        reasons=reasons,
    )


def with_precision(ident: Identifiability, precision: Precision) -> Identifiability:
    """The identifiable set after the noise analysis: the algebraic one less what it dropped."""
    names = ident.names
    dropped = sorted(set(ident.dropped) | {names[i] for i in precision.dropped}, key=names.index)
    return dataclasses.replace(
        ident,
        identified=tuple(names[i] for i in precision.free),
        dropped=tuple(dropped),
        reasons={**ident.reasons, **precision.reasons},
        free=precision.free,
    )


def estimate_noise(
    robot: Robot,
    measurements: Measurements | PointMeasurements,
    observation: str,
    formulation: str,
    robust: RobustOptions,
    noise: NoiseModel,
) -> NoiseEstimate:
    """The sensor noise that explains the residual of the generic model's fit of the data
    (:func:`fit_noise`), for data whose noise nobody measured."""
    model = GenericErrorModel(robot)
    p0 = start_parameters(model, measurements, observation, "hand-eye")
    full = Problem(model, measurements, formulation, None, default_kw(noise), p0, observation)
    free = analyse(consistent_problem(full)).free
    return fit_noise(full.with_free(free), robust, noise, LMOptions())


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


START_METHODS = ("hand-eye", "nominal")


def mount_columns(model: ErrorModel) -> list[int] | None:
    """Columns of the measured frame's 6-D mount in a generic model, else None."""
    names = model.names
    prefix = f"{model.robot.camera_frame}_mount."
    columns = [i for i, name in enumerate(names) if name.startswith(prefix)]
    return columns if len(columns) == 6 else None


def start_parameters(
    model: ErrorModel, measurements: Measurements | PointMeasurements, observation: str, start: str
) -> np.ndarray:
    """The starting parameter errors: zero, with the mount from the hand-eye solution if it fits.

    Only pose kinds with a 6-D mount parameter (the generic model) get a hand-eye start; markers
    absorb the mount of the point kind, whose fixed frame the kind registers linearly itself.
    """
    if start not in START_METHODS:
        raise InvalidName("start", start, START_METHODS)
    p0 = model.zeros()
    columns = mount_columns(model)
    too_few = len(measurements) < 3  # the identifiability check then says what is missing
    if start == "nominal" or columns is None or observation not in POSE_KINDS or too_few:
        return p0
    mount = _hand_eye_mount(model, cast(Measurements, measurements), observation)  # a pose kind
    if mount is not None:
        p0[columns] = mount
    return p0


#: The last hand-eye start: its robot and data (by identity), kind, and mount correction. Every
#: error model is the nominal robot at zero errors, so the candidates of one calibration (the
#: ladder's, then the fit of its pick) share one start: it is solved once, not per candidate.
_LAST_START: list[tuple[Robot, Measurements, str, np.ndarray | None]] = []


def _hand_eye_mount(
    model: ErrorModel, measurements: Measurements, observation: str
) -> np.ndarray | None:
    """The mount correction log6(X) of the hand-eye solution, None where it explains the data
    no better than the nominal mount (or the hand-eye equations are degenerate)."""
    for robot, data, kind, mount in _LAST_START:
        if robot is model.robot and data is measurements and kind == observation:
            return None if mount is None else mount.copy()
    mount = _solve_mount(model, measurements, observation)
    _LAST_START[:] = [(model.robot, measurements, observation, mount)]
    return None if mount is None else mount.copy()


def _solve_mount(
    model: ErrorModel, measurements: Measurements, observation: str
) -> np.ndarray | None:
    A = Kinematics(model).poses(model.zeros(), measurements.qs)
    B = hand_eye_B(observation, measurements)
    try:
        X, Z = solve_hand_eye(A, B)
    except NotIdentifiable as exc:
        log.warning("no hand-eye start, using the nominal mount: %s", exc)
        return None
    Z_nominal = A[0] * B[0].inverse()
    if hand_eye_residual(A, B, X, Z) >= hand_eye_residual(A, B, pin.SE3.Identity(), Z_nominal):
        return None
    log.info("hand-eye start: mount corrected by %s", np.round(pin.log6(X).vector, 4))
    return pin.log6(X).vector


def held_out_errors(
    problem: Problem, x: np.ndarray, validation: Measurements | PointMeasurements
) -> dict:
    """Errors on held-out data of the problem's kind, in the sensor's frame and units.

    Every nuisance frame (fixed frame, markers) is carried over from the fit, never re-fitted;
    the ``nominal`` row fits the nominal model's frames alone on the calibration data, so that
    both rows are judged the same way. Target-in-camera data also get the relative-pose errors
    (all pairs), which need no frame at all.
    """
    frames_only = problem.with_free(())
    nominal_x = calibrate(frames_only, "lm").x if frames_only.size else frames_only.x0()
    out = {
        "nominal": sensor_errors(frames_only, nominal_x, validation),
        "calibrated": sensor_errors(problem, x, validation),
    }
    if problem.observation == "target-in-camera":
        model = problem.error_model
        out["relative"] = {
            "nominal": relative_errors(model, problem.p0, cast(Measurements, validation)),
            "calibrated": relative_errors(
                model, problem.parameters(x), cast(Measurements, validation)
            ),
        }
    return out


def sensor_errors(
    problem: Problem, x: np.ndarray, validation: Measurements | PointMeasurements
) -> dict:
    """Position [mm] (and orientation [mrad]) errors of the predicted against the measured data.

    Pose kinds compare the predicted and measured poses (target in camera, or measured frame in
    the tracker); the point kind compares marker positions in the tracker frame. A relative
    formulation, which estimates no target pose, takes the mean of the data's target poses.
    """
    kind = make_kind(problem.observation, validation, "plate")
    p = problem.parameters(x)
    nuisance = problem.nuisance(x)
    if nuisance.frame is None:  # relative formulation: place the target from the fit's data
        poses = problem.kinematics.poses(p, problem.measurements.qs)
        measured = cast(Measurements, problem.measurements)  # relative: target-in-camera
        kept = np.flatnonzero(configuration_weights(problem) >= KEEP).tolist()  # not outliers
        nuisance = Nuisance(average_poses([poses[k] * measured.pose(k) for k in kept]))
    poses = problem.kinematics.poses(p, validation.qs)
    predicted = kind.measure(None, poses, nuisance)
    if hasattr(validation, "uv"):  # pixels: reprojection errors [px] of the held-out detections
        pixels = np.linalg.norm(kind.errors(poses, nuisance), axis=1)
        config = np.asarray(validation.config)  # type: ignore[union-attr]  # pixel entries
        per_px = [[int(k), float(e)] for k, e in zip(config, pixels, strict=True)]
        at_target = 1e3 * pixels * _depths(poses, nuisance, validation) / _focal(nuisance)
        return {
            "pixel_rms_px": float(np.sqrt(np.mean(pixels**2))),
            "pixel_max_px": float(pixels.max()),
            "target_rms_mm": float(np.sqrt(np.mean(at_target**2))),
            "target_max_mm": float(at_target.max()),
            "per_entry_px": per_px,
        }
    if isinstance(validation, PointMeasurements):
        position = np.linalg.norm(predicted.xyz - validation.xyz, axis=1)
        stats = {"position_rms_mm": _rms_mm(position), "position_max_mm": 1e3 * position.max()}
        per = [[int(k), float(e) * 1e3] for k, e in zip(validation.config, position, strict=True)]
        return {**stats, "per_entry_mm": per}
    position = np.linalg.norm(predicted.tMc[:, :3, 3] - validation.tMc[:, :3, 3], axis=1)
    orientation = np.array(
        [
            np.linalg.norm(pin.log3(a[:3, :3].T @ b[:3, :3]))
            for a, b in zip(predicted.tMc, validation.tMc, strict=True)
        ]
    )
    out: dict[str, Any] = dict(ErrorStats.of(position, orientation).as_dict())
    out["per_configuration"] = [
        [float(a) * 1e3, float(b) * 1e3] for a, b in zip(position, orientation, strict=True)
    ]
    return out


def _depths(poses: Sequence[pin.SE3], nuisance: Nuisance, pixels: Any) -> np.ndarray:
    """Depth [m] of each pixel entry's target point in its camera frame."""
    oMt = nuisance.frame
    assert oMt is not None  # the pixels kind always estimates the target pose
    points = [
        poses[k].actInv(oMt.act(P)) for k, P in zip(pixels.config, pixels.points, strict=True)
    ]
    return np.array([X[2] for X in points])


def _focal(nuisance: Nuisance) -> float:
    """Mean focal length [px] of the intrinsics of a pixels kind's nuisance."""
    intrinsics = nuisance.intrinsics  # type: ignore[attr-defined]  # PixelNuisance
    return 0.5 * (intrinsics.fx + intrinsics.fy)


def _rms_mm(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values)))) * 1e3


PREDICT_SEED = 20111087  # fixed: the same random workspace configurations on every run


def predicted_errors(
    problem: Problem,
    x: np.ndarray,
    uncertainty: Uncertainty,
    rng: np.random.Generator,
    n: int = 100,
) -> dict:
    """RMS camera-pose error the parameter covariance predicts, over random configurations.

    It is the error of the identified parameters only (the ``aligned`` view): what the noise of
    the measurements leaves, not what the unidentifiable gauge adds.
    """
    from pinocal.fit.uncertainty import predicted_pose_rms

    robot = problem.error_model.robot
    qs = random_configurations(robot, rng, n)
    position, orientation = predicted_pose_rms(problem, x, uncertainty.covariance, qs)
    at_data = predicted_pose_rms(problem, x, uncertainty.covariance, problem.measurements.qs)
    return {
        "workspace": {
            "position_rms_mm": position * 1e3,
            "orientation_rms_mrad": orientation * 1e3,
            "n_configurations": n,
        },
        "calibration_configurations": {
            "position_rms_mm": at_data[0] * 1e3,
            "orientation_rms_mrad": at_data[1] * 1e3,
        },
    }


def _stats(errors: np.ndarray) -> dict[str, float]:
    if errors.shape[1] == 2:  # reprojection errors [px]
        pixels = np.linalg.norm(errors, axis=1)
        rms = float(np.sqrt(np.mean(pixels**2)))
        return {"pixel_rms_px": rms, "pixel_max_px": float(pixels.max())}
    if errors.shape[1] == 3:  # marker positions: no orientation
        position = np.linalg.norm(errors, axis=1)
        return {"position_rms_mm": _rms_mm(position), "position_max_mm": 1e3 * position.max()}
    return ErrorStats.of(
        np.linalg.norm(errors[:, :3], axis=1), np.linalg.norm(errors[:, 3:], axis=1)
    ).as_dict()


def relative_errors(model: ErrorModel, p: np.ndarray, measurements: Measurements) -> dict:
    """Relative-pose errors (all pairs) of held-out measurements under parameters p."""
    index = pairs(len(measurements), "all-pairs")
    poses = Kinematics(model).poses(p, measurements.qs)
    errors = relative_residuals(poses, relative_measurements(measurements, index), index)
    return _stats(errors)


def estimated_plate_pose(calibration: Calibration) -> pin.SE3:
    """The plate pose in the base: estimated directly (plate formulation) or averaged from data."""
    from pinocal.observations.measurements import average_poses

    problem, result = calibration.problem, calibration.result
    direct = problem.plate_pose(result.x)
    if direct is not None:
        return direct
    measured = cast(Measurements, problem.measurements)  # relative: target-in-camera
    poses = problem.kinematics.poses(result.parameters, measured.qs)
    return average_poses([T * measured.pose(k) for k, T in enumerate(poses)])


def recorded_plate_pose(calibration: Calibration) -> pin.SE3:
    """The plate pose as calibration.json gives it: in the base, or for a target on the robot
    (two chains) in the link that carries it."""
    pose = estimated_plate_pose(calibration)
    robot = calibration.problem.error_model.robot
    return pose if robot.target_frame is None else target_in_link(robot, pose)


def recorded_target_frame(robot: Robot) -> dict:
    """``target_frame`` of calibration.json: the link that carries the target (two chains)."""
    return {} if robot.target_frame is None else {"target_frame": target_link(robot)[0]}


def calibration_record(calibration: Calibration, robot_info: dict, extra: dict) -> dict:
    """The content of calibration.json (no timings: those go to timing.json).

    Its format is :data:`pinocal.report.schema.SCHEMA_VERSION`, described by the JSON Schema of
    :func:`pinocal.report.schema.calibration_schema`; ``units`` gives the unit of every value.
    """
    from pinocal.report.schema import SCHEMA_VERSION, units_block

    cal = calibration
    model, result, ident = cal.problem.error_model, cal.result, cal.identifiability
    errors = dict(zip(cal.problem.names, cal.uncertainty.standard_errors, strict=True))
    return {
        "schema_version": SCHEMA_VERSION,
        "units": units_block(model),
        "robot": robot_info,
        **extra,
        "observation": cal.problem.observation,
        "error_model": robot_info.get("error_model", "generic"),
        "formulation": cal.problem.formulation,
        "method": result.method,
        "k_w": cal.problem.k_w,
        "n_configurations": len(cal.problem.measurements),
        "n_measurements": int(cal.problem.measurements.repetitions.sum()),
        "success": result.success,
        "message": result.message,
        "parameters": result.as_dict(),
        "standard_errors": {k: float(v) for k, v in errors.items() if k in model.names},
        "plate_standard_errors": {k: float(v) for k, v in errors.items() if k.startswith("plate.")},
        "covariance": {  # of the estimated unknowns (`estimated`, then the fixed frame's)
            "names": list(cal.problem.names),
            "matrix": cal.uncertainty.covariance.tolist(),
        },
        "identified": list(ident.identified),
        "estimated": [model.names[i] for i in cal.problem.free],
        "parameter_table": parameter_table(
            [model.names[i] for i in cal.problem.free],
            dict(zip(model.names, model.units, strict=True)),
            result.as_dict(),
            errors,
        ),
        "dropped": {name: ident.reasons[name] for name in ident.dropped},
        "rank": ident.rank,
        "rank_tol": ident.tol,
        "singular_values": [float(s) for s in ident.singular_values],
        "fit": {
            "cost_initial": result.initial_cost,
            "cost": result.cost,
            "nit": result.nit,
            "nfev": result.nfev,
            "cost_history": [float(c) for c in result.cost_history],
            "residual_scale": cal.uncertainty.residual_scale,
            "residuals": cal.fit,
        },
        "goodness_of_fit": None if cal.goodness is None else cal.goodness.as_dict(),
        "robust": None if cal.robust is None else cal.robust.as_dict(),
        "standard_errors_scaled_by": cal.uncertainty.scaled_by,
        "validation": cal.validation,
        "predicted_error": cal.predicted,
        "calibration_qs": cal.problem.measurements.qs.tolist(),
        **recorded_target_frame(model.robot),
        "plate_pose": labelled_pose(recorded_plate_pose(cal)),
        "fixed_frame_pose": labelled_pose(recorded_plate_pose(cal)),
        "points": marker_points(cal),
        "start": {
            "method": "hand-eye" if np.any(cal.problem.p0 != 0) else "nominal",
            "p0": {k: float(v) for k, v in model.as_dict(cal.problem.p0).items() if v != 0},
        },
        "compliance": compliance_block(
            model,
            result.parameters,
            errors,
            cal.problem.measurements.qs,
            physical.urdf_alone(cal.problem, result.x),
            held_compliance(model, ident),
        ),
    }


def held_compliance(model: ErrorModel, ident: Identifiability) -> dict[str, str]:
    """{joint: why its compliance is 0} (not seen, negative, under 2 SE, not identifiable)."""
    if not isinstance(model, CompliantErrorModel):
        return {}
    names = model.names[model.n_geometric :]
    return {n[: -len(SUFFIX)]: ident.reasons[n] for n in names if n in ident.reasons}


def compliance_block(
    model: ErrorModel,
    p: np.ndarray,
    errors: dict[str, float],
    qs: np.ndarray,
    fit: dict | None = None,
    held: dict[str, str] | None = None,
) -> dict | None:
    """calibration.json's ``compliance`` (:mod:`pinocal.compliance`), with the deflection at
    each calibration configuration (:func:`deflections`), the URDF alone against the data
    (``fit``: :func:`pinocal.fit.compliance.urdf_alone`) and why a joint's compliance is held
    at 0 (``held``); None for a geometric model."""
    if not isinstance(model, CompliantErrorModel):
        return None
    from pinocal.compliance import compliance_of, compliance_record

    block = compliance_record(compliance_of(model, p, errors), model.robot)
    block["deflection"] = deflections(model, p, qs)
    block["fit"] = fit
    block["held"] = held or {}
    return block


def deflections(model: CompliantErrorModel, p: np.ndarray, qs: np.ndarray) -> dict:
    """How far gravity moves the measured frame at each configuration: the calibrated model at
    the readings against its geometry alone (no deflection), position [mm] and angle [mrad]."""
    bent = Kinematics(model).poses(p, qs)
    rigid = Kinematics(model.geometric).poses(p[: model.n_geometric], qs)
    position = 1e3 * np.linalg.norm(bent.translations - rigid.translations, axis=1)
    angle = 1e3 * np.array(
        [
            np.linalg.norm(pin.log3(a.T @ b))
            for a, b in zip(rigid.rotations, bent.rotations, strict=True)
        ]
    )
    return {
        "per_configuration": [[float(a), float(b)] for a, b in zip(position, angle, strict=True)],
        "position_max_mm": float(position.max(initial=0.0)),
        "position_rms_mm": float(np.sqrt(np.mean(position**2))) if len(position) else 0.0,
        "orientation_max_mrad": float(angle.max(initial=0.0)),
    }


def marker_points(calibration: Calibration) -> dict[str, list[float]] | None:
    """Estimated marker positions {id: [x, y, z] [m]} in the measured frame (point kind)."""
    problem = calibration.problem
    if not isinstance(problem.measurements, PointMeasurements):
        return None
    points = problem.nuisance(calibration.result.x).points
    ids = problem.measurements.point_ids
    return {str(i): [float(v) for v in p] for i, p in zip(ids, points, strict=True)}
