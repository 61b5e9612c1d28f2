"""Compiled kernels (numba) for the pose kinds' errors and Jacobians, all rows in one call, and
the SE(3) Jacobians they rest on (Jlog6, and Jexp6 for the generic model's placements).

The pose kinds (:mod:`pinocal.observations.target_in_camera`,
:mod:`pinocal.observations.tool_in_tracker`) compare a model transform X with a measured one M
through ``e = log6(M^-1 X)``. Per row these kernels form X from the measured frame's pose and
the fixed frame, take the SE(3) logarithm and its Jacobian ``Jlog6`` with the branches and Taylor
terms of :mod:`pinocal.model.lie` (which follows Pinocchio 4's ``log.hxx``), and, for the
Jacobians, chain them with the pose Jacobians, so that a kind's errors or linearisation over all
rows is one call instead of some fifty numpy operations on small stacks.

Two shapes of error:

- absolute: ``X = oMf^-1 F`` (target-in-camera, F the target pose; the measured frame's pose is
  inverted) or ``X = F^-1 oMf`` (tool-in-tracker, F the tracker pose), with
  ``d e = Jlog6(E) (d local twist of X)`` and ``d X = -Ad(X^-1) J dp + dF`` or ``J dp - Ad(X^-1)
  dF`` respectively;
- relative (the paper's pairs): ``dT = oMf_k^-1 oMf_l``, ``e = log6(dT^-1 M)`` and
  ``d e = -Jlog6(M^-1 dT) (J_l - Ad(dT^-1) J_k) dp``.

Rotations within eps^(1/3) of pi are not handled here (``pin.log3`` is): the kernels return True
when they met one and the caller recomputes with the numpy path. Serial loops, no fastmath (the
results equal the numpy path and the per-row Pinocchio reference to ~1e-15); compiled on first
use and cached on disk. Importing this module needs numba.
"""

from __future__ import annotations

import math

import numpy as np

from pinocal.model.numba_cache import njit

EPS = float(np.finfo(float).eps)
#: Pinocchio's TaylorSeriesExpansion<double>::precision<2>() and <3>() (as pinocal.model.lie).
PREC2, PREC3 = EPS ** (1 / 3), EPS ** (1 / 4)

# Helpers index whole arrays and never slice them (a slice in a compiled loop is a new view with
# reference counting, which costs more than the arithmetic here).


@njit(cache=True, fastmath=False, inline="always")
def _inverse_times(A, a, B, b, out):
    """out <- A[a]^-1 B[b] for stacks of rigid transforms (K, 3 or 4, 4); out is (3, 4)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = A[a, 0, i] * B[b, 0, j] + A[a, 1, i] * B[b, 1, j] + A[a, 2, i] * B[b, 2, j]
        d0, d1, d2 = B[b, 0, 3] - A[a, 0, 3], B[b, 1, 3] - A[a, 1, 3], B[b, 2, 3] - A[a, 2, 3]
        out[i, 3] = A[a, 0, i] * d0 + A[a, 1, i] * d1 + A[a, 2, i] * d2


@njit(cache=True, fastmath=False, inline="always")
def _times(A, a, B, out):
    """out <- A[a] B for a stack A (K, 3 or 4, 4) and a transform B (3, 4); out is (3, 4)."""
    for i in range(3):
        a0, a1, a2 = A[a, i, 0], A[a, i, 1], A[a, i, 2]
        for j in range(3):
            out[i, j] = a0 * B[0, j] + a1 * B[1, j] + a2 * B[2, j]
        out[i, 3] = a0 * B[0, 3] + a1 * B[1, 3] + a2 * B[2, 3] + A[a, i, 3]


@njit(cache=True, fastmath=False, inline="always")
def _add_skew(M, r, c, h0, h1, h2):
    """M[r:r + 3, c:c + 3] += [h]x (each entry one addition: no rounding order to keep)."""
    M[r, c + 1] -= h2
    M[r, c + 2] += h1
    M[r + 1, c] += h2
    M[r + 1, c + 2] -= h0
    M[r + 2, c] -= h1
    M[r + 2, c + 1] += h0


@njit(cache=True, fastmath=False, inline="always")
def _log6(E, e, k, L, jacobian):
    """e[k] <- log6(E) (v [m], w [rad]); L <- Jlog6(E) if ``jacobian``; True if near pi.

    Args:
        E: The transform [R | t], shape (3, 4).
        e: Twists, shape (K, 6); row k is written.
        k: The row.
        L: Work array (6, 6) for Jlog6(E).
        jacobian: Whether to compute L.
    """
    # log3 of the renormalised R (Pinocchio's renormalize_rotation_matrix): columns x = c0, y = c1.
    n1 = math.sqrt(E[0, 1] * E[0, 1] + E[1, 1] * E[1, 1] + E[2, 1] * E[2, 1])
    y0, y1, y2 = E[0, 1] / n1, E[1, 1] / n1, E[2, 1] / n1
    n0 = math.sqrt(E[0, 0] * E[0, 0] + E[1, 0] * E[1, 0] + E[2, 0] * E[2, 0])
    x0, x1, x2 = E[0, 0] / n0, E[1, 0] / n0, E[2, 0] / n0
    z0, z1, z2 = x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0  # c2 = c0 x c1
    x0, x1, x2 = y1 * z2 - y2 * z1, y2 * z0 - y0 * z2, y0 * z1 - y1 * z0  # c0 = c1 x c2
    trn = x0 + y1 + z2
    cos = (trn - 1) / 2
    if trn <= 3 - PREC2:
        theta = math.acos(min(max(cos, -1.0), 1.0))
    else:
        theta = math.sqrt(2 * (1 - cos) + EPS * EPS)
    b0, b1, b2 = 0.5 * (y2 - z1), 0.5 * (z0 - x2), 0.5 * (x1 - y0)
    n2 = b0 * b0 + b1 * b1 + b2 * b2
    scale = theta / math.sin(theta) if theta >= PREC2 else 1 + n2 / 6 + n2 * n2 * 3 / 40
    w0, w1, w2 = scale * b0, scale * b1, scale * b2
    # log6: alpha, beta in closed form, or their series in |unSkew(R)|^2 of the raw R.
    a0 = 0.5 * (E[2, 1] - E[1, 2])
    a1 = 0.5 * (E[0, 2] - E[2, 0])
    a2 = 0.5 * (E[1, 0] - E[0, 1])
    t2 = a0 * a0 + a1 * a1 + a2 * a2
    if E[0, 0] + E[1, 1] + E[2, 2] >= 3 - PREC2:
        alpha, beta = 1 - t2 / 12 - t2 * t2 / 720, 1 / 12 + t2 / 720
    else:
        st, ct = math.sin(theta), math.cos(theta)
        alpha = theta * st / (2 * (1 - ct))
        beta = 1 / (theta * theta) - st / (2 * theta * (1 - ct))
    p0, p1, p2 = E[0, 3], E[1, 3], E[2, 3]
    bwp = beta * (w0 * p0 + w1 * p1 + w2 * p2)
    e[k, 0] = alpha * p0 - 0.5 * (w1 * p2 - w2 * p1) + bwp * w0
    e[k, 1] = alpha * p1 - 0.5 * (w2 * p0 - w0 * p2) + bwp * w1
    e[k, 2] = alpha * p2 - 0.5 * (w0 * p1 - w1 * p0) + bwp * w2
    e[k, 3], e[k, 4], e[k, 5] = w0, w1, w2
    if jacobian:
        _jlog6(theta, w0, w1, w2, p0, p1, p2, L)
    return cos < -1 + PREC2


@njit(cache=True, fastmath=False, inline="always")
def _jlog6(theta, w0, w1, w2, p0, p1, p2, L):
    """L <- Pinocchio's Jlog6 = [[A, B], [0, A]] for log3 (w, theta) and translation p."""
    t2 = theta * theta
    if theta < PREC3:
        alpha, diag = 1 / 12 + t2 / 720, 0.5 * (2 - t2 / 6)
        beta, beta_dot = 1 / 12 + t2 / 720, 1 / 360
    else:
        st, ct = math.sin(theta), math.cos(theta)
        st_1mct = st / (1 - ct)
        alpha, diag = 1 / t2 - st_1mct / (2 * theta), 0.5 * (theta * st_1mct)
        tinv = 1 / theta
        t2inv, inv_2_2ct = tinv * tinv, 1 / (2 * (1 - ct))
        beta = t2inv - st * tinv * inv_2_2ct
        beta_dot = -2 * t2inv * t2inv + (1 + st * tinv) * t2inv * inv_2_2ct
    w = (w0, w1, w2)
    p = (p0, p1, p2)
    for i in range(3):  # A = alpha w w^T + diag I + [w]x / 2, the top-left block
        for j in range(3):
            L[i, j] = alpha * w[i] * w[j]
        L[i, i] += diag
    _add_skew(L, 0, 0, 0.5 * w0, 0.5 * w1, 0.5 * w2)
    wTp = w0 * p0 + w1 * p1 + w2 * p2
    c = t2 * beta_dot + 2 * beta
    v = ((beta_dot * wTp) * w0 - c * p0, (beta_dot * wTp) * w1 - c * p1,
         (beta_dot * wTp) * w2 - c * p2)  # fmt: skip
    # C = v w^T + beta w p^T + wTp beta I + [p]x / 2, kept in the bottom-left block for now
    for i in range(3):
        for j in range(3):
            L[i + 3, j] = v[i] * w[j] + (beta * w[i]) * p[j]
        L[i + 3, i] += wTp * beta
    _add_skew(L, 3, 0, 0.5 * p0, 0.5 * p1, 0.5 * p2)
    for i in range(3):
        for j in range(3):  # B = C A (top right), A again (bottom right)
            L[i, j + 3] = L[i + 3, 0] * L[0, j] + L[i + 3, 1] * L[1, j] + L[i + 3, 2] * L[2, j]
            L[i + 3, j + 3] = L[i, j]
    for i in range(3):
        for j in range(3):
            L[i + 3, j] = 0.0


@njit(cache=True, fastmath=False, inline="always")
def _times_action_inverse(L, X, out):
    """out <- L Ad(X^-1) = L [[R^T, -R^T [p]x], [0, R^T]] for L (6, 6), X = [R | p] (3, 4)."""
    p0, p1, p2 = X[0, 3], X[1, 3], X[2, 3]
    for i in range(6):
        for j in range(3):  # (L Ad)[:, :3] = L[:, :3] R^T, (L Ad)[:, 3:] = L[:, 3:] R^T + ...
            out[i, j] = L[i, 0] * X[j, 0] + L[i, 1] * X[j, 1] + L[i, 2] * X[j, 2]
            out[i, j + 3] = L[i, 3] * X[j, 0] + L[i, 4] * X[j, 1] + L[i, 5] * X[j, 2]
        # ... - (L[:, :3] R^T) [p]x
        a0, a1, a2 = out[i, 0], out[i, 1], out[i, 2]
        out[i, 3] -= a1 * p2 - a2 * p1
        out[i, 4] -= a2 * p0 - a0 * p2
        out[i, 5] -= a0 * p1 - a1 * p0


@njit(cache=True, fastmath=False, inline="always")
def _scale(A, s):
    """A <- s A for a (6, 6) array."""
    for i in range(6):
        for j in range(6):
            A[i, j] *= s


@njit(cache=True, fastmath=False, inline="always")
def _residual(T, k, F, Minv, moving_inverted, X, E):
    """X <- the model transform of row k (oMf^-1 F or F^-1 oMf); E <- M_k^-1 X."""
    if moving_inverted:
        _inverse_times(T, k, F, 0, X)
    else:
        _inverse_times(F, 0, T, k, X)
    _times(Minv, k, X, E)


@njit(cache=True, fastmath=False)
def absolute_errors(T, F, Minv, moving_inverted, e):
    """Errors ``log6(M_k^-1 X_k)`` of every row; True if a rotation was near pi.

    Args:
        T: Measured-frame poses oMf, shape (K, 4, 4) [m].
        F: The fixed frame (target or tracker pose), shape (1, 4, 4) [m].
        Minv: Inverses of the measured transforms, shape (K, 4, 4) [m].
        moving_inverted: X = oMf^-1 F (True) or F^-1 oMf (False).
        e: Errors (v [m], w [rad]), shape (K, 6), written.
    """
    X, E, L = np.empty((3, 4)), np.empty((3, 4)), np.empty((6, 6))
    near_pi = False
    for k in range(T.shape[0]):
        _residual(T, k, F, Minv, moving_inverted, X, E)
        near_pi = _log6(E, e, k, L, False) or near_pi
    return near_pi


@njit(cache=True, fastmath=False)
def absolute_linearise(T, F, Minv, J, Jx, moving_inverted, e, dJ, dF):
    """:func:`absolute_errors` and their derivatives; True if a rotation was near pi.

    Args:
        T, F, Minv, moving_inverted, e: As :func:`absolute_errors`.
        J: LOCAL Jacobians of oMf, shape (K, 6, n).
        Jx: Jexp6 of the fixed frame's correction (its local twist per unit of xi), (6, 6).
        dJ: d e / dp, shape (K, 6, n), written.
        dF: d e / dxi, shape (K, 6, 6), written.
    """
    X, E = np.empty((3, 4)), np.empty((3, 4))
    L, LA = np.empty((6, 6)), np.empty((6, 6))
    n = J.shape[2]
    near_pi = False
    for k in range(T.shape[0]):
        _residual(T, k, F, Minv, moving_inverted, X, E)
        near_pi = _log6(E, e, k, L, True) or near_pi
        _times_action_inverse(L, X, LA)
        # X = oMf^-1 F: dJ = -L Ad(X^-1) J, dF = L Jx; X = F^-1 oMf: dJ = L J, dF = -L Ad Jx.
        if moving_inverted:
            _scale(LA, -1.0)
            A, B = LA, L
        else:
            _scale(LA, -1.0)
            A, B = L, LA
        for i in range(6):
            for c in range(n):
                dJ[k, i, c] = 0.0
            for r in range(6):
                a = A[i, r]
                for c in range(n):
                    dJ[k, i, c] += a * J[k, r, c]
            for c in range(6):
                acc = 0.0
                for r in range(6):
                    acc += B[i, r] * Jx[r, c]
                dF[k, i, c] = acc
    return near_pi


@njit(cache=True, fastmath=False)
def relative_errors(T, first, second, M, e):
    """Errors ``log6(dT^-1 M_i)``, dT = oMf_k^-1 oMf_l, of the pairs; True if near pi.

    Args:
        T: Measured-frame poses oMf, shape (N, 4, 4) [m].
        first, second: The pairs (k, l), each shape (P,).
        M: Measured relative motions of the pairs, shape (P, 4, 4) [m].
        e: Errors, shape (P, 6), written.
    """
    dT, E, L = np.empty((1, 3, 4)), np.empty((3, 4)), np.empty((6, 6))
    dT2 = dT[0]  # the same memory as a (3, 4) transform
    near_pi = False
    for i in range(first.shape[0]):
        _inverse_times(T, first[i], T, second[i], dT2)
        _inverse_times(dT, 0, M, i, E)
        near_pi = _log6(E, e, i, L, False) or near_pi
    return near_pi


@njit(cache=True, fastmath=False)
def relative_linearise(T, first, second, M, J, e, D):
    """:func:`relative_errors` and ``D = -Jlog6(M^-1 dT) (J_l - Ad(dT^-1) J_k)``; True if near pi.

    Args:
        T, first, second, M, e: As :func:`relative_errors`.
        J: LOCAL Jacobians of oMf, shape (N, 6, n).
        D: d e / dp, shape (P, 6, n), written.
    """
    dT, E = np.empty((1, 3, 4)), np.empty((3, 4))
    dT2 = dT[0]  # the same memory as a (3, 4) transform
    L, LA, work = np.empty((6, 6)), np.empty((6, 6)), np.empty((1, 6))
    n = J.shape[2]
    near_pi = False
    for i in range(first.shape[0]):
        k, l = first[i], second[i]
        _inverse_times(T, k, T, l, dT2)
        _inverse_times(dT, 0, M, i, E)
        near_pi = _log6(E, e, i, L, False) or near_pi
        _inverse_times(M, i, dT, 0, E)  # M^-1 dT, for its Jlog6
        near_pi = _log6(E, work, 0, L, True) or near_pi
        _times_action_inverse(L, dT2, LA)
        for a in range(6):
            for c in range(n):
                D[i, a, c] = 0.0
            for r in range(6):
                x, y = LA[a, r], L[a, r]
                for c in range(n):
                    D[i, a, c] += x * J[k, r, c] - y * J[l, r, c]
    return near_pi


@njit(cache=True, fastmath=False)
def jexp6_blocks(twists, G):
    """G <- the block diagonal of ``pin.Jexp6(twists[j])``: the generic error model's placement
    Jacobian (``M_j exp6(delta_j)``), shape (6 J, 6 J), from twists (J, 6).

    Pinocchio's formulas: Jexp3(w) (a I - b [w]x ... , with a = sin t / t, b = -(1 - cos t) / t^2,
    c = (1 - a) / t^2, or their series below t = eps^(1/4)) on both diagonal blocks, and
    ``-Jexp3(w) J`` above, J = [p]x / 2 + beta' (w.p) w w^T - (t^2 beta' + 2 beta) p w^T
    + (w.p) beta I + beta w p^T with p = Jexp3(w)^T v.
    """
    for i in range(G.shape[0]):
        for j in range(G.shape[1]):
            G[i, j] = 0.0
    for k in range(twists.shape[0]):
        o = 6 * k
        v0, v1, v2 = twists[k, 0], twists[k, 1], twists[k, 2]
        w0, w1, w2 = twists[k, 3], twists[k, 4], twists[k, 5]
        t2 = w0 * w0 + w1 * w1 + w2 * w2
        t = math.sqrt(t2)
        if t < PREC3:
            a, b, c = 1 - t2 / 6, -0.5 - t2 / 24, 1 / 6 - t2 / 120
            beta, beta_dot = 1 / 12 + t2 / 720, 1 / 360
        else:
            st, ct = math.sin(t), math.cos(t)
            tinv = 1 / t
            t2inv, inv_2_2ct = tinv * tinv, 1 / (2 * (1 - ct))
            a = st * tinv
            b, c = -(1 - ct) * t2inv, t2inv * (1 - a)
            beta = t2inv - st * tinv * inv_2_2ct
            beta_dot = -2 * t2inv * t2inv + (1 + st * tinv) * t2inv * inv_2_2ct
        w = (w0, w1, w2)
        for i in range(3):  # Jexp3, on both diagonal blocks
            for j in range(3):
                G[o + i, o + j] = c * w[i] * w[j]
            G[o + i, o + i] += a
        _add_skew(G, o, o, b * w0, b * w1, b * w2)
        for i in range(3):
            for j in range(3):
                G[o + 3 + i, o + 3 + j] = G[o + i, o + j]
        p0 = G[o, o] * v0 + G[o + 1, o] * v1 + G[o + 2, o] * v2  # p = Jexp3^T v
        p1 = G[o, o + 1] * v0 + G[o + 1, o + 1] * v1 + G[o + 2, o + 1] * v2
        p2 = G[o, o + 2] * v0 + G[o + 1, o + 2] * v1 + G[o + 2, o + 2] * v2
        p = (p0, p1, p2)
        wTp = w0 * p0 + w1 * p1 + w2 * p2
        J = np.empty((3, 3))
        for i in range(3):
            for j in range(3):
                J[i, j] = (
                    (beta_dot * wTp) * w[i] * w[j]
                    - (t2 * beta_dot + 2 * beta) * p[i] * w[j]
                    + beta * w[i] * p[j]
                )
            J[i, i] += wTp * beta
        _add_skew(J, 0, 0, 0.5 * p0, 0.5 * p1, 0.5 * p2)
        for i in range(3):
            for j in range(3):
                G[o + i, o + 3 + j] = -(
                    G[o + i, o] * J[0, j] + G[o + i, o + 1] * J[1, j] + G[o + i, o + 2] * J[2, j]
                )
