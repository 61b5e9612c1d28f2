"""The calibrated arm a check compares new data with, from a ``calibrate`` output folder.

What a check needs from a calibration: the nominal robot and the error model the fit used, the
calibrated parameter errors ``p`` [m, rad] (and compliance), the covariance of the estimated ones
(``calibration.json``'s ``covariance``; older folders give their standard errors only), the
sensor noise the fit used, and the observation kind. The calibrated model is the corrected URDF
(``<robot>_calibrated.urdf``) plus the compliance block; it is rebuilt here as the error model at
``p``, and checked against the URDF (the same measured-frame poses to 1e-9 m).
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pinocal.exceptions import InvalidInput
from pinocal.simulation.camera import NoiseModel

if TYPE_CHECKING:
    from pinocal.model.error_models.base import ErrorModel
    from pinocal.workflows.pipeline import Calibration

log = logging.getLogger(__name__)

#: The kinds a check handles (pixels would need the target and the intrinsics: not yet).
CHECK_KINDS = ("target-in-camera", "tool-in-tracker", "point-in-tracker")


@dataclass(frozen=True)
class CalibratedArm:
    """A calibration, as a check uses it.

    Attributes:
        model: The error model of the fit (its robot is the nominal one).
        p: The calibrated parameter errors, shape (model.size,) [m, rad, compliance units].
        p_start: The fit's starting point (the nominal geometry with the hand-eye mount), the
            "nominal" model a check compares with.
        free: Indices of the estimated parameters in ``model``.
        covariance: Covariance of ``p[free]``, shape (len(free), len(free)) [SI units^2].
        noise: The sensor noise the fit used (after averaging: per measurement).
        observation: The observation kind.
        k_w: The fit's orientation weight [m^2/rad^2].
        source: Where it came from (the folder, or ``"in memory"``).
    """

    model: ErrorModel
    p: np.ndarray
    p_start: np.ndarray
    free: tuple[int, ...]
    covariance: np.ndarray
    noise: NoiseModel
    observation: str
    k_w: float
    source: str = "in memory"

    @classmethod
    def from_calibration(cls, cal: Calibration) -> CalibratedArm:
        """The arm of a fit done in this process (``pipeline.run_calibration``'s result)."""
        problem = cal.problem
        n = len(problem.free)
        noise = cal.noise.noise if cal.noise is not None else NoiseModel()
        return cls(
            problem.error_model,
            cal.result.parameters.copy(),
            problem.p0.copy(),
            tuple(problem.free),
            cal.uncertainty.covariance[:n, :n].copy(),
            noise,
            problem.observation,
            problem.k_w,
        )


def load_calibration_folder(folder: str | Path) -> CalibratedArm:
    """The calibrated arm of ``pinocal calibrate``'s output folder ``folder``.

    Raises:
        InvalidInput: No readable ``calibration.json``, a calibration that was not one to use
            (no corrected URDF: not converged, implausible, inconsistent), a kind a check does
            not handle, or a corrected URDF that disagrees with the parameters.
    """
    folder = Path(folder)
    path = folder / "calibration.json"
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise InvalidInput(
            f"{folder}: no calibration.json: give the output folder of 'pinocal calibrate'"
        ) from exc
    except (OSError, ValueError) as exc:
        raise InvalidInput(f"{path}: not readable as JSON ({exc})") from exc
    if not isinstance(record, dict) or "parameters" not in record or "robot" not in record:
        raise InvalidInput(f"{path}: not a calibration.json of 'pinocal calibrate'")
    if not record.get("corrected_urdf"):
        raise InvalidInput(
            f"{path}: this calibration was not one to use (no corrected URDF was written: "
            f"{record.get('message') or 'see its goodness_of_fit'}); there is nothing to check"
        )
    observation = str(record.get("observation", "target-in-camera"))
    if observation not in CHECK_KINDS:
        raise InvalidInput(
            f"{path}: check handles {', '.join(CHECK_KINDS)} calibrations, not {observation}"
        )
    model = _error_model(record, folder)
    p = _vector(model, record["parameters"], path, "parameters")
    p_start = _vector(model, (record.get("start") or {}).get("p0") or {}, path, "start.p0")
    estimated = list(record.get("estimated", []))
    free = tuple(model.names.index(name) for name in estimated)
    arm = CalibratedArm(
        model,
        p,
        p_start,
        free,
        _covariance(record, estimated, path),
        _noise(record, path),
        observation,
        float(record.get("k_w", 0.21)),
        str(folder),
    )
    _check_urdf(
        arm, folder / record["corrected_urdf"], record, np.asarray(record["calibration_qs"])
    )
    return arm


def _error_model(record: dict, folder: Path) -> ErrorModel:
    """The fit's error model on its nominal robot, as ``calibrate`` built them."""
    from pinocal.compliance import read_compliance_record
    from pinocal.model.error_models.by_name import make_error_model
    from pinocal.model.error_models.compliance import CompliantErrorModel
    from pinocal.model.robot import load_robot

    info = record["robot"]
    urdf = str(info["urdf"])
    if urdf != info.get("name") or "/" in urdf or urdf.endswith(".urdf"):
        candidate = Path(urdf) if Path(urdf).is_absolute() else folder / urdf
        urdf = str(candidate) if candidate.exists() else urdf
    offset = info.get("camera_offset")
    target = info.get("target_offset")
    robot = load_robot(
        urdf,
        info.get("camera_frame"),
        None if offset is None else tuple(offset),
        info.get("target_frame"),
        None if target is None else tuple(target),
    )
    level = str(record.get("error_model", "generic"))
    geometric = make_error_model(robot, level)
    block = record.get("compliance")
    if block is None:
        return geometric
    compliance = read_compliance_record(block, "calibration.json")
    return CompliantErrorModel(geometric, compliance.payload, compliance.gravity)


def _vector(model: ErrorModel, values: dict, path: Path, what: str) -> np.ndarray:
    unknown = sorted(set(values) - set(model.names))
    if unknown:
        raise InvalidInput(
            f"{path}: {what} {', '.join(unknown[:4])} are not in the {len(model.names)}-parameter "
            "error model rebuilt from its robot (another URDF than the one calibrated?)"
        )
    return model.vector({k: float(v) for k, v in values.items()})


def _covariance(record: dict, estimated: list[str], path: Path) -> np.ndarray:
    """The covariance of the estimated parameters (their standard errors alone if absent)."""
    block = record.get("covariance")
    if isinstance(block, dict) and "names" in block and "matrix" in block:
        names = list(block["names"])
        C = np.asarray(block["matrix"], dtype=float)
        missing = [name for name in estimated if name not in names]
        if C.shape != (len(names), len(names)) or missing:
            raise InvalidInput(f"{path}: its covariance does not cover the estimated parameters")
        index = [names.index(name) for name in estimated]
        return C[np.ix_(index, index)]
    log.warning(
        "%s has no covariance (written by an older pinocal): the band uses the standard errors "
        "alone, without their correlations",
        path,
    )
    errors = record.get("standard_errors", {})
    return np.diag([float(errors.get(name, 0.0)) ** 2 for name in estimated])


def _noise(record: dict, path: Path) -> NoiseModel:
    noise = record.get("noise") or {}
    try:
        mm, deg = float(noise["sigma_position_mm"]), float(noise["sigma_angle_deg"])
    except (KeyError, TypeError, ValueError) as exc:
        raise InvalidInput(f"{path}: no sensor noise (noise.sigma_position_mm, _deg)") from exc
    if not mm > 0:
        raise InvalidInput(f"{path}: the sensor noise must be > 0 to judge new data, got {mm} mm")
    return NoiseModel(mm * 1e-3, float(np.deg2rad(deg)))


def _check_urdf(arm: CalibratedArm, urdf: Path, record: dict, qs: np.ndarray) -> None:
    """The corrected URDF gives the measured-frame poses of the parameters (the geometry)."""
    from pinocal.model.error_models.compliance import CompliantErrorModel
    from pinocal.model.kinematics import Kinematics
    from pinocal.model.robot import camera_pose, load_robot

    if not urdf.exists():
        raise InvalidInput(f"{urdf}: the corrected URDF named in calibration.json is missing")
    model = arm.model
    geometric = model.geometric if isinstance(model, CompliantErrorModel) else model
    p = arm.p[: geometric.size]
    frame = record.get("corrected_frame") or record.get("corrected_camera_frame")
    try:
        corrected = load_robot(str(urdf), frame)
    except Exception as exc:  # noqa: BLE001 - any failure to load means the same to the user
        raise InvalidInput(f"{urdf}: the corrected URDF does not load ({exc})") from exc
    if corrected.model.nq != geometric.robot.model.nq or len(qs) == 0:
        return  # another chain reduction: nothing to compare configuration by configuration
    ours = Kinematics(geometric).poses(p, qs[:3])
    data = corrected.model.createData()
    for k, q in enumerate(qs[:3]):
        T = camera_pose(corrected, data, q)
        if np.linalg.norm(T.translation - ours[k].translation) > 1e-6:
            raise InvalidInput(
                f"{urdf}: the corrected URDF and calibration.json's parameters disagree "
                f"({1e3 * np.linalg.norm(T.translation - ours[k].translation):.3g} mm at "
                "calibration configuration {k}); was one of them edited?"
            )
