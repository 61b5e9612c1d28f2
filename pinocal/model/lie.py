"""SE(3) logarithm and its Jacobian on stacks of transforms, as Pinocchio computes them one by one.

Functions with a leading underscore take component-first stacks (R (3, 3, K), p (3, K)), so that
every step is one vectorised operation over the K transforms; the public ones take the usual
(K, 4, 4) or (K, 3, 3) + (K, 3) layouts. Each follows Pinocchio 4's ``log.hxx`` (same branches,
same Taylor terms): ``log6`` / ``Jlog6`` of a stack equal ``pin.log6`` / ``pin.Jlog6`` per
transform to rounding (~1e-15).

:func:`absolute_pose` and :func:`relative_pose` are the pose kinds' errors and Jacobians over all
rows in one compiled call (:mod:`pinocal.model.lie_numba`); they return None when the engine
(:mod:`pinocal.model.engine`) does not take the compiled path, numba is not importable or a
rotation is near pi, and the kinds then use the numpy functions here.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np
import pinocchio as pin

from pinocal.model.engine import compiled_module, use_compiled

EPS = np.finfo(float).eps
#: Pinocchio's TaylorSeriesExpansion<double>::precision<2>() and precision<3>().
PREC2, PREC3 = EPS ** (1 / 3), EPS ** (1 / 4)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of component-first vectors, shape (3, K)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _unskew(R: np.ndarray) -> np.ndarray:
    """Pinocchio's unSkew, the vector of (R - R^T) / 2, for R (3, 3, K) -> (3, K)."""
    return 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])


def _norm(v: np.ndarray) -> np.ndarray:
    """Euclidean norms of component-first vectors, shape (3, K) -> (K,)."""
    return np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


def _log3(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``pin.log3`` on component-first stacks, R (3, 3, K) -> (3, K), (K,)."""
    # Pinocchio's renormalize_rotation_matrix: columns c0, c1 normalised, c2 = c0 x c1, then
    # c0 = c1 x c2. Only the trace and the antisymmetric part of the result are needed.
    c1 = R[:, 1] / _norm(R[:, 1])
    c2 = _cross(R[:, 0] / _norm(R[:, 0]), c1)
    c0 = _cross(c1, c2)
    tr = c0[0] + c1[1] + c2[2]
    cos = (tr - 1) / 2
    expansion = np.sqrt(2 * (1 - cos) + EPS * EPS)
    theta = np.where(tr <= 3 - PREC2, np.arccos(np.clip(cos, -1, 1)), expansion)
    a = 0.5 * np.array([c1[2] - c2[1], c2[0] - c0[2], c0[1] - c1[0]])  # unSkew of the result
    n2 = a[0] * a[0] + a[1] * a[1] + a[2] * a[2]
    big = theta >= PREC2
    t = np.where(big, theta / np.sin(np.where(big, theta, 1.0)), 1 + n2 / 6 + n2 * n2 * 3 / 40)
    w = t * a
    for k in np.flatnonzero(cos < -1 + PREC2):  # within eps^(1/3) of pi: Pinocchio's own code
        w[:, k] = pin.log3(R[:, :, k])
        theta[k] = np.linalg.norm(w[:, k])
    return w, theta


def _log6(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``pin.log6`` on component-first stacks, R (3, 3, K), p (3, K) -> (6, K)."""
    w, theta = _log3(R)
    return _log6_from(R, p, w, theta)


def _log6_from(R: np.ndarray, p: np.ndarray, w: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """:func:`_log6` given ``w, theta = _log3(R)``."""
    a = _unskew(R)
    t2 = a[0] * a[0] + a[1] * a[1] + a[2] * a[2]  # Pinocchio's Taylor terms use |unSkew(R)|^2
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    small = tr >= 3 - PREC2
    ts = np.where(small, 1.0, theta)
    st, ct = np.sin(ts), np.cos(ts)
    alpha = np.where(small, 1 - t2 / 12 - t2 * t2 / 720, ts * st / (2 * (1 - ct)))
    beta = np.where(small, 1 / 12 + t2 / 720, 1 / ts**2 - st / (2 * ts * (1 - ct)))
    wp = w[0] * p[0] + w[1] * p[1] + w[2] * p[2]
    v = alpha * p - 0.5 * _cross(w, p) + (beta * wp) * w
    return np.concatenate([v, w])


def _jlog3(theta: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Pinocchio's Jlog3 for angles theta (K,) and rotation vectors w (3, K), -> (3, 3, K)."""
    small = theta < PREC3
    ts = np.where(small, 1.0, theta)  # the branch not taken must not divide by zero
    st, ct = np.sin(ts), np.cos(ts)
    st_1mct = st / np.where(small, 1.0, 1 - ct)
    alpha = np.where(small, 1 / 12 + theta * theta / 720, 1 / (ts * ts) - st_1mct / (2 * ts))
    diag = np.where(small, 0.5 * (2 - theta * theta / 6), 0.5 * (ts * st_1mct))
    A = alpha * w[:, None] * w[None, :]
    _add_diagonal_and_skew(A, diag, 0.5 * w)
    return A


def _add_diagonal_and_skew(M: np.ndarray, d: np.ndarray, h: np.ndarray) -> None:
    """M += d I + [h]x in place, for component-first stacks M (3, 3, K), d (K,), h (3, K)."""
    M[0, 0] += d
    M[1, 1] += d
    M[2, 2] += d
    M[0, 1] -= h[2]
    M[0, 2] += h[1]
    M[1, 0] += h[2]
    M[1, 2] -= h[0]
    M[2, 0] -= h[1]
    M[2, 1] += h[0]


def _jlog6_blocks(p: np.ndarray, w: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The blocks A (= D) and B of Pinocchio's ``Jlog6 = [[A, B], [0, A]]``, each (3, 3, K).

    Args:
        p: Translations, (3, K) [m].
        w: Rotation vectors ``log3(R)``, (3, K) [rad].
        theta: Their angles as log3 returns them, (K,) [rad].
    """
    A = _jlog3(theta, w)
    small = theta < PREC3
    ts = np.where(small, 1.0, theta)
    t2, tinv = theta * theta, 1 / ts
    t2inv = tinv * tinv
    st, ct = np.sin(ts), np.cos(ts)
    inv_2_2ct = 1 / (2 * np.where(small, 1.0, 1 - ct))
    beta = np.where(small, 1 / 12 + t2 / 720, t2inv - st * tinv * inv_2_2ct)
    beta_dot = np.where(small, 1 / 360, -2 * t2inv * t2inv + (1 + st * tinv) * t2inv * inv_2_2ct)
    wTp = w[0] * p[0] + w[1] * p[1] + w[2] * p[2]
    v3 = (beta_dot * wTp) * w - (t2 * beta_dot + 2 * beta) * p
    C = v3[:, None] * w[None, :] + (beta * w)[:, None] * p[None, :]
    _add_diagonal_and_skew(C, wTp * beta, 0.5 * p)
    B = np.einsum("ijk,jlk->ilk", C, A)
    return A, B


def log6_jlog6(R: np.ndarray, p: np.ndarray, jacobian: bool = True) -> tuple[np.ndarray, ...]:
    """``pin.log6`` and ``pin.Jlog6`` of a stack of transforms.

    Args:
        R: Rotations, (K, 3, 3).
        p: Translations, (K, 3) [m].
        jacobian: Also return the Jacobians (else only the twists).

    Returns:
        Twists (v [m], w [rad]), (K, 6), and if ``jacobian`` Jlog6, (K, 6, 6).
    """
    Rc = np.ascontiguousarray(R.transpose(1, 2, 0))  # (3, 3, K); as np.moveaxis, faster
    pc = np.ascontiguousarray(p.T)
    w, theta = _log3(Rc)
    twist = _log6_from(Rc, pc, w, theta).T
    if not jacobian:
        return (twist,)
    A, B = _jlog6_blocks(pc, w, theta)
    J = np.zeros((len(p), 6, 6))
    At, Bt = A.transpose(2, 0, 1), B.transpose(2, 0, 1)
    J[:, :3, :3], J[:, :3, 3:], J[:, 3:, 3:] = At, Bt, At
    return twist, J


def act_inv(
    Ra: np.ndarray, pa: np.ndarray, Rb: np.ndarray, pb: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``a.actInv(b) = a^-1 b`` for stacks (K, 3, 3), (K, 3) (either side may be one pose)."""
    RaT = np.swapaxes(Ra, -1, -2)
    return RaT @ Rb, (RaT @ (pb - pa)[..., None])[..., 0]


def action_inverse(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``toActionMatrixInverse`` of a stack: [[R^T, -R^T [p]x], [0, R^T]], (K, 6, 6)."""
    RT = np.swapaxes(R, -1, -2)
    out = np.zeros((len(R), 6, 6))
    out[:, :3, :3] = out[:, 3:, 3:] = RT
    out[:, :3, 3:] = -RT @ skew(p)
    return out


def skew(w: np.ndarray) -> np.ndarray:
    """Cross-product matrices ``[w]x`` of vectors w, shape (..., 3) -> (..., 3, 3)."""
    S = np.zeros((*w.shape[:-1], 3, 3))
    S[..., 0, 1], S[..., 0, 2], S[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    S[..., 1, 0], S[..., 2, 0], S[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
    return S


def inverse(M: np.ndarray) -> np.ndarray:
    """Inverses of rigid transforms, shape (..., 3 or 4, 4) -> (..., 4, 4)."""
    out = np.zeros((*M.shape[:-2], 4, 4))
    Rt = np.swapaxes(M[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, M[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def compiled() -> ModuleType | None:
    """:mod:`pinocal.model.lie_numba`, or None when numba is not importable."""
    return compiled_module("pinocal.model.lie_numba")


def absolute_pose(
    T: np.ndarray,
    F: np.ndarray,
    Minv: np.ndarray,
    moving_inverted: bool,
    J: np.ndarray | None = None,
    Jx: np.ndarray | None = None,
    engine: str = "numba",
) -> tuple[np.ndarray, ...] | None:
    """Errors ``log6(M_k^-1 X_k)``, X = oMf^-1 F or F^-1 oMf, and their derivatives, compiled.

    Args:
        T: Measured-frame poses oMf, shape (K, 4, 4) [m].
        F: The fixed frame, shape (4, 4) [m].
        Minv: Inverses of the measurements M, shape (K, 4, 4) [m].
        moving_inverted: X = oMf^-1 F (target-in-camera) or F^-1 oMf (tool-in-tracker).
        J: LOCAL Jacobians of oMf, (K, 6, n), for the derivatives; None for the errors only.
        Jx: The fixed frame's local twist per unit of its correction xi, (6, 6) (with J).
        engine: :data:`pinocal.model.engine.ENGINES`; ``auto`` is compiled from
            :data:`~pinocal.model.engine.COMPILED_FROM` rows on.

    Returns:
        (e,) or (e, d e / dp, d e / dxi), shapes (K, 6), (K, 6, n), (K, 6, 6); None when the
        engine is not compiled, numba is not importable or a rotation is near pi (then use the
        numpy path).
    """
    kernels = compiled() if use_compiled(engine, len(T)) else None
    if kernels is None:
        return None
    T, Minv = np.ascontiguousarray(T, dtype=float), np.ascontiguousarray(Minv, dtype=float)
    F = np.ascontiguousarray(F, dtype=float).reshape(1, 4, 4)
    e = np.empty((len(T), 6))
    if J is None:
        near_pi = kernels.absolute_errors(T, F, Minv, moving_inverted, e)
        return None if near_pi else (e,)
    J = np.ascontiguousarray(J, dtype=float)
    dJ, dF = np.empty(J.shape), np.empty((len(T), 6, 6))
    Jx = np.ascontiguousarray(Jx, dtype=float)
    near_pi = kernels.absolute_linearise(T, F, Minv, J, Jx, moving_inverted, e, dJ, dF)
    return None if near_pi else (e, dJ, dF)


def relative_pose(
    T: np.ndarray,
    index: np.ndarray,
    M: np.ndarray,
    J: np.ndarray | None = None,
    engine: str = "numba",
) -> tuple[np.ndarray, ...] | None:
    """Errors ``log6(dT^-1 M)`` of pairs, dT = oMf_k^-1 oMf_l, and d e / dp, compiled.

    Args:
        T: Measured-frame poses oMf, shape (N, 4, 4) [m].
        index: The pairs (k, l), shape (P, 2) int.
        M: Measured relative motions of the pairs, shape (P, 4, 4) [m].
        J: LOCAL Jacobians of oMf, (N, 6, n), for the derivatives; None for the errors only.
        engine: As :func:`absolute_pose` (counting the pairs).

    Returns:
        (e,) or (e, d e / dp), shapes (P, 6), (P, 6, n); None when the engine is not compiled,
        numba is not importable or a rotation is near pi (then use the numpy path).
    """
    kernels = compiled() if use_compiled(engine, len(index)) else None
    if kernels is None:
        return None
    T, M = np.ascontiguousarray(T, dtype=float), np.ascontiguousarray(M, dtype=float)
    first = np.ascontiguousarray(index[:, 0], dtype=np.int64)
    second = np.ascontiguousarray(index[:, 1], dtype=np.int64)
    e = np.empty((len(index), 6))
    if J is None:
        near_pi = kernels.relative_errors(T, first, second, M, e)
        return None if near_pi else (e,)
    J = np.ascontiguousarray(J, dtype=float)
    D = np.empty((len(index), 6, J.shape[2]))
    near_pi = kernels.relative_linearise(T, first, second, M, J, e, D)
    return None if near_pi else (e, D)
