"""Compiled kernel (numba) for the ``point-in-tracker`` kind: all marker rows in one call.

Row r = (k, i) is marker i seen at configuration k: the model position in the tracker frame is
``y_r = oMw^-1 oMf_k p_i = R_r p_i + t_k`` with ``R_r = R_w^T R_k``, ``t_k = R_w^T (t_f - t_w)``,
and its derivatives (as :meth:`pinocal.observations.point_in_tracker.PointInTracker.linearise`):

- by a LOCAL twist (v, w) of oMf_k: ``R_r (v - p_i x w)``;
- by the tracker's correction ``oMw exp6(xi)``: ``(-dv + y x dw)`` with (dv, dw) = Jexp6(xi) xi;
- by the marker position p_i: ``R_r``.

Serial loops, no fastmath (equal to the numpy path to ~1e-15); compiled on first use and cached
on disk. Importing this module needs numba.
"""

from __future__ import annotations

import numpy as np

from pinocal.model.numba_cache import njit


@njit(cache=True, fastmath=False, inline="always")
def _model_point(T, k, W, P, i, R, y):
    """R <- R_w^T R_k (3, 3); y <- R p_i + R_w^T (t_k - t_w) (3,)."""
    for a in range(3):
        for b in range(3):
            R[a, b] = W[0, 0, a] * T[k, 0, b] + W[0, 1, a] * T[k, 1, b] + W[0, 2, a] * T[k, 2, b]
    d0, d1, d2 = T[k, 0, 3] - W[0, 0, 3], T[k, 1, 3] - W[0, 1, 3], T[k, 2, 3] - W[0, 2, 3]
    for a in range(3):
        y[a] = (
            R[a, 0] * P[i, 0]
            + R[a, 1] * P[i, 1]
            + R[a, 2] * P[i, 2]
            + (W[0, 0, a] * d0 + W[0, 1, a] * d1 + W[0, 2, a] * d2)
        )


@njit(cache=True, fastmath=False)
def point_errors(T, W, config, point, P, xyz, e):
    """Errors ``y_r - xyz_r`` [m] of every row.

    Args:
        T: Measured-frame poses oMf, shape (N, 4, 4) [m].
        W: The tracker pose oMw, shape (1, 4, 4) [m].
        config, point: Configuration and marker of each row, shape (M,) each.
        P: Marker positions in the measured frame, shape (K, 3) [m].
        xyz: Measured positions in the tracker frame, shape (M, 3) [m].
        e: Errors, shape (M, 3), written.
    """
    R, y = np.empty((3, 3)), np.empty(3)
    for r in range(config.shape[0]):
        _model_point(T, config[r], W, P, point[r], R, y)
        for a in range(3):
            e[r, a] = y[a] - xyz[r, a]


@njit(cache=True, fastmath=False)
def point_linearise(T, W, config, point, P, xyz, J, Jx, e, dp, dxi):
    """:func:`point_errors` and their derivatives.

    Args:
        T, W, config, point, P, xyz, e: As :func:`point_errors`.
        J: LOCAL Jacobians of oMf, shape (N, 6, n).
        Jx: Jexp6 of the tracker's correction, shape (6, 6).
        dp: d e / dp, shape (M, 3, n), written.
        dxi: d e / d(tracker correction, marker positions), shape (M, 3, 6 + 3 K), written.
    """
    R, y = np.empty((3, 3)), np.empty(3)
    n, n_xi = J.shape[2], dxi.shape[2]
    for r in range(config.shape[0]):
        k, i = config[r], point[r]
        _model_point(T, k, W, P, i, R, y)
        p0, p1, p2 = P[i, 0], P[i, 1], P[i, 2]
        for a in range(3):
            e[r, a] = y[a] - xyz[r, a]
        for c in range(n):
            w0, w1, w2 = J[k, 3, c], J[k, 4, c], J[k, 5, c]
            u0 = J[k, 0, c] - (p1 * w2 - p2 * w1)
            u1 = J[k, 1, c] - (p2 * w0 - p0 * w2)
            u2 = J[k, 2, c] - (p0 * w1 - p1 * w0)
            for a in range(3):
                dp[r, a, c] = R[a, 0] * u0 + R[a, 1] * u1 + R[a, 2] * u2
        for c in range(6):
            w0, w1, w2 = Jx[3, c], Jx[4, c], Jx[5, c]
            dxi[r, 0, c] = -Jx[0, c] + (y[1] * w2 - y[2] * w1)
            dxi[r, 1, c] = -Jx[1, c] + (y[2] * w0 - y[0] * w2)
            dxi[r, 2, c] = -Jx[2, c] + (y[0] * w1 - y[1] * w0)
        for a in range(3):
            for c in range(6, n_xi):
                dxi[r, a, c] = 0.0
            for b in range(3):
                dxi[r, a, 6 + 3 * i + b] = R[a, b]
