"""Initial guesses from the data: the measured frame's mount and the fixed frame, in closed form.

Pose kinds satisfy the robot-world / hand-eye equation ``A_k X = Z B_k`` for every configuration
k, with ``A_k = oMf_nominal(q_k)`` (the measured frame with its nominal mount), X the mount
correction (``oMf = oMf_nominal X``) and Z the fixed frame:

- ``target-in-camera``: ``oMf(q_k) tMc_k = oMt``, so ``B_k = tMc_k^-1`` and ``Z = oMt``;
- ``tool-in-tracker``: ``oMf(q_k) = oMw wMf_k``, so ``B_k = wMf_k`` and ``Z = oMw``.

Shah's closed form (2013) solves it, as OpenCV's ``calibrateRobotWorldHandEye`` with
``CALIB_ROBOT_WORLD_HAND_EYE_SHAH`` does (:func:`shah`, the same steps in numpy: equal to OpenCV's
to ~1e-15, tested, without OpenCV's ~0.2 s import in every ``calibrate``). Point kinds need no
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
    """X and Z of ``A_k X = Z B_k`` in closed form (Shah's method, as OpenCV: :func:`shah`).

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
    # OpenCV's convention: world2cam = B, base2gripper = A; it returns X^-1, then Z^-1.
    Ab, Bb = _stack(A), _stack(B)
    try:
        R_x, t_x, R_z, t_z = shah(Bb[:, :3, :3], Bb[:, :3, 3], Ab[:, :3, :3], Ab[:, :3, 3])
    except NotIdentifiable as exc:  # degenerate motions (e.g. one joint only): no unique solution
        raise NotIdentifiable(f"the hand-eye equations are degenerate ({exc})") from exc
    X = pin.SE3(_orthonormal(R_x), np.ravel(t_x)).inverse()
    Z = pin.SE3(_orthonormal(R_z), np.ravel(t_z)).inverse()
    return X, Z


def shah(
    cRw: np.ndarray, ctw: np.ndarray, gRb: np.ndarray, gtb: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Shah's robot-world / hand-eye solution, step by step as OpenCV's
    ``calibrateRobotWorldHandEyeShah``: the rotations from the leading singular vectors of
    ``sum_k kron(gRb_k, cRw_k)``, then the translations by linear least squares.

    Args:
        cRw, ctw: World-to-camera rotations (N, 3, 3) and translations (N, 3) [m].
        gRb, gtb: Base-to-gripper rotations (N, 3, 3) and translations (N, 3) [m].

    Returns:
        wRb, wtb (base to world) and cRg, ctg (gripper to camera).

    Raises:
        NotIdentifiable: A rotation estimate is singular (motions too poor).
    """
    n = len(cRw)
    T = np.einsum("kij,kab->iajb", gRb, cRw).reshape(9, 9)  # the sum of the Kronecker products
    u, _, vt = np.linalg.svd(T)
    wRb = _normalised(vt[0].reshape(3, 3).T)
    cRg = _normalised(u[:, 0].reshape(3, 3).T)
    A = np.zeros((3 * n, 6))
    A[:, :3] = -cRw.reshape(3 * n, 3)
    A[:, 3:] = np.tile(np.eye(3), (n, 1))
    b = ctw - np.einsum("ka,ij->kiaj", gtb, np.eye(3)).reshape(n, 3, 9) @ cRg.T.reshape(9)
    t = np.linalg.lstsq(A, b.reshape(3 * n), rcond=None)[0]
    return wRb, t[:3], cRg, t[3:]


def _normalised(R: np.ndarray) -> np.ndarray:
    """OpenCV's normalizeRotation: unit determinant, the nearest orthogonal matrix, no
    reflection."""
    det = float(np.linalg.det(R))
    if abs(det) < np.finfo(np.float32).eps:
        raise NotIdentifiable("rotation normalization issue: determinant(R) is null")
    U, _, Vt = np.linalg.svd(np.cbrt(np.copysign(1.0, det) / abs(det)) * R)
    out = U @ Vt
    if np.linalg.det(out) < 0:
        out = U @ np.diag([1.0, 1.0, -1.0]) @ Vt
    return out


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
