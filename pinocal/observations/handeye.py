"""Initial guesses from the data: the measured frame's mount and the fixed frame, in closed form.

Pose kinds satisfy the robot-world / hand-eye equation ``A_k X = Z B_k`` for every configuration
k, with ``A_k = oMf_nominal(q_k)`` (the measured frame with its nominal mount), X the mount
correction (``oMf = oMf_nominal X``) and Z the fixed frame:

- ``target-in-camera``: ``oMf(q_k) tMc_k = oMt``, so ``B_k = tMc_k^-1`` and ``Z = oMt``;
- ``tool-in-tracker``: ``oMf(q_k) = oMw wMf_k``, so ``B_k = wMf_k`` and ``Z = oMw``.

OpenCV's ``calibrateRobotWorldHandEye`` (Shah 2013, closed form) solves it. Point kinds need no
mount guess: the marker positions absorb the mount, and
:func:`pinocal.observations.point_in_tracker.register_points` finds them linearly.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from pinocal.exceptions import NotIdentifiable
from pinocal.model.lie import inverse, log6_jlog6
from pinocal.observations.measurements import Measurements


def hand_eye_B(observation: str, measurements: Measurements) -> list[pin.SE3]:
    """The B_k of ``A_k X = Z B_k`` for a pose kind's measurements."""
    poses = [measurements.pose(k) for k in range(len(measurements))]
    if observation == "target-in-camera":
        return [M.inverse() for M in poses]
    return poses


def solve_hand_eye(A: Sequence[pin.SE3], B: Sequence[pin.SE3]) -> tuple[pin.SE3, pin.SE3]:
    """X and Z of ``A_k X = Z B_k`` in closed form (Shah's method, OpenCV).

    Args:
        A: Poses of the measured frame with its nominal mount, oMf_nominal(q_k).
        B: The measurements arranged as in :func:`hand_eye_B`.

    Returns:
        The mount correction X and the fixed frame Z.

    Raises:
        NotIdentifiable: Fewer than 3 configurations, or motions too poor to solve it.
    """
    import cv2

    if len(A) < 3:
        raise NotIdentifiable(f"the hand-eye start needs at least 3 configurations, got {len(A)}")
    # calibrateRobotWorldHandEye(world2cam = B, base2gripper = A) returns X^-1, then Z^-1.
    try:
        R_x, t_x, R_z, t_z = cv2.calibrateRobotWorldHandEye(
            [T.rotation for T in B],
            [T.translation.reshape(3, 1) for T in B],
            [T.rotation for T in A],
            [T.translation.reshape(3, 1) for T in A],
            method=cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH,
        )
    except cv2.error as exc:  # degenerate motions (e.g. one joint only): no unique solution
        raise NotIdentifiable(f"the hand-eye equations are degenerate ({exc.err})") from exc
    X = pin.SE3(_orthonormal(R_x), np.ravel(t_x)).inverse()
    Z = pin.SE3(_orthonormal(R_z), np.ravel(t_z)).inverse()
    return X, Z


def _orthonormal(R: np.ndarray) -> np.ndarray:
    U, _, Vt = np.linalg.svd(np.asarray(R, dtype=float))
    return U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt


def hand_eye_residual(A: Sequence[pin.SE3], B: Sequence[pin.SE3], X: pin.SE3, Z: pin.SE3) -> float:
    """RMS of |log6((A_k X)^-1 Z B_k)| (mixed units, for comparing starts), on stacked arrays."""
    AX = _stack(A) @ X.homogeneous
    ZB = Z.homogeneous @ _stack(B)
    E = inverse(AX) @ ZB
    twists = log6_jlog6(E[:, :3, :3], E[:, :3, 3], jacobian=False)[0]
    return float(np.sqrt(np.mean(np.sum(twists * twists, axis=1))))


def _stack(poses: Sequence[pin.SE3]) -> np.ndarray:
    """Poses as one array (N, 4, 4) (a pose stack's own array)."""
    homogeneous = getattr(poses, "homogeneous", None)
    if isinstance(homogeneous, np.ndarray):
        return homogeneous
    return np.array([T.homogeneous for T in poses]).reshape(-1, 4, 4)
