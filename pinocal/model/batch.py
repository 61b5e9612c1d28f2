"""Forward kinematics of many parameter vectors at many configurations, batched in numpy.

Pinocchio has no batched forward kinematics, so this module redoes it with stacked arrays:

1. joint placements of every parameter vector p, shape (P, njoints - 1, 4, 4), from the error model
   (:func:`placements_function`);
2. frame poses of every p at every configuration, shape (P, N, 3, 4), by chaining
   ``oMt = M_1 X_1(q_1) ... M_n X_n(q_n) C`` with ``numpy.matmul`` (:func:`camera_poses_batch`);
3. the SE(3) exponential and logarithm of stacks, :func:`exp6` and :func:`log6`, vectorised copies
   of ``pin.exp6`` / ``pin.log6`` (same branches, same Taylor terms).

The compiled engine, :mod:`pinocal.model.batch_numba` (same formulas, same branches), is what the
fit runs; this numpy code is the vectorised reference it is tested against, and the fallback when
numba is not importable. The batched PSO cost built on them lives with the fit,
:mod:`pinocal.fit.batch_cost`.

Rigid transforms are stored as arrays ``[R | t]`` of shape (..., 3, 4) (the constant last row is
dropped) or (..., 4, 4) where they multiply from the right. Joint motions are made cheap by
turning every joint axis into z: with a rotation Q_j whose third column is the axis u_j,
``X_j(q) = Q_j Z(q) Q_j^T`` (Z a rotation about, or translation along, z), and the Q's are folded
into the placements, ``M'_j = Q_{j-1}^T M_j Q_j``. For the axes x, y, z the Q's are signed
permutations, so nothing is rounded.
"""

from __future__ import annotations

import importlib
import logging
from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.model.chain import is_unbounded
from pinocal.model.error_models.base import ErrorModel
from pinocal.model.error_models.dh import DHErrorModel
from pinocal.model.error_models.generic import GenericErrorModel
from pinocal.model.error_models.levels import LevelErrorModel
from pinocal.model.lie import PREC3, _log3, _log6, compiled, skew
from pinocal.model.robot import Robot

logger = logging.getLogger(__name__)


#: Joint placements (P, njoints - 1, 4, 4) and camera placements (P, 4, 4).
Placements = tuple[np.ndarray, np.ndarray]


# --- SO(3) / SE(3) on stacks -------------------------------------------------------------------


def exp6(xis: npt.ArrayLike) -> np.ndarray:
    """Exponential of twists xi = (v [m], w [rad]), shape (..., 6) -> (..., 4, 4), as pin.exp6."""
    xis = np.asarray(xis, dtype=float)
    v, w = xis[..., :3], xis[..., 3:]
    t2 = np.sum(w * w, axis=-1)
    t = np.sqrt(t2)
    small = t < PREC3
    ts = np.where(small, 1.0, t)  # avoids 0/0 in the branch not taken
    st, ct = np.sin(ts), np.cos(ts)
    a_v = np.where(small, 1 - t2 / 6, st / ts)  # sin t / t
    a_wxv = np.where(small, 0.5 - t2 / 24, (1 - ct) / ts**2)  # (1 - cos t) / t^2
    a_w = np.where(small, 1 / 6 - t2 / 120, (1 - a_v) / ts**2)  # (t - sin t) / t^3
    diag = np.where(small, 1 - t2 / 2, ct)
    out = np.zeros((*xis.shape[:-1], 4, 4))
    out[..., :3, :3] = a_wxv[..., None, None] * w[..., :, None] * w[..., None, :] + skew(
        a_v[..., None] * w
    )
    out[..., [0, 1, 2], [0, 1, 2]] += diag[..., None]
    wv = np.sum(w * v, axis=-1)
    out[..., :3, 3] = (
        a_v[..., None] * v + (a_w * wv)[..., None] * w + a_wxv[..., None] * np.cross(w, v)
    )
    out[..., 3, 3] = 1.0
    return out


def log3(R: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Rotation vectors [rad] and angles of rotations R, shape (..., 3, 3) -> (..., 3), (...,).

    Follows ``pin.log3``: the antisymmetric part of the renormalised R scaled by
    theta / sin(theta), with a Taylor series below theta = eps^(1/3). Rotations within eps^(1/3)
    of pi (never met as residuals of a calibration) are handed to ``pin.log3`` one by one.
    """
    R = np.asarray(R, dtype=float)
    w, theta = _log3(np.moveaxis(R.reshape(-1, 3, 3), 0, -1))
    return w.T.reshape(*R.shape[:-2], 3), theta.reshape(R.shape[:-2])


def log6(M: npt.ArrayLike) -> np.ndarray:
    """Twists (v [m], w [rad]) of transforms M, shape (..., 3 or 4, 4) -> (..., 6), as pin.log6.

    The stack is transposed to one contiguous row per matrix entry, so that every step is a
    vectorised operation over all K transforms.
    """
    M = np.asarray(M, dtype=float)
    C = np.ascontiguousarray(np.moveaxis(M[..., :3, :].reshape(-1, 3, 4), 0, -1))  # (3, 4, K)
    return _log6(C[:, :3], C[:, 3]).T.reshape(*M.shape[:-2], 6)


# --- placements of many parameter vectors ------------------------------------------------------


def placements_batch(error_model: ErrorModel, ps: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Joint and camera placements for each row of ps (P, n), as ``error_model.placements``.

    Returns:
        Joint placements 1..njoints-1 in their parents, shape (P, njoints - 1, 4, 4), and camera
        placements in their parent joint, shape (P, 4, 4) [m].
    """
    return placements_function(error_model)(np.atleast_2d(np.asarray(ps, dtype=float)))


def placements_function(error_model: ErrorModel) -> Callable[[np.ndarray], Placements]:
    """A vectorised ``ps (P, n) -> (joints, camera)`` for the error model (see placements_batch).

    The two models of pinocal have closed forms; any other model falls back on its own
    ``placements``, one particle at a time.
    """
    if isinstance(error_model, DHErrorModel):
        layout = _dh_layout(error_model)
        return lambda ps: _dh_placements(layout, ps)
    if isinstance(error_model, GenericErrorModel):
        joints, camera = error_model.placements(error_model.zeros())
        nominal = np.array([M.homogeneous for M in [*joints, camera]])
        return lambda ps: _generic_placements(nominal, ps)
    return lambda ps: _placements_loop(error_model, ps)


def _placements_loop(error_model: ErrorModel, ps: np.ndarray) -> Placements:
    out = [error_model.placements(p) for p in ps]
    joints = np.array([[M.homogeneous for M in joints] for joints, _ in out])
    return joints, np.array([camera.homogeneous for _, camera in out])


def _generic_placements(nominal: np.ndarray, ps: np.ndarray) -> Placements:
    """``M_j exp6(delta_j)`` for every placement (the joints', then the camera mount's)."""
    poses = nominal @ exp6(ps.reshape(len(ps), -1, 6))
    return poses[:, :-1], poses[:, -1]


@dataclass(frozen=True)
class _DHLayout:
    """Where each D-H parameter of the vector p goes.

    Placement j = 1..n+1 (joints, then the camera) is ``Tz(d) Tx(a) Rx(alpha) Ry(beta) Rz(theta)``
    with (d, a, alpha, beta) of link j-1 (zero for j = 1) and theta of link j (zero for the camera).

    Attributes:
        nominal: Nominal values, shape (5, n + 1), rows d, a, alpha, beta, theta.
        rows, slots, columns: p[:, columns] adds to nominal[rows, slots].
    """

    nominal: np.ndarray
    rows: np.ndarray
    slots: np.ndarray
    columns: np.ndarray


_DH_KINDS = ("d", "a", "alpha", "beta", "theta")


def _dh_layout(model: DHErrorModel) -> _DHLayout:
    table, n = model.table, model.table.n
    nominal = np.zeros((5, n + 1))
    for row, kind in enumerate(_DH_KINDS):
        if kind == "theta":
            nominal[row, :n] = table.theta0
        else:
            nominal[row, 1:] = table.column(kind)
    rows, slots, columns = [], [], []
    for column, name in enumerate(model.names):
        kind = name.rstrip("0123456789")
        link = int(name[len(kind) :])
        rows.append(_DH_KINDS.index(kind))
        slots.append(link - 1 if kind == "theta" else link)
        columns.append(column)
    return _DHLayout(nominal, np.array(rows), np.array(slots), np.array(columns))


def _dh_placements(layout: _DHLayout, ps: np.ndarray) -> Placements:
    """Closed form of ``Tz(d) Tx(a) Rx(alpha) Ry(beta) Rz(theta)`` for every placement."""
    values = np.broadcast_to(layout.nominal, (len(ps), *layout.nominal.shape)).copy()
    values[:, layout.rows, layout.slots] += ps[:, layout.columns]  # each slot at most once
    d, a, alpha, beta, theta = np.moveaxis(values, 1, 0)  # each (P, n + 1)
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    ct, st = np.cos(theta), np.sin(theta)
    # Columns of Rx(alpha) Ry(beta); Rz(theta) then mixes the first two.
    c0 = np.stack([cb, sa * sb, -ca * sb], axis=-1)
    c1 = np.stack([np.zeros_like(ca), ca, sa], axis=-1)
    c2 = np.stack([sb, -sa * cb, ca * cb], axis=-1)
    out = np.zeros((*d.shape, 4, 4))
    out[..., :3, 0] = ct[..., None] * c0 + st[..., None] * c1
    out[..., :3, 1] = ct[..., None] * c1 - st[..., None] * c0
    out[..., :3, 2] = c2
    out[..., 0, 3], out[..., 2, 3], out[..., 3, 3] = a, d, 1.0
    return out[:, :-1], out[:, -1]


# --- forward kinematics of many placements at many configurations ------------------------------


def _align_z(u: np.ndarray) -> np.ndarray:
    """A rotation Q with Q e_z = u (exactly a signed permutation when u is +-e_x, e_y or e_z)."""
    u = u / np.linalg.norm(u)
    a = np.array([1.0, 0, 0]) if abs(u[0]) < 0.9 else np.array([0.0, 1, 0])
    x = a - (a @ u) * u
    x /= np.linalg.norm(x)
    Q = np.eye(4)
    Q[:3, :3] = np.column_stack([x, np.cross(u, x), u])
    return Q


@dataclass(frozen=True)
class Chain:
    """The joints from the base to the camera, each turned into a motion along or about z.

    Attributes:
        joints: Joint ids of the chain, base first.
        q_index: Column of each joint in q (of its cos for a continuous joint, sin is the next).
        revolute: Whether each joint turns (else it slides).
        Q: Alignment rotation of each joint's axis, shape (len(joints), 4, 4).
        unbounded: Whether each joint is continuous, q = (cos, sin).
    """

    joints: tuple[int, ...]
    q_index: tuple[int, ...]
    revolute: tuple[bool, ...]
    Q: np.ndarray
    unbounded: tuple[bool, ...]

    @property
    def aligned(self) -> bool:
        """Whether every joint axis already is +z (then the Q's are identities and skipped)."""
        return bool(np.all(self.Q == np.eye(4)))

    @classmethod
    def of(cls, robot: Robot) -> Chain:
        """Read the chain and the joint axes from the robot's Pinocchio model."""
        model = robot.model
        parent = model.frames[robot.camera_frame_id].parentJoint
        joints = tuple(int(j) for j in model.supports[parent][1:])
        revolute, Q = [], []
        for j in joints:
            jmodel = model.joints[j]
            name = jmodel.shortname()
            if jmodel.nv != 1 or not name.startswith(("JointModelR", "JointModelP")):
                raise InvalidInput(f"joint {model.names[j]!r} is {name}; batch needs 1-DoF joints")
            jdata = jmodel.createData()
            jmodel.calc(jdata, pin.neutral(model))
            S = np.asarray(jdata.S).ravel()  # motion subspace (linear, angular)
            revolute.append(name.startswith("JointModelR"))
            Q.append(_align_z(S[3:] if revolute[-1] else S[:3]))
        q_index = tuple(int(model.joints[j].idx_q) for j in joints)
        unbounded = tuple(is_unbounded(model.joints[j]) for j in joints)
        return cls(joints, q_index, tuple(revolute), np.array(Q), unbounded)


@dataclass(frozen=True)
class Motions:
    """The joint motions of N configurations, computed once (they do not depend on x).

    Attributes:
        n: Number of configurations N.
        values: Per chain joint, ``cos q - i sin q`` of a revolute joint (complex; a continuous
            joint's q already is (cos, sin), used as is, as Pinocchio does) or q of a prismatic
            one, each repeated to shape (3 N,): one value per row of the stack of
            :func:`camera_poses_batch`.
    """

    n: int
    values: tuple[np.ndarray, ...]

    @classmethod
    def of(cls, chain: Chain, qs: npt.ArrayLike) -> Motions:
        """Motions of the configurations qs, shape (N, nq) [rad or m]."""
        qs = np.asarray(qs, dtype=float)
        values = []
        kinds = zip(chain.q_index, chain.revolute, chain.unbounded, strict=True)
        for column, revolute, unbounded in kinds:
            q = np.repeat(qs[:, column], 3)
            if unbounded:
                values.append(q - 1j * np.repeat(qs[:, column + 1], 3))
            else:
                values.append(np.cos(q) - 1j * np.sin(q) if revolute else q)
        return cls(len(qs), tuple(values))


def camera_poses_batch(
    chain: Chain, joints: np.ndarray, camera: np.ndarray, qs: npt.ArrayLike | Motions
) -> np.ndarray:
    """Camera poses oMt of every particle at every configuration.

    Args:
        chain: The robot's kinematic chain.
        joints: Joint placements, shape (P, njoints - 1, 4, 4) [m].
        camera: Camera placements in the last joint, shape (P, 4, 4) [m].
        qs: Configurations, shape (N, nq) [rad or m], or their precomputed :class:`Motions`.

    Returns:
        Poses ``[R | t]``, shape (P, N, 3, 4) [m].
    """
    motions = qs if isinstance(qs, Motions) else Motions.of(chain, qs)
    P, N = len(joints), motions.n
    placed, camera = aligned_placements(chain, joints, camera)
    # The stack T holds the rows of every pose: T[p, 3 k + i] is row i of oMt(p, k), so that
    # right-multiplying all poses of particle p by a 4x4 placement is one (3N x 4)(4 x 4) product.
    T = np.repeat(placed[:, 0, :3], N, axis=0).reshape(P, 3 * N, 4)
    for i, values in enumerate(motions.values):
        if i > 0:
            T = T @ placed[:, i]
        _move_along_z(T, values)
    return (T @ camera).reshape(P, N, 3, 4)


def aligned_placements(
    chain: Chain, joints: np.ndarray, camera: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The chain's placements with the axis rotations folded in, ``M'_j = Q_{j-1}^T M_j Q_j``.

    Args:
        chain: The robot's kinematic chain.
        joints: Joint placements, shape (P, njoints - 1, 4, 4) [m].
        camera: Camera placements in the last joint, shape (P, 4, 4) [m].

    Returns:
        Placements of the chain's joints, shape (P, len(chain.joints), 4, 4) (a new array), and
        of the camera, shape (P, 4, 4) [m].
    """
    placed = joints[:, [j - 1 for j in chain.joints]]
    if not chain.aligned:
        Qt = np.swapaxes(chain.Q, -1, -2)
        placed = placed @ chain.Q  # right factor Q_j
        placed[:, 1:] = Qt[:-1] @ placed[:, 1:]  # left factor Q_{j-1}^T
        camera = Qt[-1] @ camera
    return placed, camera


def _move_along_z(T: np.ndarray, values: np.ndarray) -> None:
    """T <- T Rz(q) or T Tz(q) in place, on the row stack T (P, 3 N, 4) (C-contiguous).

    About z, the first two columns turn: ``(c0 + i c1) <- (c0 + i c1)(cos q - i sin q)``,
    which is one complex product on the columns viewed as complex numbers.
    """
    if np.iscomplexobj(values):
        T.view(np.complex128)[..., 0] *= values
    else:
        T[..., 3] += values * T[..., 2]


# --- the compiled placements --------------------------------------------------------------------


def numba_kernels() -> ModuleType | None:
    """:mod:`pinocal.model.batch_numba`, or None when numba is not importable (logged at debug
    level)."""
    try:
        return importlib.import_module("pinocal.model.batch_numba")
    except ImportError as exc:
        logger.debug("numba not importable (%s): the batched cost runs in numpy", exc)
        return None


def compiled_placements(error_model: ErrorModel) -> Callable[[np.ndarray], np.ndarray]:
    """``ps (P, size) -> (P, njoints, 3 or 4, 4)``: joint placements then the camera's [m],
    by the numba kernels (see :func:`_compiled_placements`).

    Raises:
        InvalidInput: numba is not importable.
    """
    kernels = numba_kernels()
    if kernels is None:
        raise InvalidInput("numba is not importable")
    return _compiled_placements(kernels, error_model)


def compiled_placement_jacobian(
    error_model: ErrorModel,
) -> Callable[[np.ndarray], np.ndarray] | None:
    """``p -> error_model.placement_jacobian(p)`` by the numba kernels (equal to ~1e-16), for the
    generic model and the levels built on it; None for any other model (it keeps its own).

    Raises:
        InvalidInput: numba is not importable.
    """
    kernels = compiled()  # pinocal.model.lie_numba: Jexp6 beside the other SE(3) Jacobians
    if kernels is None:
        raise InvalidInput("numba is not importable")
    if isinstance(error_model, LevelErrorModel):
        T = np.ascontiguousarray(error_model.T)
        size = error_model.generic.size

        def level(p: np.ndarray) -> np.ndarray:
            G = np.empty((size, size))
            kernels.jexp6_blocks((T @ p).reshape(-1, 6), G)
            return G @ T

        return level
    if isinstance(error_model, GenericErrorModel):
        n = error_model.size

        def generic(p: np.ndarray) -> np.ndarray:
            G = np.empty((n, n))
            kernels.jexp6_blocks(np.ascontiguousarray(p, dtype=float).reshape(-1, 6), G)
            return G

        return generic
    return None


def _compiled_placements(
    kernels: ModuleType, error_model: ErrorModel
) -> Callable[[np.ndarray], np.ndarray]:
    """``ps (P, size) -> (P, njoints, 3 or 4, 4)``: joint placements then the camera's [m].

    The D-H and generic models have kernels, and a level model is the generic one through its
    fixed map; any other goes through :func:`placements_function`.
    """
    if isinstance(error_model, LevelErrorModel):
        generic = _compiled_placements(kernels, error_model.generic)
        Tt = np.ascontiguousarray(error_model.T.T)
        return lambda ps: generic(ps @ Tt)
    if isinstance(error_model, DHErrorModel):
        layout = _dh_layout(error_model)
        nominal = np.ascontiguousarray(layout.nominal)

        def dh(ps: np.ndarray) -> np.ndarray:
            out = np.empty((len(ps), nominal.shape[1], 3, 4))
            kernels.dh_placements(nominal, layout.rows, layout.slots, layout.columns, ps, out)
            return out

        return dh
    if isinstance(error_model, GenericErrorModel):
        joints, camera = error_model.placements(error_model.zeros())
        poses = np.array([M.homogeneous for M in [*joints, camera]])

        def generic(ps: np.ndarray) -> np.ndarray:
            out = np.empty((len(ps), len(poses), 3, 4))
            kernels.exp6_placements(poses, ps.reshape(len(ps), len(poses), 6), out)
            return out

        return generic
    numpy_placements = placements_function(error_model)

    def other(ps: np.ndarray) -> np.ndarray:
        joints, camera = numpy_placements(ps)
        return np.ascontiguousarray(np.concatenate([joints, camera[:, None]], axis=1))

    return other
