"""The two user workflows behind the CLI: simulate a data set, and calibrate from one."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pinocal.exceptions import InvalidInput, InvalidName, NotIdentifiable
from pinocal.fit.identifiability import (
    Identifiability,
    analyse,
    minimum_configurations,
    reference_identifiability,
)
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.solvers import CalibrationResult, LMOptions, PSOOptions, calibrate
from pinocal.fit.uncertainty import Uncertainty, covariance
from pinocal.model.error_models import GenericErrorModel, space_arm_error_model
from pinocal.model.error_models.base import ErrorModel
from pinocal.model.kinematics import Kinematics
from pinocal.model.robot import Robot, camera_pose
from pinocal.observations.measurements import Measurements
from pinocal.observations.target_in_camera import pairs, relative_measurements, relative_residuals
from pinocal.report.validation import ErrorStats
from pinocal.simulation.camera import (
    NoiseModel,
    Plate,
    Visibility,
    random_configuration,
    sample_calibration_configurations,
    sees_plate,
    simulate_raw,
)

log = logging.getLogger(__name__)
ERROR_MODELS = ("generic", "dh")


def make_error_model(robot: Robot, kind: str) -> ErrorModel:
    """The ``generic`` model of any arm, or the ``dh`` model (space arm only)."""
    if kind not in ERROR_MODELS:
        raise InvalidName("error model", kind, ERROR_MODELS)
    if kind == "generic":
        return GenericErrorModel(robot)
    if robot.name != "space_arm":
        raise InvalidInput("--error-model dh needs the space arm's D-H table; use generic")
    return space_arm_error_model(robot)


def place_plate(robot: Robot, rng: np.random.Generator, samples: int = 20000) -> Plate:
    """A plate on the base plane (z up) where random configurations see it most often."""
    data = robot.model.createData()
    poses = [camera_pose(robot, data, random_configuration(robot, rng)) for _ in range(samples)]
    reach = max(np.linalg.norm(T.translation[:2]) for T in poses)
    candidates = [
        Plate(pin.SE3(np.eye(3), np.array([f * reach, 0.0, 0.0])))
        for f in (0.3, 0.4, 0.5, 0.6, 0.7)
    ]
    seen = [sum(sees_plate(T, plate, Visibility()) for T in poses) for plate in candidates]
    best = int(np.argmax(seen))
    if seen[best] == 0:
        raise InvalidInput(
            "found no plate position on the base plane that the camera sees; "
            "give one with --plate x,y,z,roll,pitch,yaw"
        )
    return candidates[best]


def random_errors(
    model: ErrorModel, rng: np.random.Generator, sigma_length: float, sigma_angle: float
) -> np.ndarray:
    """Gaussian parameter errors: sigma_length [m] on lengths, sigma_angle [rad] on angles."""
    sigma = np.array([sigma_length if u == "m" else sigma_angle for u in model.units])
    return rng.normal(0.0, 1.0, model.size) * sigma


@dataclass(frozen=True)
class SimulatedData:
    """A simulated data set: configurations, every raw measurement, and the truth."""

    qs: np.ndarray
    raw: list
    p_true: np.ndarray
    plate: Plate
    noise: NoiseModel


def simulate_dataset(
    model: ErrorModel,
    p_true: np.ndarray,
    plate: Plate,
    n_poses: int,
    repetitions: int,
    noise: NoiseModel,
    rng: np.random.Generator,
) -> SimulatedData:
    """Visible configurations and noisy measurements of the robot with errors p_true."""
    if n_poses < 2:
        raise InvalidInput(f"--n-poses must be at least 2, got {n_poses}")
    qs = sample_calibration_configurations(model.robot, plate, n_poses, rng)
    raw = simulate_raw(model.apply(p_true), plate, qs, rng, noise, repetitions)
    return SimulatedData(qs, raw, p_true, plate, noise)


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
    measurements: Measurements,
    formulation: str,
    method: str,
    noise: NoiseModel,
    rng: np.random.Generator,
    validation: Measurements | None = None,
    show_progress: bool = False,
    max_iterations: int | None = None,
) -> Calibration:
    """Identify, fit, and assess a calibration from measurements.

    Raises:
        NotIdentifiable: The configurations identify fewer parameters than the arm allows.
    """
    full = Problem(model, measurements, formulation, k_w=default_kw(noise))
    ident = analyse(full)
    check_identifiable(full, ident, rng)
    problem = full.with_free(ident.free)
    budget = {} if max_iterations is None else {"max_iterations": max_iterations}
    lm, pso = LMOptions(**budget), PSOOptions(**budget)
    result = calibrate(problem, method, rng=rng, lm=lm, pso=pso, show_progress=show_progress)
    uncertainty = covariance(problem, result.x, noise)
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
        held_out = {
            "nominal": relative_errors(model, model.zeros(), validation),
            "calibrated": relative_errors(model, result.parameters, validation),
        }
    return Calibration(problem, ident, result, uncertainty, fit, held_out, calibrated, predicted)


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
    from pinocal.simulation.camera import random_configuration

    robot = problem.error_model.robot
    qs = np.array([random_configuration(robot, rng) for _ in range(n)])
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
    poses = problem.kinematics.poses(result.parameters, problem.measurements.qs)
    return average_poses([T * problem.measurements.pose(k) for k, T in enumerate(poses)])


def calibration_record(calibration: Calibration, robot_info: dict, extra: dict) -> dict:
    """The content of calibration.json (no timings: those go to timing.json)."""
    cal = calibration
    model, result, ident = cal.problem.error_model, cal.result, cal.identifiability
    errors = dict(zip(cal.problem.names, cal.uncertainty.standard_errors, strict=True))
    return {
        "robot": robot_info,
        **extra,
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
        "identified": list(ident.identified),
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
        "validation": cal.validation,
        "predicted_error": cal.predicted,
        "calibration_qs": cal.problem.measurements.qs.tolist(),
        "plate_pose": [float(v) for v in pin.SE3ToXYZQUAT(estimated_plate_pose(cal))],
    }
