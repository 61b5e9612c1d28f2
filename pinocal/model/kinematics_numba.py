"""Compiled kernels (numba) for :class:`pinocal.model.kinematics.Kinematics`: all N configurations
of a chain of 1-DoF joints in one call.

For each configuration the kernels chain the measured frame's pose

    oMf = M_1 X_1(q_1) M_2 X_2(q_2) ... M_n X_n(q_n) C,

with M_j the (perturbed) joint placements, X_j the joint motion (a rotation about, or a translation
along, the joint's unit axis u_j: ``R = cos q I + sin q [u]x + (1 - cos q) u u^T``, a continuous
joint's (cos q, sin q) read from q as Pinocchio does) and C the frame's placement in the last joint.
With the regressor they also keep the frame ``B_j = M_1 X_1 ... M_j`` (after joint j's placement,
before its motion) and write the LOCAL kinematic regressor's block of joint j, the derivative of
oMf with respect to ``M_j <- M_j exp6(delta_j)`` in the frame's own axes,

    Ad(B_j^-1 oMf)^-1 = [[R^T, -R^T [p]x], [0, R^T]],   (R, p) = B_j^-1 oMf,

which is what ``pin.computeFrameKinematicRegressor(..., pin.LOCAL)`` returns for joint j (equal to
it to ~1e-15, tested). Serial loops, no fastmath; compiled on first use and cached on disk.

Importing this module needs numba; :mod:`pinocal.model.kinematics` falls back on Pinocchio without.
"""

from __future__ import annotations

import numpy as np

from pinocal.model.numba_cache import njit

# The helpers index whole arrays (never slice them): a slice inside a compiled loop is a new array
# view with its reference counting, which cost more than the arithmetic here.


@njit(cache=True, fastmath=False, inline="always")
def _times_placement(T, placements, r, S):
    """S <- T placements[r] for [R | t] transforms (S must not alias T)."""
    for i in range(3):
        a0, a1, a2 = T[i, 0], T[i, 1], T[i, 2]
        for j in range(3):
            S[i, j] = a0 * placements[r, 0, j] + a1 * placements[r, 1, j] + a2 * placements[r, 2, j]
        S[i, 3] = (
            a0 * placements[r, 0, 3] + a1 * placements[r, 1, 3] + a2 * placements[r, 2, 3] + T[i, 3]
        )


@njit(cache=True, fastmath=False, inline="always")
def _move(S, axes, j, revolute, c, s, T):
    """T <- S X for the motion X of joint j about or along its unit axis u = axes[j].

    Args:
        S: The frame before the motion, [R | t] (3, 4).
        axes: The joint axes, shape (n, 3).
        j: The joint.
        revolute: Whether it turns (R = c I + s [u]x + (1 - c) u u^T) or slides (t = c u).
        c, s: cos q and sin q of a revolute joint; q [m] and 0 of a prismatic one.
        T: The result, (3, 4), written (must not alias S).
    """
    u0, u1, u2 = axes[j, 0], axes[j, 1], axes[j, 2]
    if revolute:
        one_c = 1.0 - c
        x00, x11, x22 = c + one_c * u0 * u0, c + one_c * u1 * u1, c + one_c * u2 * u2
        x01, x10 = one_c * u0 * u1 - s * u2, one_c * u0 * u1 + s * u2
        x02, x20 = one_c * u0 * u2 + s * u1, one_c * u0 * u2 - s * u1
        x12, x21 = one_c * u1 * u2 - s * u0, one_c * u1 * u2 + s * u0
        for i in range(3):
            a0, a1, a2 = S[i, 0], S[i, 1], S[i, 2]
            T[i, 0] = a0 * x00 + a1 * x10 + a2 * x20
            T[i, 1] = a0 * x01 + a1 * x11 + a2 * x21
            T[i, 2] = a0 * x02 + a1 * x12 + a2 * x22
            T[i, 3] = S[i, 3]
    else:
        for i in range(3):
            T[i, 0], T[i, 1], T[i, 2] = S[i, 0], S[i, 1], S[i, 2]
            T[i, 3] = S[i, 3] + c * (S[i, 0] * u0 + S[i, 1] * u1 + S[i, 2] * u2)


@njit(cache=True, fastmath=False, inline="always")
def _frame_pose(placements, chain, axes, revolute, motion, k, before, keep, T, S):
    """T <- oMf at configuration k; before[j] <- B_j if ``keep``.

    Args:
        placements: Joint placements (row j - 1 for joint j), then the frame's, (J, 3 or 4, 4).
        chain: Row in placements of each chain joint, base first, shape (n,).
        axes: Unit axis of each chain joint in its own frame, shape (n, 3).
        revolute: Whether each chain joint turns (else it slides), shape (n,).
        motion: (cos q, sin q) or (q, 0) of each joint at each configuration, shape (n, 2, N).
        k: The configuration.
        before: Work array, shape (n, 3, 4).
        keep: Whether to keep the frames B_j in ``before``.
        T, S: Work arrays, shape (3, 4) each; T holds the result.
    """
    for i in range(3):
        for c in range(4):
            T[i, c] = 1.0 if i == c else 0.0
    for j in range(chain.shape[0]):
        _times_placement(T, placements, chain[j], S)
        if keep:
            for i in range(3):
                for c in range(4):
                    before[j, i, c] = S[i, c]
        _move(S, axes, j, revolute[j], motion[j, 0, k], motion[j, 1, k], T)
    _times_placement(T, placements, placements.shape[0] - 1, S)
    for i in range(3):
        for c in range(4):
            T[i, c] = S[i, c]


@njit(cache=True, fastmath=False, inline="always")
def _write_pose(T, out, k):
    """out[k] <- T (3, 4) as a homogeneous matrix (4, 4)."""
    for i in range(3):
        for c in range(4):
            out[k, i, c] = T[i, c]
    out[k, 3, 0], out[k, 3, 1], out[k, 3, 2], out[k, 3, 3] = 0.0, 0.0, 0.0, 1.0


@njit(cache=True, fastmath=False)
def chain_poses(placements, chain, axes, revolute, motion, out):
    """Poses oMf of the frame at every configuration.

    Args:
        placements, chain, axes, revolute, motion: As :func:`_frame_pose`.
        out: Poses, shape (N, 4, 4) [m], written.
    """
    T, S = np.empty((3, 4)), np.empty((3, 4))
    before = np.empty((chain.shape[0], 3, 4))
    for k in range(out.shape[0]):
        _frame_pose(placements, chain, axes, revolute, motion, k, before, False, T, S)
        _write_pose(T, out, k)


@njit(cache=True, fastmath=False)
def chain_jacobians(placements, chain, axes, revolute, motion, G, rows, columns, poses, J):
    """Poses oMf and their LOCAL Jacobians ``sum_j Ad(B_j^-1 oMf)^-1 G_j + G_f``.

    The regressor block of joint j is never formed: for a column g = (g_v, g_w) of G_j it gives
    ``(R^T (g_v - p x g_w), R^T g_w)`` with (R, p) = B_j^-1 oMf, and blocks of G that are zero
    (a parameter moves one placement or two) are skipped.

    Args:
        placements, chain, axes, revolute, motion: As :func:`_frame_pose`.
        G: Body-frame placement Jacobians, shape (6 njoints, n_params) (rows 6 (j - 1) .. 6 j - 1
            for joint j, the frame's last; see ``ErrorModel.placement_jacobian``).
        rows: The rows of G of the chain's joints in chain order (6 each), then the frame's,
            shape (6 n + 6,).
        columns: The columns of G (parameters) to differentiate by, shape (F,).
        poses: Poses, shape (N, 4, 4) [m], written.
        J: Jacobians, shape (N, 6, F), written.
    """
    n, F = chain.shape[0], columns.shape[0]
    T, S = np.empty((3, 4)), np.empty((3, 4))
    before = np.empty((n, 3, 4))
    Rt, p = np.empty((n, 3, 3)), np.empty((n, 3))
    # The (joint, column) blocks of G that are not zero, found once.
    pair_joint, pair_column = np.empty(n * F, dtype=np.int64), np.empty(n * F, dtype=np.int64)
    pairs = 0
    for j in range(n):
        for c in range(F):
            for r in range(6):
                if G[rows[6 * j + r], columns[c]] != 0.0:
                    pair_joint[pairs], pair_column[pairs] = j, c
                    pairs += 1
                    break
    for k in range(poses.shape[0]):
        _frame_pose(placements, chain, axes, revolute, motion, k, before, True, T, S)
        _write_pose(T, poses, k)
        for j in range(n):
            # (R, p) = B^-1 oMf: R^T = R_f^T R_B, p = R_B^T (p_f - p_B).
            d0 = T[0, 3] - before[j, 0, 3]
            d1 = T[1, 3] - before[j, 1, 3]
            d2 = T[2, 3] - before[j, 2, 3]
            for a in range(3):
                p[j, a] = before[j, 0, a] * d0 + before[j, 1, a] * d1 + before[j, 2, a] * d2
                for b in range(3):
                    Rt[j, a, b] = (
                        T[0, a] * before[j, 0, b]
                        + T[1, a] * before[j, 1, b]
                        + T[2, a] * before[j, 2, b]
                    )
        for r in range(6):
            for c in range(F):
                J[k, r, c] = G[rows[6 * n + r], columns[c]]
        for i in range(pairs):
            j, c = pair_joint[i], pair_column[i]
            g, gc = 6 * j, columns[c]
            w0, w1, w2 = G[rows[g + 3], gc], G[rows[g + 4], gc], G[rows[g + 5], gc]
            p0, p1, p2 = p[j, 0], p[j, 1], p[j, 2]
            v0 = G[rows[g], gc] - (p1 * w2 - p2 * w1)
            v1 = G[rows[g + 1], gc] - (p2 * w0 - p0 * w2)
            v2 = G[rows[g + 2], gc] - (p0 * w1 - p1 * w0)
            for a in range(3):
                J[k, a, c] += Rt[j, a, 0] * v0 + Rt[j, a, 1] * v1 + Rt[j, a, 2] * v2
                J[k, a + 3, c] += Rt[j, a, 0] * w0 + Rt[j, a, 1] * w1 + Rt[j, a, 2] * w2
