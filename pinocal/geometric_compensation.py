"""Geometric compensation: the commands with which the calibrated arm reaches the nominal pose.

A planner or IK solver that uses the nominal URDF asks for joint values q expecting the measured
frame at ``oMt_nom(q)``. The real arm is the calibrated one (corrected URDF, plus the joint
compliance under gravity where the calibration has it), so it puts the frame elsewhere by the
calibration's correction (mm). For each nominal q this module finds the command q' with

    oMt_cal(q' ⊕ c ⊙ τ_g(q')) = oMt_nom(q),

in two steps: damped least squares IK on the corrected model, from q, for the configuration
q_reach with ``oMt_cal(q_reach) = oMt_nom(q)`` (Gauss-Newton steps
``dq = -Jᵀ (J Jᵀ + λ² I)⁻¹ e``, ``e = log6(oMt_nom⁻¹ · oMt_cal)``, ``J = Jlog6 · J_LOCAL``);
then :func:`pinocal.compliance.compensate` for the command whose deflected configuration is
q_reach. Each point carries its residual (position [m], orientation [rad], what the compensated
command reaches against what was asked), whether the IK converged and whether the command is
within the URDF limits; :attr:`GeometricCompensation.ok` is both. An arm with fewer than 6 joints
cannot reach every 6-D pose: its residual says by how much it misses (the least-squares pose), or
``IkOptions(position_only=True)`` reaches the position and reports the orientation left.

The calibrated robot comes from a ``pinocal calibrate`` folder (:func:`load_calibrated_arm`):
``calibration.json`` names the nominal robot, the corrected URDF and its measured frame, and the
compliance block.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.compliance import Compliance, compensate, deflect, read_compliance_record
from pinocal.exceptions import InvalidInput
from pinocal.io import read_text_file
from pinocal.joint_table import format_joint_table, read_joint_table, within_limits
from pinocal.model.robot import (
    Robot,
    angles_from_configuration,
    camera_pose,
    configuration_from_angles,
    load_robot,
)


@dataclass(frozen=True)
class CalibratedArm:
    """The nominal robot, the calibrated one and its compliance.

    Attributes:
        nominal: The robot as calibrated (nominal URDF, measured frame and mount).
        calibrated: The corrected URDF, its corrected measured frame; same joints as ``nominal``.
        compliance: The calibrated joint compliance, None for a geometric calibration.
    """

    nominal: Robot
    calibrated: Robot
    compliance: Compliance | None = None

    def __post_init__(self) -> None:
        if self.nominal.joint_names != self.calibrated.joint_names:
            raise InvalidInput(
                "the corrected robot's joints "
                f"({', '.join(self.calibrated.joint_names)}) are not the nominal robot's "
                f"({', '.join(self.nominal.joint_names)})"
            )


@dataclass(frozen=True)
class IkOptions:
    """Damped least-squares IK settings.

    Attributes:
        position_tolerance: Converged below this position residual [m].
        orientation_tolerance: Converged below this orientation residual [rad].
        damping: λ in ``(J Jᵀ + λ² I)`` [m or rad]; small: the targets are mm from the start.
        max_iterations: Gauss-Newton steps per point.
        position_only: Reach the position alone (the orientation is reported, not asked for):
            for an arm with fewer than 6 joints, which cannot reach every 6-D pose.
    """

    position_tolerance: float = 1e-9
    orientation_tolerance: float = 1e-9
    damping: float = 1e-6
    max_iterations: int = 50
    position_only: bool = False

    def __post_init__(self) -> None:
        for name in ("position_tolerance", "orientation_tolerance"):
            if not getattr(self, name) > 0:
                raise InvalidInput(f"{name} must be > 0, got {getattr(self, name)}")
        if not self.damping >= 0:
            raise InvalidInput(f"damping must be >= 0, got {self.damping}")
        if self.max_iterations < 1:
            raise InvalidInput(f"max_iterations must be >= 1, got {self.max_iterations}")


@dataclass(frozen=True)
class GeometricCompensation:
    """Compensated commands and how well each reaches its nominal pose.

    Attributes:
        commands: The commands q', shape (N, nq) [rad or m].
        position_residuals: |position of what q' reaches - nominal position|, (N,) [m].
        orientation_residuals: Angle between the two orientations, (N,) [rad].
        converged: The IK met the tolerances, (N,) bool.
        within_limits: q' within the URDF limits, (N,) bool.
        iterations: IK steps taken, (N,).
    """

    commands: np.ndarray
    position_residuals: np.ndarray
    orientation_residuals: np.ndarray
    converged: np.ndarray
    within_limits: np.ndarray
    iterations: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """Converged and within the limits, (N,) bool."""
        return self.converged & self.within_limits

    def failures(self, joint_names: tuple[str, ...] = ()) -> list[str]:
        """One line per point that is not ok: which, and why (residual or limits)."""
        lines = []
        for k in np.flatnonzero(~self.ok):
            why = []
            if not self.converged[k]:
                why.append(
                    f"IK did not converge (residual {self.position_residuals[k] * 1e3:.3g} mm, "
                    f"{self.orientation_residuals[k] * 1e3:.3g} mrad after "
                    f"{self.iterations[k]} steps)"
                )
            if not self.within_limits[k]:
                why.append("the command leaves the URDF joint limits")
            lines.append(f"point {k}: " + "; ".join(why))
        return lines


def load_calibrated_arm(folder: str | Path, nominal: Robot | None = None) -> CalibratedArm:
    """The arm of a ``pinocal calibrate`` output folder (or its calibration.json).

    Args:
        folder: The folder, or its calibration.json.
        nominal: The robot as calibrated (default: the one calibration.json names).

    Raises:
        InvalidInput: No calibration.json, no corrected URDF (the fit failed), a two-chain
            calibration (the target on the robot: not supported here).
    """
    path = Path(folder)
    path = path if path.suffix == ".json" else path / "calibration.json"
    try:
        record = json.loads(read_text_file(path, "calibration file"))
    except ValueError as exc:
        raise InvalidInput(f"{path}: not a JSON file ({exc})") from exc
    if not isinstance(record, dict) or "robot" not in record:
        raise InvalidInput(f"{path}: not a calibration.json (no 'robot')")
    if "corrected_urdf" not in record:
        raise InvalidInput(f"{path}: no corrected URDF: the calibration did not succeed")
    spec = record["robot"]
    if spec.get("target_frame"):
        raise InvalidInput(
            f"{path}: a two-chain calibration (target on the robot) is not supported"
        )
    if nominal is None:
        urdf = spec.get("urdf") or spec["name"]
        nominal = load_robot(
            path.parent / urdf if (path.parent / urdf).is_file() else urdf,
            spec.get("camera_frame"),
            spec.get("camera_offset"),
        )
    calibrated = load_robot(path.parent / record["corrected_urdf"], record["corrected_frame"])
    block = record.get("compliance")
    compliance = None if block is None else read_compliance_record(block, str(path))
    return CalibratedArm(nominal, calibrated, compliance)


def reached(arm: CalibratedArm, commands: npt.ArrayLike) -> list[pin.SE3]:
    """Where the calibrated arm puts the measured frame at commands (N, nq): oMt [m]."""
    commands = np.atleast_2d(np.asarray(commands, dtype=float))
    seen = commands if arm.compliance is None else deflect(arm.nominal, arm.compliance, commands)
    data = arm.calibrated.model.createData()
    return [camera_pose(arm.calibrated, data, q) for q in seen]


def compensate_geometry(
    arm: CalibratedArm, qs: npt.ArrayLike, options: IkOptions | None = None
) -> GeometricCompensation:
    """The commands with which the calibrated arm reaches the nominal poses of qs (N, nq).

    See the module docstring. Each IK starts from its q moved by the correction found for the
    previous point (if that one converged): consecutive points of a trajectory are close, so
    their corrections are nearly the same and one or two steps are left.
    """
    options = options or IkOptions()
    qs = np.atleast_2d(np.asarray(qs, dtype=float))
    if qs.shape[1] != arm.nominal.model.nq:
        raise InvalidInput(f"configurations need {arm.nominal.model.nq} values, got {qs.shape[1]}")
    data = arm.nominal.model.createData()
    targets = [camera_pose(arm.nominal, data, q) for q in qs]
    model, ik_data = arm.calibrated.model, arm.calibrated.model.createData()
    solved: list[tuple[np.ndarray, bool, int]] = []
    correction = np.zeros(model.nv)
    for target, q in zip(targets, qs, strict=True):
        solved.append(
            _ik(arm.calibrated, ik_data, target, q, pin.integrate(model, q, correction), options)
        )
        q_solved, ok, _ = solved[-1]
        correction = pin.difference(model, q, q_solved) if ok else np.zeros(model.nv)
    q_reach = np.array([q for q, _, _ in solved])
    commands = (
        q_reach if arm.compliance is None else compensate(arm.nominal, arm.compliance, q_reach)
    )
    pairs = list(zip(targets, reached(arm, commands), strict=True))
    position = np.array([np.linalg.norm(r.translation - t.translation) for t, r in pairs])
    orientation = np.array([np.linalg.norm(pin.log3(t.rotation.T @ r.rotation)) for t, r in pairs])
    converged = (position <= options.position_tolerance) & (
        options.position_only | (orientation <= options.orientation_tolerance)
    )
    return GeometricCompensation(
        commands,
        position,
        orientation,
        converged & np.array([ok for _, ok, _ in solved]),
        _within_limits(arm.nominal, commands),
        np.array([n for _, _, n in solved], dtype=int),
    )


def _ik(
    robot: Robot,
    data: pin.Data,
    oMd: pin.SE3,
    q: np.ndarray,
    start: np.ndarray,
    options: IkOptions,
) -> tuple[np.ndarray, bool, int]:
    """Damped least squares to the measured frame at oMd: (q', met the tolerances, steps).

    From ``start``, or from the nominal ``q`` if that is closer to the target (a warm start
    across a jump in the trajectory).

    Levenberg-Marquardt on the damping: a step that does not reduce |e| is retried with ten
    times the damping (shorter, towards the gradient), an accepted one lowers it again; near a
    singularity this keeps the steps short instead of throwing the joints across their range.
    """
    model, damping, only = robot.model, options.damping, options.position_only
    error = _error(robot, data, oMd, start, only)
    cold = _error(robot, data, oMd, q, only) if start is not q else error
    if np.linalg.norm(cold) < np.linalg.norm(error):
        start, error = q, cold
    q = start.copy()
    for step in range(options.max_iterations):
        if _met(error, options):
            return q, True, step
        J = _jacobian(robot, data, oMd, q, only)
        while True:
            normal = J @ J.T + max(damping, 1e-12) ** 2 * np.eye(len(error))
            dv = -J.T @ np.linalg.solve(normal, error)
            candidate = pin.integrate(model, q, dv)
            new = _error(robot, data, oMd, candidate, only)
            if np.linalg.norm(new) < np.linalg.norm(error) or damping > 1e3:
                break
            damping *= 10.0
        if np.linalg.norm(new) >= np.linalg.norm(error):  # no step helps: a least-squares pose
            return q, False, step
        q, error, damping = candidate, new, max(damping / 10.0, options.damping)
    return q, _met(error, options), options.max_iterations


def _error(
    robot: Robot, data: pin.Data, oMd: pin.SE3, q: np.ndarray, position_only: bool
) -> np.ndarray:
    """log6(oMd⁻¹ · oMt(q)), the pose error in the desired frame [m, rad], (6,); or the position
    error in the base [m], (3,)."""
    oMt = camera_pose(robot, data, q)
    if position_only:
        return oMt.translation - oMd.translation
    return pin.log6(oMd.actInv(oMt)).vector


def _jacobian(
    robot: Robot, data: pin.Data, oMd: pin.SE3, q: np.ndarray, position_only: bool
) -> np.ndarray:
    """∂ error / ∂ q of :func:`_error` at q, (6 or 3, nv)."""
    model, fid = robot.model, robot.camera_frame_id
    if position_only:
        return pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
    dMc = oMd.actInv(camera_pose(robot, data, q))
    return pin.Jlog6(dMc) @ pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)


def _met(error: np.ndarray, options: IkOptions) -> bool:
    if len(error) == 3:  # position only
        return bool(np.linalg.norm(error) <= options.position_tolerance)
    return bool(
        np.linalg.norm(error[:3]) <= options.position_tolerance
        and np.linalg.norm(error[3:]) <= options.orientation_tolerance
    )


def _within_limits(robot: Robot, qs: np.ndarray) -> np.ndarray:
    return np.all(within_limits(robot, angles_from_configuration(robot, qs)), axis=1)


def compensate_geometry_table(
    text: str, arm: CalibratedArm, source: str = "<text>", options: IkOptions | None = None
) -> tuple[str, GeometricCompensation]:
    """``pinocal compensate --geometry``'s file: the CSV with its joint columns compensated.

    The robot's joint columns [rad or m] are required; other columns are copied unchanged. Three
    columns are appended: ``residual_mm``, ``residual_mrad`` and ``ok`` (1 or 0).

    Raises:
        InvalidInput: As :func:`pinocal.compliance.compensate_table`.
    """
    robot = arm.nominal
    table = read_joint_table(text, robot, source)
    result = compensate_geometry(arm, configuration_from_angles(robot, table.values), options)
    appended = {
        "residual_mm": [f"{r * 1e3:.6g}" for r in result.position_residuals],
        "residual_mrad": [f"{r * 1e3:.6g}" for r in result.orientation_residuals],
        "ok": [str(int(ok)) for ok in result.ok],
    }
    commands = angles_from_configuration(robot, result.commands)
    return format_joint_table(table, commands, appended), result
