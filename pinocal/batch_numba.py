"""Compiled kernels (numba) for the hot part of :class:`pinocal.batch.BatchCost`.

For every particle p and configuration k the kernels chain the camera pose

    oMt(p, k) = M'_1 Z_1(q_k1) M'_2 Z_2(q_k2) ... M'_n Z_n(q_kn) C'

(the axis-aligned placements of :func:`pinocal.batch.camera_poses_batch`: every joint motion Z is
a rotation about, or a translation along, z), form the formulation's pose errors E, take their
SE(3) logarithm (v, w) with the same branches and Taylor terms as :func:`pinocal.batch.log6`
(which follows Pinocchio), and sum ``H_p = sum |v|^2 + k_w sum |w|^2`` in a fixed order, so that
a particle's cost does not depend on the others or on threads.

Rigid transforms are (3, 4) arrays ``[R | t]`` [m]; a (4, 4) placement is read through its first
three rows. Rotations within eps^(1/3) of pi are not handled here (``pin.log3`` is): the kernels
flag their particle and the caller recomputes it with the numpy path.

Importing this module needs numba; :mod:`pinocal.batch` falls back on numpy without it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

EPS = float(np.finfo(float).eps)
#: Pinocchio's TaylorSeriesExpansion<double>::precision<2>() and <3>() (as in pinocal.batch).
PREC2, PREC3 = EPS ** (1 / 3), EPS ** (1 / 4)


def motion_table(qs: np.ndarray, q_index: tuple[int, ...], revolute: tuple[bool, ...]):
    """Joint motions of N configurations in the kernels' layout.

    Args:
        qs: Configurations, shape (N, nq) [rad or m].
        q_index: Column of each chain joint in q.
        revolute: Whether each chain joint turns (else it slides along z).

    Returns:
        Motions, shape (n, 2, N): (cos q, sin q) of a revolute joint, (q [m], 0) of a prismatic
        one; and the revolute flags, shape (n,) (uint8).
    """
    q = np.asarray(qs, dtype=float)[:, list(q_index)].T  # (n, N)
    turns = np.array(revolute, dtype=bool)[:, None]
    table = np.zeros((q.shape[0], 2, q.shape[1]))
    table[:, 0] = np.where(turns, np.cos(q), q)
    table[:, 1] = np.where(turns, np.sin(q), 0.0)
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
        out[p, :] = p0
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
    values = np.empty_like(nominal)
    for p in range(ps.shape[0]):
        values[:, :] = nominal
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
            X[:, :] = M[:3]
            if j < n:  # X = M Q_j
                for i in range(3):
                    for c in range(3):
                        X[i, c] = M[i, 0] * Q[j, 0, c] + M[i, 1] * Q[j, 1, c] + M[i, 2] * Q[j, 2, c]
            Y = out[p, j]
            Y[:, :] = X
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
    N = T.shape[2]
    for i in range(3):
        for j in range(4):
            T[i, j, :] = placed[0, i, j]
    n = revolute.shape[0]
    for joint in range(n + 1):
        if joint > 0:
            _compose_right(T, placed[joint], N)
        if joint < n:
            if revolute[joint]:
                _turn(T, motion[joint, 0], motion[joint, 1], N)
            else:
                _slide(T, motion[joint, 0], N)


@njit(cache=True, fastmath=False)
def _compose_right(T, M, N):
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


@njit(cache=True, fastmath=False)
def _log6_squares(E):
    """|v|^2 [m^2] and |w|^2 [rad^2] of ``(v, w) = log6(E)``, and whether E turns by ~pi.

    The rotation log is Pinocchio's ``log3`` of the renormalised R (columns c0, c1 normalised,
    c2 = c0 x c1, then c0 = c1 x c2): ``w = theta / sin(theta) unSkew(R)``, with a Taylor series
    of theta / sin(theta) below theta = eps^(1/3). The translation part is
    ``v = alpha p - w x p / 2 + beta (w . p) w``, with alpha, beta in closed form or, when
    tr R >= 3 - eps^(1/3), their Taylor series in |unSkew(R)|^2 (Pinocchio's ``log6``).
    """
    # Raw R: unSkew and trace drive log6's Taylor branch.
    a0 = 0.5 * (E[2, 1] - E[1, 2])
    a1 = 0.5 * (E[0, 2] - E[2, 0])
    a2 = 0.5 * (E[1, 0] - E[0, 1])
    t2 = a0 * a0 + a1 * a1 + a2 * a2
    tr = E[0, 0] + E[1, 1] + E[2, 2]
    # Renormalised R (only its trace and antisymmetric part are needed).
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
    if theta >= PREC2:
        scale = theta / math.sin(theta)
    else:
        scale = 1 + n2 / 6 + n2 * n2 * 3 / 40
    w0, w1, w2 = scale * b0, scale * b1, scale * b2
    if tr >= 3 - PREC2:
        alpha = 1 - t2 / 12 - t2 * t2 / 720
        beta = 1 / 12 + t2 / 720
    else:
        st, ct = math.sin(theta), math.cos(theta)
        alpha = theta * st / (2 * (1 - ct))
        beta = 1 / (theta * theta) - st / (2 * theta * (1 - ct))
    p0, p1, p2 = E[0, 3], E[1, 3], E[2, 3]
    bwp = beta * (w0 * p0 + w1 * p1 + w2 * p2)
    v0 = alpha * p0 - 0.5 * (w1 * p2 - w2 * p1) + bwp * w0
    v1 = alpha * p1 - 0.5 * (w2 * p0 - w0 * p2) + bwp * w1
    v2 = alpha * p2 - 0.5 * (w0 * p1 - w1 * p0) + bwp * w2
    near_pi = cos < -1 + PREC2
    return v0 * v0 + v1 * v1 + v2 * v2, w0 * w0 + w1 * w1 + w2 * w2, near_pi


# --- the formulations ---------------------------------------------------------------------------


@njit(cache=True, fastmath=False)
def _relative_cost(T, k, l, measured, k_w, E):
    """H of one particle over the pairs: E_m = oMt_l^-1 oMt_k dT_m, as BatchCost._relative_errors.

    Args:
        T: Camera poses, component-first, shape (3, 4, N) [m].
        k, l: Pair indices, shape (M,).
        measured: Measured relative poses dT_m, shape (M, 3 or 4, 4) [m].
        k_w: Orientation weight [m^2/rad^2].
        E: Work space, shape (3, 4).

    Returns:
        H [m^2], and whether some error turned by ~pi (H then is not Pinocchio's).
    """
    pos, ori, near_pi = 0.0, 0.0, False
    for m in range(k.shape[0]):
        a, b, D = k[m], l[m], measured[m]
        for j in range(4):  # column j of A = oMt_a dT_m - [0 | t_b], then E = R_b^T A
            x0 = T[0, 0, a] * D[0, j] + T[0, 1, a] * D[1, j] + T[0, 2, a] * D[2, j]
            x1 = T[1, 0, a] * D[0, j] + T[1, 1, a] * D[1, j] + T[1, 2, a] * D[2, j]
            x2 = T[2, 0, a] * D[0, j] + T[2, 1, a] * D[1, j] + T[2, 2, a] * D[2, j]
            if j == 3:
                x0 = x0 + T[0, 3, a] - T[0, 3, b]
                x1 = x1 + T[1, 3, a] - T[1, 3, b]
                x2 = x2 + T[2, 3, a] - T[2, 3, b]
            for i in range(3):
                E[i, j] = T[0, i, b] * x0 + T[1, i, b] * x1 + T[2, i, b] * x2
        vv, ww, flag = _log6_squares(E)
        pos += vv
        ori += ww
        near_pi = near_pi or flag
    return pos + k_w * ori, near_pi


@njit(cache=True, fastmath=False)
def _plate_cost(T, oMc, cMt, k_w, E):
    """H of one particle against the plate: E_k = tMc_k^-1 oMt_k^-1 oMc, as _plate_errors.

    Args:
        T: Camera poses, component-first, shape (3, 4, N) [m].
        oMc: The particle's plate pose, shape (3 or 4, 4) [m].
        cMt: Inverses of the measured poses tMc_k, shape (N, 3 or 4, 4) [m].
        k_w: Orientation weight [m^2/rad^2].
        E: Work space, shape (3, 4).

    Returns:
        H [m^2], and whether some error turned by ~pi.
    """
    pos, ori, near_pi = 0.0, 0.0, False
    for n in range(T.shape[2]):
        C = cMt[n]
        for j in range(4):  # column j of B = R_n^T (oMc - [0 | t_n]), then E = cMt_n B
            y0, y1, y2 = oMc[0, j], oMc[1, j], oMc[2, j]
            if j == 3:
                y0, y1, y2 = y0 - T[0, 3, n], y1 - T[1, 3, n], y2 - T[2, 3, n]
            x0 = T[0, 0, n] * y0 + T[1, 0, n] * y1 + T[2, 0, n] * y2
            x1 = T[0, 1, n] * y0 + T[1, 1, n] * y1 + T[2, 1, n] * y2
            x2 = T[0, 2, n] * y0 + T[1, 2, n] * y1 + T[2, 2, n] * y2
            for i in range(3):
                E[i, j] = C[i, 0] * x0 + C[i, 1] * x1 + C[i, 2] * x2
                if j == 3:
                    E[i, j] += C[i, 3]
        vv, ww, flag = _log6_squares(E)
        pos += vv
        ori += ww
        near_pi = near_pi or flag
    return pos + k_w * ori, near_pi


@njit(cache=True, fastmath=False)
def relative_costs(placed, revolute, motion, k, l, measured, k_w, out, near_pi):
    """H of every particle in a relative-pose formulation (adjacent or all pairs).

    Args:
        placed: Axis-aligned chain placements then the camera's, shape (P, n + 1, 3, 4) [m]
            (:func:`align_axes`).
        revolute, motion: See :func:`motion_table`; motion has shape (n, 2, N).
        k, l: Pair indices, shape (M,); measured: dT of each pair, shape (M, 3 or 4, 4) [m].
        k_w: Orientation weight [m^2/rad^2].
        out: Costs H [m^2], shape (P,), written.
        near_pi: Per particle, whether an error turned by ~pi, shape (P,), written.
    """
    T = np.empty((3, 4, motion.shape[2]))
    E = np.empty((3, 4))
    for p in range(placed.shape[0]):
        _camera_poses(placed[p], revolute, motion, T)
        out[p], near_pi[p] = _relative_cost(T, k, l, measured, k_w, E)


@njit(cache=True, fastmath=False)
def plate_costs(placed, revolute, motion, oMc, cMt, k_w, out, near_pi):
    """H of every particle in the plate formulation (absolute poses, estimated plate).

    Args:
        placed, revolute, motion, k_w, out, near_pi: As :func:`relative_costs`.
        oMc: Plate pose of each particle, shape (P, 3 or 4, 4) [m].
        cMt: Inverses of the measured poses, shape (N, 3 or 4, 4) [m].
    """
    T = np.empty((3, 4, motion.shape[2]))
    E = np.empty((3, 4))
    for p in range(placed.shape[0]):
        _camera_poses(placed[p], revolute, motion, T)
        out[p], near_pi[p] = _plate_cost(T, oMc[p], cMt, k_w, E)
