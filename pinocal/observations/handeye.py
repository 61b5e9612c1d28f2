"""Initial guesses from the data: the measured frame's mount and the fixed frame, in closed form.

Pose kinds satisfy the robot-world / hand-eye equation ``A_k X = Z B_k`` for every configuration
k, with ``A_k = oMf_nominal(q_k)`` (the measured frame with its nominal mount), X the mount
correction (``oMf = oMf_nominal X``) and Z the fixed frame:

- ``target-in-camera``: ``oMf(q_k) tMc_k = oMt``, so ``B_k = tMc_k^-1`` and ``Z = oMt``;
- ``tool-in-tracker``: ``oMf(q_k) = oMw wMf_k``, so ``B_k = wMf_k`` and ``Z = oMw``.

Shah's closed form (M. Shah, "Solving the robot-world/hand-eye calibration problem using the
Kronecker product", J. Mechanisms Robotics 5, 031007, 2013) solves it, in numpy: the method of
OpenCV's ``calibrateRobotWorldHandEye(..., CALIB_ROBOT_WORLD_HAND_EYE_SHAH)``, to ~1e-12 on the
same data (a test compares them), without OpenCV's import (~0.1 s) in every ``calibrate``. Point
kinds need no mount guess: the marker positions absorb the mount, and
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
    """X and Z of ``A_k X = Z B_k`` in closed form (Shah's method).

    The rotations: Z^-1's and X^-1's rotation vectors, vec(R_z) and vec(R_x) (column-stacked), are
    the leading left and right singular vectors of sum_k R_Ak^-1 (x) R_Bk^-1 (Kronecker products),
    each scaled to a unit determinant and projected on SO(3); then the translations by linear
    least squares.

    Args:
        A: Poses of the measured frame with its nominal mount, oMf_nominal(q_k).
        B: The measurements arranged as in :func:`hand_eye_B`.

    Returns:
        The mount correction X and the fixed frame Z.

    Raises:
        NotIdentifiable: Fewer than 3 configurations, or motions too poor to solve it.
    """
    if len(A) < 3:
        raise NotIdentifiable(f"the hand-eye start needs at least 3 configurations, got {len(A)}")
    # A_k X = Z B_k is B_k X^-1 = Z^-1 A_k (B_k, A_k as OpenCV's world2cam, base2gripper): the
    # unknowns are X' = X^-1 and Z' = Z^-1, R_B R_X' = R_Z' R_A and t_B + R_B t_X' = t_Z' + R_Z' t_A
    H_A, H_B = _stack(A), _stack(B)
    RA, tA, RB, tB = H_A[:, :3, :3], H_A[:, :3, 3], H_B[:, :3, :3], H_B[:, :3, 3]
    K = np.einsum("kij,kab->iajb", RA, RB).reshape(9, 9)  # sum_k kron(R_A, R_B)
    U, _, Vt = np.linalg.svd(K)
    R_x = _unit_rotation(Vt[0].reshape(3, 3).T)  # vec^-1 of the column-stacked vectors
    R_z = _unit_rotation(U[:, 0].reshape(3, 3).T)
    n = len(A)
    M = np.zeros((3 * n, 6))
    M[:, :3] = -RB.reshape(3 * n, 3)
    M[:, 3:] = np.tile(np.eye(3), (n, 1))
    b = (tB - tA @ R_z.T).reshape(3 * n)
    t = np.linalg.lstsq(M, b, rcond=None)[0]
    X = pin.SE3(_orthonormal(R_x), t[:3]).inverse()
    Z = pin.SE3(_orthonormal(R_z), t[3:]).inverse()
    return X, Z


def _unit_rotation(R: np.ndarray) -> np.ndarray:
    """The rotation nearest to R scaled to determinant 1 (R is a rotation up to scale and sign).

    Raises:
        NotIdentifiable: det(R) ~ 0 (degenerate motions, e.g. one joint only).
    """
    det = float(np.linalg.det(R))
    if abs(det) < np.finfo(np.float32).eps:
        raise NotIdentifiable(
            "the hand-eye equations are degenerate (the rotation's determinant is null)"
        )
    R = np.cbrt(np.copysign(1.0, det) / abs(det)) * R
    U, _, Vt = np.linalg.svd(R)
    if np.linalg.det(U @ Vt) < 0:  # a reflection
        return U @ np.diag([1.0, 1.0, -1.0]) @ Vt
    return U @ Vt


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
