"""calibration.json's record: the fit, its errors, the fixed frame, the markers and the
compliance."""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import numpy as np
import pinocchio as pin

from pinocal.fit import compliance as physical
from pinocal.fit.identifiability import (
    Identifiability,
)
from pinocal.io import labelled_pose
from pinocal.model.error_models.base import ErrorModel
from pinocal.model.error_models.compliance import SUFFIX, CompliantErrorModel
from pinocal.model.kinematics import Kinematics
from pinocal.model.robot import Robot, target_in_link, target_link
from pinocal.observations.measurements import Measurements, PointMeasurements
from pinocal.report.significance import parameter_table

if TYPE_CHECKING:
    from pinocal.workflows.pipeline import Calibration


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
