"""A calibration's errors: on held-out data in the sensor's frame and units, relative-pose errors,
the fit's residual statistics, and the errors the parameter covariance predicts.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, cast

import numpy as np
import pinocchio as pin

from pinocal.fit.problem import Problem, make_kind
from pinocal.fit.robust import (
    KEEP,
    configuration_weights,
)
from pinocal.fit.solvers import calibrate
from pinocal.fit.uncertainty import Uncertainty
from pinocal.model.error_models.base import ErrorModel
from pinocal.model.kinematics import Kinematics
from pinocal.observations import Nuisance
from pinocal.observations.measurements import Measurements, PointMeasurements, average_poses
from pinocal.observations.target_in_camera import pairs, relative_measurements, relative_residuals
from pinocal.report.validation import ErrorStats
from pinocal.simulation.camera import (
    random_configurations,
)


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
