"""Compiled kernels (numba) for the hot part of :class:`pinocal.fit.batch_cost.BatchCost`.

For every particle p and configuration k the kernels chain the camera pose

    oMt(p, k) = M'_1 Z_1(q_k1) M'_2 Z_2(q_k2) ... M'_n Z_n(q_kn) C'

(the axis-aligned placements of :func:`pinocal.model.batch.camera_poses_batch`: every joint motion
Z is
a rotation about, or a translation along, z), form the formulation's pose errors E, take their
SE(3) logarithm (v, w) with the same branches and Taylor terms as :func:`pinocal.model.batch.log6`
(which follows Pinocchio), and sum ``H_p = sum |v|^2 + k_w sum |w|^2`` in a fixed order, so that
a particle's cost does not depend on the others or on threads.

Rigid transforms are (3, 4) arrays ``[R | t]`` [m]; a (4, 4) placement is read through its first
three rows. Rotations within eps^(1/3) of pi are not handled here (``pin.log3`` is): the kernels
flag their particle and the caller recomputes it with the numpy path.

The kernels are serial: on the 2-core benchmark machine ``prange`` over the particles gave PSO
medians only 1-14 % below the serial kernel's, with a spread several times larger, so it is not
used. No fastmath: the costs
equal the per-particle Pinocchio reference to ~1e-14 relative. ``error_model="numpy"`` (no
ZeroDivisionError checks, a division by zero gives inf as in numpy) lets the log stages run on
SIMD lanes; their unused branches get safe inputs. Compiled on first use (a few seconds) and
cached on disk (``cache=True``).

Importing this module needs numba; without it :meth:`pinocal.fit.problem.Problem.costs` evaluates
the cost row by row with Pinocchio (the numpy code of :mod:`pinocal.model.batch` is the kernels'
reference).
"""

from __future__ import annotations

import math

import numpy as np

from pinocal.model.numba_cache import njit

EPS = float(np.finfo(float).eps)
#: Pinocchio's TaylorSeriesExpansion<double>::precision<2>() and <3>() (as in pinocal.model.batch).
PREC2, PREC3 = EPS ** (1 / 3), EPS ** (1 / 4)


def motion_table(
    qs: np.ndarray,
    q_index: tuple[int, ...],
    revolute: tuple[bool, ...],
    unbounded: tuple[bool, ...] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Joint motions of N configurations in the kernels' layout.

    Args:
        qs: Configurations, shape (N, nq) [rad or m].
        q_index: Column of each chain joint in q.
        revolute: Whether each chain joint turns (else it slides along z).
        unbounded: Whether each chain joint is continuous: its q is (cos, sin) at columns
            q_index, q_index + 1, used as is (as Pinocchio does). Default: none is.

    Returns:
        Motions, shape (n, 2, N): (cos q, sin q) of a revolute joint, (q [m], 0) of a prismatic
        one; and the revolute flags, shape (n,) (uint8).
    """
    qs = np.asarray(qs, dtype=float)
    q = qs[:, list(q_index)].T  # (n, N)
    turns = np.array(revolute, dtype=bool)[:, None]
    table = np.zeros((q.shape[0], 2, q.shape[1]))
    table[:, 0] = np.where(turns, np.cos(q), q)
    table[:, 1] = np.where(turns, np.sin(q), 0.0)
    for i, continuous in enumerate(unbounded or ()):
        if continuous:
            table[i, 0], table[i, 1] = qs[:, q_index[i]], qs[:, q_index[i] + 1]
    return table, turns.ravel().astype(np.uint8)


# --- placements of every particle ---------------------------------------------------------------


@njit(cache=True, fastmath=False)
def full_parameters(p0, free, xs, out):
    """out[p] <- p0 with out[p, free] = xs[p, :len(free)]: the error-model vector of each particle.

    Args:
        p0: Values of the parameters not estimated, shape (n,).
        free: Indices of the estimated parameters, shape (F,).
        xs: Unknowns, shape (P, >= F).
        out: Parameter vectors, shape (P, n), written.
    """
    for p in range(xs.shape[0]):
        for i in range(p0.shape[0]):
            out[p, i] = p0[i]
        for i in range(free.shape[0]):
            out[p, free[i]] = xs[p, i]


@njit(cache=True, fastmath=False)
def dh_placements(nominal, rows, slots, columns, ps, out):
    """``Tz(d) Tx(a) Rx(alpha) Ry(beta) Rz(theta)`` of every placement, as batch._dh_placements.

    Args:
        nominal: Nominal (d, a, alpha, beta, theta) of each placement, shape (5, n + 1).
        rows, slots, columns: ps[:, columns] adds to nominal[rows, slots], each shape (C,).
        ps: Parameter vectors, shape (P, size) [m, rad].
        out: Placements (joints, then the camera), shape (P, n + 1, 3, 4) [m], written.
    """
    values = np.empty((5, nominal.shape[1]))
    for p in range(ps.shape[0]):
        for i in range(5):
            for j in range(nominal.shape[1]):
                values[i, j] = nominal[i, j]
        for c in range(columns.shape[0]):
            values[rows[c], slots[c]] += ps[p, columns[c]]
        for j in range(nominal.shape[1]):
            _dh_placement(values[:, j], out[p, j])


@njit(cache=True, fastmath=False)
def _dh_placement(values, M):
    """M <- ``Tz(d) Tx(a) Rx(alpha) Ry(beta) Rz(theta)``, values = (d, a, alpha, beta, theta)."""
    alpha, beta, theta = values[2], values[3], values[4]
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    ct, st = math.cos(theta), math.sin(theta)
    # Columns c0 = (c00, c01, c02), c1 of Rx(alpha) Ry(beta); Rz(theta) then mixes them.
    c00, c01, c02 = cb, sa * sb, -ca * sb
    c10, c11, c12 = 0.0, ca, sa
    M[0, 0], M[1, 0], M[2, 0] = ct * c00 + st * c10, ct * c01 + st * c11, ct * c02 + st * c12
    M[0, 1], M[1, 1], M[2, 1] = ct * c10 - st * c00, ct * c11 - st * c01, ct * c12 - st * c02
    M[0, 2], M[1, 2], M[2, 2] = sb, -sa * cb, ca * cb
    M[0, 3], M[1, 3], M[2, 3] = values[1], 0.0, values[0]


@njit(cache=True, fastmath=False)
def _exp6(xi, out):
    """out <- exp6(xi), xi = (v [m], w [rad]), shape (6,) -> (3, 4), as batch.exp6 (pin.exp6)."""
    v0, v1, v2, w0, w1, w2 = xi[0], xi[1], xi[2], xi[3], xi[4], xi[5]
    t2 = w0 * w0 + w1 * w1 + w2 * w2
    t = math.sqrt(t2)
    if t < PREC3:
        a_v, a_wxv, a_w, diag = 1 - t2 / 6, 0.5 - t2 / 24, 1 / 6 - t2 / 120, 1 - t2 / 2
    else:
        st, ct = math.sin(t), math.cos(t)
        a_v = st / t  # sin t / t
        a_wxv = (1 - ct) / (t * t)  # (1 - cos t) / t^2
        a_w = (1 - a_v) / (t * t)  # (t - sin t) / t^3
        diag = ct
    u0, u1, u2 = a_v * w0, a_v * w1, a_v * w2
    out[0, 0] = a_wxv * w0 * w0 + diag
    out[1, 1] = a_wxv * w1 * w1 + diag
    out[2, 2] = a_wxv * w2 * w2 + diag
    out[0, 1], out[1, 0] = a_wxv * w0 * w1 - u2, a_wxv * w1 * w0 + u2
    out[0, 2], out[2, 0] = a_wxv * w0 * w2 + u1, a_wxv * w2 * w0 - u1
    out[1, 2], out[2, 1] = a_wxv * w1 * w2 - u0, a_wxv * w2 * w1 + u0
    wv = a_w * (w0 * v0 + w1 * v1 + w2 * v2)
    out[0, 3] = a_v * v0 + wv * w0 + a_wxv * (w1 * v2 - w2 * v1)
    out[1, 3] = a_v * v1 + wv * w1 + a_wxv * (w2 * v0 - w0 * v2)
    out[2, 3] = a_v * v2 + wv * w2 + a_wxv * (w0 * v1 - w1 * v0)


@njit(cache=True, fastmath=False)
def _compose(A, B, out):
    """out <- A B for rigid transforms [R | t] (3 or 4, 4): ``[R_A R_B | R_A t_B + t_A]``."""
    for i in range(3):
        a0, a1, a2 = A[i, 0], A[i, 1], A[i, 2]
        for j in range(3):
            out[i, j] = a0 * B[0, j] + a1 * B[1, j] + a2 * B[2, j]
        out[i, 3] = a0 * B[0, 3] + a1 * B[1, 3] + a2 * B[2, 3] + A[i, 3]


@njit(cache=True, fastmath=False)
def exp6_placements(nominal, twists, out):
    """``nominal[j] exp6(twists[p, j])`` for every particle p and placement j.

    Args:
        nominal: Nominal placements, shape (J, 4, 4) [m].
        twists: Twists (v [m], w [rad]), shape (P, J, 6).
        out: Placements, shape (P, J, 3, 4) [m], written.
    """
    X = np.empty((3, 4))
    for p in range(twists.shape[0]):
        for j in range(twists.shape[1]):
            _exp6(twists[p, j], X)
            _compose(nominal[j], X, out[p, j])


@njit(cache=True, fastmath=False)
def align_axes(placements, select, Q, out):
    """Chain placements with the joint axes turned into z, ``M'_j = Q_{j-1}^T M_j Q_j``.

    Args:
        placements: Joint placements then the camera's, shape (P, J + 1, 3 or 4, 4) [m].
        select: Index in placements of each chain joint, shape (n,).
        Q: Alignment rotation of each chain joint, shape (n, 3, 3) (Q_0 = I before the first).
        out: Chain placements then the camera's C' = Q_n^T C, shape (P, n + 1, 3, 4), written.
    """
    n = select.shape[0]
    X = np.empty((3, 4))
    for p in range(placements.shape[0]):
        for j in range(n + 1):
            M = placements[p, select[j]] if j < n else placements[p, placements.shape[1] - 1]
            for i in range(3):
                for c in range(4):
                    X[i, c] = M[i, c]
            if j < n:  # X = M Q_j
                for i in range(3):
                    for c in range(3):
                        X[i, c] = M[i, 0] * Q[j, 0, c] + M[i, 1] * Q[j, 1, c] + M[i, 2] * Q[j, 2, c]
            Y = out[p, j]
            for i in range(3):
                for c in range(4):
                    Y[i, c] = X[i, c]
            if j > 0:  # Y = Q_{j-1}^T X
                for i in range(3):
                    for c in range(4):
                        Y[i, c] = Q[j - 1, 0, i] * X[0, c] + Q[j - 1, 1, i] * X[1, c]
                        Y[i, c] += Q[j - 1, 2, i] * X[2, c]


@njit(cache=True, fastmath=False)
def plate_poses(oMc0, xs, start, out):
    """``oMc0 exp6(xs[p, start:start + 6])`` for every particle: the plate pose estimates.

    Args:
        oMc0: Initial plate pose, shape (4, 4) [m].
        xs: Unknowns, shape (P, start + 6).
        start: Index of the plate correction in x.
        out: Plate poses, shape (P, 3, 4) [m], written.
    """
    X = np.empty((3, 4))
    for p in range(xs.shape[0]):
        _exp6(xs[p, start : start + 6], X)
        _compose(oMc0, X, out[p])


# --- forward kinematics, one particle at all configurations -----------------------------------


@njit(cache=True, fastmath=False)
def _camera_poses(placed, revolute, motion, T):
    """Camera poses of one particle at every configuration, component-first.

    The loop over configurations is innermost and straight-line, so that it runs on SIMD lanes:
    ``T <- T M'_j`` is ``[R R_M | R t_M + t]`` and the joint motion after it mixes columns 0, 1
    (``T Rz(q)``: c0 cos q + c1 sin q, c1 cos q - c0 sin q) or adds ``q c2`` to column 3
    (``T Tz(q)``).

    Args:
        placed: Axis-aligned chain placements M'_j, then the camera's C', shape (n + 1, 3, 4) [m].
        revolute: Joint kinds, shape (n,).
        motion: Joint motions, shape (n, 2, N) (see :func:`motion_table`).
        T: Output poses, T[i, j, k] = oMt(k)[i, j], shape (3, 4, N) [m].
    """
    N, n = T.shape[2], revolute.shape[0]
    for i in range(3):
        for j in range(4):
            for k in range(N):
                T[i, j, k] = placed[0, i, j]
    for joint in range(n):
        if joint > 0:
            _compose_all(T, placed[joint], N)
        if revolute[joint]:
            _turn(T, motion[joint, 0], motion[joint, 1], N)
        else:
            _slide(T, motion[joint, 0], N)
    _compose_all(T, placed[n], N)


@njit(cache=True, fastmath=False)
def _compose_all(T, M, N):
    """T <- T M on component-first poses T (3, 4, N), for one rigid transform M (3 or 4, 4)."""
    m00, m01, m02, m03 = M[0, 0], M[0, 1], M[0, 2], M[0, 3]
    m10, m11, m12, m13 = M[1, 0], M[1, 1], M[1, 2], M[1, 3]
    m20, m21, m22, m23 = M[2, 0], M[2, 1], M[2, 2], M[2, 3]
    for i in range(3):
        r0, r1, r2, r3 = T[i, 0], T[i, 1], T[i, 2], T[i, 3]
        for k in range(N):
            a, b, c = r0[k], r1[k], r2[k]
            r0[k] = a * m00 + b * m10 + c * m20
            r1[k] = a * m01 + b * m11 + c * m21
            r2[k] = a * m02 + b * m12 + c * m22
            r3[k] = a * m03 + b * m13 + c * m23 + r3[k]


@njit(cache=True, fastmath=False)
def _turn(T, cos, sin, N):
    """T <- T Rz(q) on component-first poses T (3, 4, N), given cos q and sin q, shape (N,)."""
    for i in range(3):
        r0, r1 = T[i, 0], T[i, 1]
        for k in range(N):
            x, y = r0[k], r1[k]
            r0[k] = x * cos[k] + y * sin[k]
            r1[k] = y * cos[k] - x * sin[k]


@njit(cache=True, fastmath=False)
def _slide(T, q, N):
    """T <- T Tz(q) on component-first poses T (3, 4, N), given q [m], shape (N,)."""
    for i in range(3):
        r2, r3 = T[i, 2], T[i, 3]
        for k in range(N):
            r3[k] += q[k] * r2[k]


# --- SE(3) log of many errors, in stages ---------------------------------------------------------
#
# One log is a long chain of dependent sqrt, div, acos, sin, cos. Done one error at a time it
# waits on latencies; done in stages over all M errors of a particle (component-first rows of a
# work array W, shape (NW, M)), each stage's iterations are independent and the arithmetic ones
# run on SIMD lanes. The math, Pinocchio's: log3 of the renormalised R (columns c0, c1
# normalised, c2 = c0 x c1, then c0 = c1 x c2) is ``w = theta / sin(theta) unSkew(R)``, with a
# Taylor series of theta / sin(theta) below theta = eps^(1/3); log6 adds
# ``v = alpha p - w x p / 2 + beta (w . p) w``, with alpha, beta in closed form or, when
# tr R >= 3 - eps^(1/3), their Taylor series in |unSkew(R)|^2 of the raw R.

#: Rows of W: the errors E (row 4 i + j is E[i, j]), then the stages' intermediate values.
_T2, _TR, _COS, _TRN, _B0, _N2 = 12, 13, 14, 15, 16, 19  # _B0 .. _B0 + 2: unSkew
_THETA, _ST, _CT, _VV, _WW = 20, 21, 22, 23, 24
NW = 25


@njit(cache=True, fastmath=False, error_model="numpy")
def _log6_rotation_terms(W, M):
    """Stage 1: trace and |unSkew|^2 of the raw R, trace, cos and unSkew of the renormalised R."""
    for m in range(M):
        e00, e01, e02 = W[0, m], W[1, m], W[2, m]
        e10, e11, e12 = W[4, m], W[5, m], W[6, m]
        e20, e21, e22 = W[8, m], W[9, m], W[10, m]
        a0, a1, a2 = 0.5 * (e21 - e12), 0.5 * (e02 - e20), 0.5 * (e10 - e01)
        W[_T2, m] = a0 * a0 + a1 * a1 + a2 * a2
        W[_TR, m] = e00 + e11 + e22
        n1 = math.sqrt(e01 * e01 + e11 * e11 + e21 * e21)
        y0, y1, y2 = e01 / n1, e11 / n1, e21 / n1
        n0 = math.sqrt(e00 * e00 + e10 * e10 + e20 * e20)
        x0, x1, x2 = e00 / n0, e10 / n0, e20 / n0
        z0, z1, z2 = x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0  # c2 = c0 x c1
        x0, x1, x2 = y1 * z2 - y2 * z1, y2 * z0 - y0 * z2, y0 * z1 - y1 * z0  # c0 = c1 x c2
        trn = x0 + y1 + z2
        W[_TRN, m] = trn
        W[_COS, m] = (trn - 1) / 2
        b0, b1, b2 = 0.5 * (y2 - z1), 0.5 * (z0 - x2), 0.5 * (x1 - y0)
        W[_B0, m], W[_B0 + 1, m], W[_B0 + 2, m] = b0, b1, b2
        W[_N2, m] = b0 * b0 + b1 * b1 + b2 * b2


@njit(cache=True, fastmath=False, error_model="numpy")
def _log6_angles(W, M):
    """Stage 2: theta, and sin theta, cos theta where a closed form needs them (else 0)."""
    for m in range(M):
        cos, tr = W[_COS, m], W[_TR, m]
        if W[_TRN, m] <= 3 - PREC2:
            theta = math.acos(min(max(cos, -1.0), 1.0))
        else:
            theta = math.sqrt(2 * (1 - cos) + EPS * EPS)
        W[_THETA, m] = theta
        if tr < 3 - PREC2:  # both (one sincos)
            W[_ST, m], W[_CT, m] = math.sin(theta), math.cos(theta)
        else:
            W[_ST, m], W[_CT, m] = math.sin(theta) if theta >= PREC2 else 0.0, 0.0


@njit(cache=True, fastmath=False, error_model="numpy")
def _log6_twists(W, M):
    """Stage 3: |v|^2 [m^2] and |w|^2 [rad^2] of each log (the unused branch gets safe inputs)."""
    for m in range(M):
        theta, st, ct, n2, t2 = W[_THETA, m], W[_ST, m], W[_CT, m], W[_N2, m], W[_T2, m]
        big = theta >= PREC2
        scale = theta / (st if big else 1.0) if big else 1 + n2 / 6 + n2 * n2 * 3 / 40
        w0, w1, w2 = scale * W[_B0, m], scale * W[_B0 + 1, m], scale * W[_B0 + 2, m]
        small = W[_TR, m] >= 3 - PREC2
        ts = 1.0 if small else theta
        one_c = 1.0 if small else 1 - ct
        alpha = 1 - t2 / 12 - t2 * t2 / 720 if small else ts * st / (2 * one_c)
        beta = 1 / 12 + t2 / 720 if small else 1 / (ts * ts) - st / (2 * ts * one_c)
        p0, p1, p2 = W[3, m], W[7, m], W[11, m]
        bwp = beta * (w0 * p0 + w1 * p1 + w2 * p2)
        v0 = alpha * p0 - 0.5 * (w1 * p2 - w2 * p1) + bwp * w0
        v1 = alpha * p1 - 0.5 * (w2 * p0 - w0 * p2) + bwp * w1
        v2 = alpha * p2 - 0.5 * (w0 * p1 - w1 * p0) + bwp * w2
        W[_VV, m] = v0 * v0 + v1 * v1 + v2 * v2
        W[_WW, m] = w0 * w0 + w1 * w1 + w2 * w2


@njit(cache=True, fastmath=False)
def _weighted_sum(W, M, k_w):
    """H = sum |v|^2 + k_w sum |w|^2 over the M logs in W, in order; and whether one of the
    rotations was within eps^(1/3) of pi (pin.log3's own branch, not copied here)."""
    pos, ori, near_pi = 0.0, 0.0, False
    for m in range(M):
        pos += W[_VV, m]
        ori += W[_WW, m]
        near_pi = near_pi or W[_COS, m] < -1 + PREC2
    return pos + k_w * ori, near_pi


@njit(cache=True, fastmath=False)
def _log6_cost(W, M, k_w):
    """H of the M errors E in rows 0-11 of W (see the stages above), and the near-pi flag."""
    _log6_rotation_terms(W, M)
    _log6_angles(W, M)
    _log6_twists(W, M)
    return _weighted_sum(W, M, k_w)


@njit(cache=True, fastmath=False)
def log6_squares(E):
    """|v|^2 [m^2], |w|^2 [rad^2] of ``(v, w) = log6(E)`` and the near-pi flag, for E (M, 3, 4).

    The stages on their own (for tests); the cost kernels run them on their work arrays.
    """
    M = E.shape[0]
    W = np.empty((NW, M))
    for m in range(M):
        for i in range(3):
            for j in range(4):
                W[4 * i + j, m] = E[m, i, j]
    _log6_cost(W, M, 1.0)
    vv, ww, near_pi = np.empty(M), np.empty(M), np.empty(M, dtype=np.bool_)
    for m in range(M):
        vv[m], ww[m], near_pi[m] = W[_VV, m], W[_WW, m], W[_COS, m] < -1 + PREC2
    return vv, ww, near_pi


# --- the formulations ---------------------------------------------------------------------------


@njit(cache=True, fastmath=False)
def _relative_errors(Ta, Tb, measured, W):
    """Rows 0-11 of W <- E_m = oMt_b^-1 oMt_a dT_m, as BatchCost._relative_errors.

    The poses of pair m are Ta[..., m] and Tb[..., m + 1], so that the loop runs on SIMD lanes:
    adjacent pairs read T itself twice, other pairs copies gathered into that layout.

    Args:
        Ta, Tb: Camera poses, component-first, shape (3, 4, >= M + 1) [m].
        measured: Measured relative poses dT_m, component-first, shape (3, 4, M) [m].
        W: Work array, shape (NW, >= M).
    """
    M = measured.shape[2]
    for j in range(4):  # column j of A = oMt_a dT_m - [0 | t_b], then E = R_b^T A
        translation = j == 3
        for m in range(M):
            d0, d1, d2 = measured[0, j, m], measured[1, j, m], measured[2, j, m]
            x0 = Ta[0, 0, m] * d0 + Ta[0, 1, m] * d1 + Ta[0, 2, m] * d2
            x1 = Ta[1, 0, m] * d0 + Ta[1, 1, m] * d1 + Ta[1, 2, m] * d2
            x2 = Ta[2, 0, m] * d0 + Ta[2, 1, m] * d1 + Ta[2, 2, m] * d2
            if translation:
                x0 = x0 + Ta[0, 3, m] - Tb[0, 3, m + 1]
                x1 = x1 + Ta[1, 3, m] - Tb[1, 3, m + 1]
                x2 = x2 + Ta[2, 3, m] - Tb[2, 3, m + 1]
            W[j, m] = Tb[0, 0, m + 1] * x0 + Tb[1, 0, m + 1] * x1 + Tb[2, 0, m + 1] * x2
            W[4 + j, m] = Tb[0, 1, m + 1] * x0 + Tb[1, 1, m + 1] * x1 + Tb[2, 1, m + 1] * x2
            W[8 + j, m] = Tb[0, 2, m + 1] * x0 + Tb[1, 2, m + 1] * x1 + Tb[2, 2, m + 1] * x2


@njit(cache=True, fastmath=False)
def _gather(T, index, shift, out):
    """out[..., m + shift] <- T[..., index[m]] for poses T (3, 4, N), out (3, 4, >= M + shift)."""
    for i in range(3):
        for j in range(4):
            for m in range(index.shape[0]):
                out[i, j, m + shift] = T[i, j, index[m]]


@njit(cache=True, fastmath=False)
def _plate_errors(T, oMc, cMt, W):
    """Rows 0-11 of W <- E_n = tMc_n^-1 oMt_n^-1 oMc, as BatchCost._plate_errors.

    Args:
        T: Camera poses, component-first, shape (3, 4, N) [m].
        oMc: The particle's plate pose, shape (3 or 4, 4) [m].
        cMt: Inverses of the measured poses tMc_n, component-first, shape (3, 4, N) [m].
        W: Work array, shape (NW, >= N).
    """
    for n in range(T.shape[2]):
        for j in range(4):  # column j of B = R_n^T (oMc - [0 | t_n]), then E = cMt_n B
            y0, y1, y2 = oMc[0, j], oMc[1, j], oMc[2, j]
            if j == 3:
                y0, y1, y2 = y0 - T[0, 3, n], y1 - T[1, 3, n], y2 - T[2, 3, n]
            x0 = T[0, 0, n] * y0 + T[1, 0, n] * y1 + T[2, 0, n] * y2
            x1 = T[0, 1, n] * y0 + T[1, 1, n] * y1 + T[2, 1, n] * y2
            x2 = T[0, 2, n] * y0 + T[1, 2, n] * y1 + T[2, 2, n] * y2
            for i in range(3):
                e = cMt[i, 0, n] * x0 + cMt[i, 1, n] * x1 + cMt[i, 2, n] * x2
                W[4 * i + j, n] = e + cMt[i, 3, n] if j == 3 else e


@njit(cache=True, fastmath=False)
def relative_costs(placed, revolute, motion, k, l, measured, k_w, out, near_pi):
    """H of every particle in a relative-pose formulation (adjacent or all pairs).

    Args:
        placed: Axis-aligned chain placements then the camera's, shape (P, n + 1, 3, 4) [m]
            (:func:`align_axes`).
        revolute, motion: See :func:`motion_table`; motion has shape (n, 2, N).
        k, l: Pair indices, shape (M,); measured: dT of each pair, component-first, shape
            (3, 4, M) [m].
        k_w: Orientation weight [m^2/rad^2].
        out: Costs H [m^2], shape (P,), written.
        near_pi: Per particle, whether an error turned by ~pi, shape (P,), written.
    """
    M = k.shape[0]
    adjacent = M == motion.shape[2] - 1
    for m in range(M):
        adjacent = adjacent and k[m] == m and l[m] == m + 1
    T = np.empty((3, 4, motion.shape[2]))
    Ta, Tb = (T, T) if adjacent else (np.empty((3, 4, M + 1)), np.empty((3, 4, M + 1)))
    W = np.empty((NW, M))
    for p in range(placed.shape[0]):
        _camera_poses(placed[p], revolute, motion, T)
        if not adjacent:
            _gather(T, k, 0, Ta)
            _gather(T, l, 1, Tb)
        _relative_errors(Ta, Tb, measured, W)
        out[p], near_pi[p] = _log6_cost(W, M, k_w)


@njit(cache=True, fastmath=False)
def plate_costs(placed, revolute, motion, oMc, cMt, k_w, out, near_pi):
    """H of every particle in the plate formulation (absolute poses, estimated plate).

    Args:
        placed, revolute, motion, k_w, out, near_pi: As :func:`relative_costs`.
        oMc: Plate pose of each particle, shape (P, 3 or 4, 4) [m].
        cMt: Inverses of the measured poses, component-first, shape (3, 4, N) [m].
    """
    T = np.empty((3, 4, motion.shape[2]))
    W = np.empty((NW, motion.shape[2]))
    for p in range(placed.shape[0]):
        _camera_poses(placed[p], revolute, motion, T)
        _plate_errors(T, oMc[p], cMt, W)
        out[p], near_pi[p] = _log6_cost(W, motion.shape[2], k_w)
