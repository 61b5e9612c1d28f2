"""Camera poses and their Jacobians with respect to the parameter errors.

The Jacobian of the camera pose oMt(q, p) in its own (LOCAL) frame is

    J(q) = R(q) · G_joints(p) + G_camera(p),

with R Pinocchio's frame kinematic regressor (derivative w.r.t. ``M_j <- M_j exp6(delta_j)``) and G
the error model's placement Jacobian. The camera mount rows enter directly because
``oMt = oMi(q) · iMt``. A compliant model (:mod:`pinocal.model.error_models.compliance`) is
evaluated at the deflected configurations, with its compliance columns added.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import overload

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.model import batch
from pinocal.model.batch import Chain
from pinocal.model.engine import check_engine, use_compiled
from pinocal.model.error_models.base import ErrorModel
from pinocal.model.error_models.compliance import CompliantErrorModel
from pinocal.model.two_chains import relative_placements, relative_regressors


class Kinematics:
    """Evaluates camera poses for parameter vectors of one error model.

    It owns a private copy of the nominal model and rewrites its placements on every call, so the
    result depends only on the arguments, the caller's model is never touched, and no model is
    rebuilt per evaluation.

    Two engines compute the same poses and Jacobians (equal to ~1e-15, tested; which one runs:
    :mod:`pinocal.model.engine`):

    - ``numba``, for a chain of 1-DoF joints when numba is importable: one compiled call for all
      N configurations (:mod:`pinocal.model.kinematics_numba`), the placements of p from the
      error model's compiled closed form;
    - ``pinocchio``: per configuration, Python calls Pinocchio and copies out what it returned,
      and nothing else: with the regressor, ``forwardKinematics`` and
      ``computeFrameKinematicRegressor`` (which places the frame itself), the pose then read off
      the regressor's first block for all N at once (:func:`pose_from_regressor`); poses alone
      with ``forwardKinematics`` and ``updateFramePlacement``. It is the reference the compiled
      engine is tested against, and any other joint (spherical, planar, free-flyer) takes it.

    Args:
        error_model: The error model whose parameters p the poses depend on.
        engine: ``auto`` (numba from :data:`pinocal.model.engine.COMPILED_FROM` configurations
            on, when it applies), ``numba`` (an error if it does not apply) or ``pinocchio``.
            A compliant model always takes ``pinocchio`` (``numba`` is an error), and so does a
            two-chain robot, whose measured pose is the camera's in the target frame
            (:mod:`pinocal.model.two_chains`); with compliance, both branches deflect.
    """

    def __init__(self, error_model: ErrorModel, engine: str = "auto"):
        self.error_model = error_model
        self.engine = check_engine(engine)
        self.compliant = error_model if isinstance(error_model, CompliantErrorModel) else None
        if self.compliant is not None:
            if engine == "numba":
                raise InvalidInput("the numba kinematics engine does not support compliance")
            self.engine = engine = "pinocchio"
        self.model = error_model.robot.model.copy()
        self.data = self.model.createData()
        self.frame_id = error_model.robot.camera_frame_id
        self.target_id = error_model.robot.target_frame_id  # None: the target is in the world
        if self.target_id is not None:
            if engine == "numba":
                raise InvalidInput(
                    "a target on the robot (two chains) is evaluated by the pinocchio engine"
                )
            self.engine = engine = "pinocchio"
        root = self.model.frames[self.frame_id].parentJoint
        while root > 0 and self.model.parents[root] > 0:
            root = self.model.parents[root]
        self._root = int(root)  # the first joint of the frame's chain (its parent is the world)
        # The numba engine's arrangement: built on first use (numba takes time to start), at
        # once for engine="numba" (so that it fails here if it does not apply); False if not.
        self._compiled: CompiledChain | bool | None = None
        if engine == "numba":
            self._compiled = _compile(self)
        if self.target_id is not None:
            self._compiled = False  # the serial-chain engine does not apply to a tree

    def poses(self, p: npt.ArrayLike, qs: npt.ArrayLike) -> PoseStack:
        """Camera poses oMt [m] at configurations qs (N, nq) for parameter errors p."""
        qs = np.asarray(qs, dtype=float)
        if self.compliant is not None:
            qs = self.compliant.deflect(p, qs)
        compiled = self._compiled_for(len(qs))
        if compiled is not None:
            return PoseStack(compiled.poses(np.asarray(p, dtype=float), qs))
        self.error_model.write(self.model, p)
        return PoseStack(self._placements(qs))

    def poses_and_jacobians(
        self, p: npt.ArrayLike, qs: npt.ArrayLike, columns: Sequence[int] | None = None
    ) -> tuple[PoseStack, np.ndarray]:
        """Camera poses and their LOCAL Jacobians d oMt / dp, shape (N, 6, n).

        Args:
            p: Parameter errors, shape (n_params,).
            qs: Configurations, shape (N, nq).
            columns: Only these parameters' columns (n = len(columns)); None for all.
        """
        qs = readings = np.asarray(qs, dtype=float)
        if self.compliant is not None:
            qs = self.compliant.deflect(p, qs)
        compiled = self._compiled_for(len(qs))
        if compiled is not None:
            p = np.asarray(p, dtype=float)
            G = compiled.placement_jacobian(p)
            return compiled.poses_and_jacobians(p, qs, G, columns)
        G = self.error_model.placement_jacobian(p)
        if columns is not None:
            G = G[:, list(columns)]  # before the product: it then costs n / n_params
        self.error_model.write(self.model, p)
        G_joints, G_camera = G[:-6], G[-6:]
        if self.target_id is not None:  # two chains: lMc and its regressor
            found, regressors = relative_regressors(
                self.model, self.data, self.frame_id, self.target_id, qs
            )
            poses = PoseStack(found)
        else:
            regressors = self._regressors(qs)
            M = self.model.jointPlacements[self._root].homogeneous  # a copy (as an array)
            block = regressors[:, :, 6 * self._root - 6 :][:, :, :6]
            poses = PoseStack(pose_from_regressor(block, M))
        J = (regressors.reshape(-1, G_joints.shape[0]) @ G_joints).reshape(len(qs), 6, -1)
        J += G_camera  # one GEMM for all N, the mount added in place
        if self.compliant is not None:
            self.compliant.fill_compliance_columns(
                J, self.model, self.frame_id, readings, qs, columns, self.target_id
            )
        return poses, J

    def _compiled_for(self, n: int) -> CompiledChain | None:
        """The numba engine if it evaluates n configurations, else None."""
        if not use_compiled(self.engine, n) or self._compiled is False:
            return None
        if self._compiled is None:
            self._compiled = _compile(self) or False
        return self._compiled if isinstance(self._compiled, CompiledChain) else None

    def _regressors(self, qs: np.ndarray) -> np.ndarray:
        """LOCAL frame kinematic regressors at each configuration, (N, 6, 6 (njoints - 1))."""
        model, data, fid = self.model, self.data, self.frame_id
        fk, regress, local = pin.forwardKinematics, pin.computeFrameKinematicRegressor, pin.LOCAL
        out = np.empty((len(qs), 6, 6 * (model.njoints - 1)))
        for k, q in enumerate(qs):
            fk(model, data, q)
            out[k] = regress(model, data, fid, local)
        return out

    def _placements(self, qs: np.ndarray) -> np.ndarray:
        """oMt (lMc for two chains) at each configuration by Pinocchio, (N, 4, 4) [m]."""
        model, data, fid = self.model, self.data, self.frame_id
        if self.target_id is not None:  # two chains: the camera's pose in the target frame
            return relative_placements(model, data, fid, self.target_id, qs)
        fk, place = pin.forwardKinematics, pin.updateFramePlacement
        out = np.empty((len(qs), 4, 4))
        for k, q in enumerate(qs):
            fk(model, data, q)
            out[k] = place(model, data, fid).homogeneous
        return out


class CompiledChain:
    """The ``numba`` engine of :class:`Kinematics`: what its kernels need, arranged once.

    Attributes:
        kernels: The :mod:`pinocal.model.kinematics_numba` module.
        placements: ``ps (1, n) -> (1, njoints, 3 or 4, 4)``: the joint placements of p, then the
            frame's (:func:`pinocal.model.batch.compiled_placements`).
        placement_jacobian: ``p -> G``, the error model's placement Jacobian (compiled for the
            generic model and its levels, :func:`pinocal.model.batch.compiled_placement_jacobian`).
        chain: Row in those placements of each chain joint (joint id - 1), base first.
        axes: Each chain joint's unit axis in its own frame, shape (n, 3).
        rows: Rows of the placement Jacobian G for the chain's joints (6 per joint), then the
            frame's.
    """

    def __init__(self, kinematics: Kinematics, chain: Chain) -> None:
        from pinocal.model import kinematics_numba  # here: it imports numba (slow to start)

        self.kernels = kinematics_numba
        self.placements = batch.compiled_placements(kinematics.error_model)
        jacobian = batch.compiled_placement_jacobian(kinematics.error_model)
        self.placement_jacobian = jacobian or kinematics.error_model.placement_jacobian
        self.chain = np.array([j - 1 for j in chain.joints], dtype=np.int64)
        self.axes = np.ascontiguousarray(chain.Q[:, :3, 2])
        njoints = kinematics.error_model.robot.model.njoints
        rows = np.append(self.chain, njoints - 1)  # the frame's placement rows come last in G
        self.rows = (6 * rows[:, None] + np.arange(6)).ravel()
        self._of = chain
        self._table: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._index: tuple[Sequence[int] | None, np.ndarray] | None = None

    def motion(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The kernels' joint motions of qs and revolute flags, kept for the last qs (compared
        by value with a copy: a caller may change its array in place between calls)."""
        last = self._table
        if last is None or not np.array_equal(last[0], qs):
            from pinocal.model.batch_numba import motion_table

            of = self._of
            table, revolute = motion_table(qs, of.q_index, of.revolute, of.unbounded)
            last = self._table = (qs.copy(), table, revolute)
        return last[1], last[2]

    def _columns(self, columns: Sequence[int] | None, n: int) -> np.ndarray:
        """``columns`` as an index array (all n if None), kept for the last columns."""
        key = None if columns is None else tuple(columns)  # a copy: lists change in place
        if self._index is None or self._index[0] != key:
            chosen = np.arange(n) if key is None else np.asarray(key, dtype=np.int64)
            self._index = (key, chosen)
        return self._index[1]

    def poses(self, p: np.ndarray, qs: np.ndarray) -> np.ndarray:
        """oMf at configurations qs for parameter errors p, shape (N, 4, 4) [m]."""
        table, revolute = self.motion(qs)
        out = np.empty((len(qs), 4, 4))
        placed = self.placements(p[None])[0]
        self.kernels.chain_poses(placed, self.chain, self.axes, revolute, table, out)
        return out

    def poses_and_jacobians(
        self, p: np.ndarray, qs: np.ndarray, G: np.ndarray, columns: Sequence[int] | None
    ) -> tuple[PoseStack, np.ndarray]:
        """oMf and its LOCAL Jacobian (the regressor times G) for placement Jacobian G, in the
        parameters ``columns`` (None: all)."""
        table, revolute = self.motion(qs)
        chosen = self._columns(columns, G.shape[1])
        N = len(qs)
        poses, J = np.empty((N, 4, 4)), np.empty((N, 6, len(chosen)))
        placed = self.placements(p[None])[0]
        G = np.ascontiguousarray(G, dtype=float)
        self.kernels.chain_jacobians(
            placed, self.chain, self.axes, revolute, table, G, self.rows, chosen, poses, J
        )
        return PoseStack(poses), J


def _compile(kinematics: Kinematics) -> CompiledChain | None:
    """The numba engine for the kinematics, or None when it does not apply (``auto`` only).

    Raises:
        InvalidInput: ``engine="numba"`` and numba is not importable or the chain has a joint
            that is not 1-DoF.
    """
    try:
        if batch.numba_kernels() is None:
            raise InvalidInput("numba is not importable")
        return CompiledChain(kinematics, batch.Chain.of(kinematics.error_model.robot))
    except InvalidInput as exc:
        if kinematics.engine == "numba":
            raise InvalidInput(f"the numba kinematics engine does not apply: {exc}") from exc
        return None


def pose_from_regressor(block: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Frame poses oMt from the LOCAL regressor block of the chain's first joint, (N, 4, 4).

    That block is the action matrix of ``Z = oMt^-1 · M`` (M the joint's placement in the world,
    its parent being the universe), ``[[R, [p]x R], [0, R]]``; so ``oMt = M Z^-1``.

    Args:
        block: The block, shape (N, 6, 6).
        M: The first joint's placement, (4, 4) [m].
    """
    R = block[:, :3, :3]
    S = block[:, :3, 3:] @ np.swapaxes(R, -1, -2)  # [p]x
    p = 0.5 * np.stack(
        [S[:, 2, 1] - S[:, 1, 2], S[:, 0, 2] - S[:, 2, 0], S[:, 1, 0] - S[:, 0, 1]], -1
    )
    out = np.zeros((len(block), 4, 4))
    out[:, :3, :3] = M[:3, :3] @ np.swapaxes(R, -1, -2)
    out[:, :3, 3] = M[:3, 3] - (out[:, :3, :3] @ p[..., None])[..., 0]
    out[:, 3, 3] = 1.0
    return out


class PoseStack(Sequence[pin.SE3]):
    """Poses of the measured frame at N configurations, stored as one array.

    Observation kinds read the stacked arrays (:meth:`rotations`, :meth:`translations`);
    indexing gives a new ``pin.SE3`` (a copy: writing to it never changes the stack).

    Attributes:
        homogeneous: The poses as homogeneous matrices, shape (N, 4, 4) [m].
    """

    def __init__(self, homogeneous: np.ndarray):
        self.homogeneous = homogeneous

    @classmethod
    def of(cls, poses: Sequence[pin.SE3]) -> PoseStack:
        """``poses`` as a stack (itself if it already is one)."""
        if isinstance(poses, PoseStack):
            return poses
        return cls(np.array([T.homogeneous for T in poses]).reshape(-1, 4, 4))

    @property
    def rotations(self) -> np.ndarray:
        """Rotations, shape (N, 3, 3) (a view)."""
        return self.homogeneous[:, :3, :3]

    @property
    def translations(self) -> np.ndarray:
        """Translations, shape (N, 3) [m] (a view)."""
        return self.homogeneous[:, :3, 3]

    def __len__(self) -> int:
        return len(self.homogeneous)

    @overload
    def __getitem__(self, k: int) -> pin.SE3: ...

    @overload
    def __getitem__(self, k: slice) -> PoseStack: ...

    def __getitem__(self, k: int | slice) -> pin.SE3 | PoseStack:
        if isinstance(k, slice):
            return PoseStack(self.homogeneous[k])
        return pin.SE3(self.homogeneous[k])

    def __iter__(self) -> Iterator[pin.SE3]:
        return (pin.SE3(H) for H in self.homogeneous)
