"""Camera poses and their Jacobians with respect to the parameter errors.

The Jacobian of the camera pose oMt(q, p) in its own (LOCAL) frame is

    J(q) = R(q) · G_joints(p) + G_camera(p),

with R Pinocchio's frame kinematic regressor (derivative w.r.t. ``M_j <- M_j exp6(delta_j)``) and G
the error model's placement Jacobian. The camera mount rows enter directly because
``oMt = oMi(q) · iMt``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, Any, overload

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.model.error_models.base import ErrorModel

if TYPE_CHECKING:
    from pinocal.model.batch import Chain, Motions


class Kinematics:
    """Evaluates camera poses for parameter vectors of one error model.

    It owns a private copy of the nominal model and rewrites its placements on every call, so the
    result depends only on the arguments, the caller's model is never touched, and no model is
    rebuilt per evaluation.

    Per configuration, Python calls Pinocchio and copies out what it returned, and nothing else:
    with the regressor, ``forwardKinematics`` and ``computeFrameKinematicRegressor`` (which places
    the frame itself), the pose then read off the regressor's first block for all N at once
    (:func:`pose_from_regressor`). Poses alone, for :data:`BATCH_FROM` configurations or more of
    a chain of 1-DoF joints, come from the vectorised chain product of :mod:`pinocal.model.batch`
    (equal to Pinocchio's to ~1e-15, several times faster there; slower for a few).
    """

    def __init__(self, error_model: ErrorModel):
        self.error_model = error_model
        self.model = error_model.robot.model.copy()
        self.data = self.model.createData()
        self.frame_id = error_model.robot.camera_frame_id
        root = self.model.frames[self.frame_id].parentJoint
        while root > 0 and self.model.parents[root] > 0:
            root = self.model.parents[root]
        self._root = int(root)  # the first joint of the frame's chain (its parent is the world)
        # The chain and placement function on first batched use; False if the chain has none.
        self._chain: tuple[Chain, Callable[[np.ndarray], Any]] | bool | None = None
        self._motions: tuple[np.ndarray, Motions] | None = None  # last qs and its joint motions

    def poses(self, p: npt.ArrayLike, qs: npt.ArrayLike) -> PoseStack:
        """Camera poses oMt [m] at configurations qs (N, nq) for parameter errors p."""
        qs = np.asarray(qs, dtype=float)
        found = self._batch_chain() if len(qs) >= BATCH_FROM else None
        if found is not None:
            return PoseStack(self._batched_poses(found, np.asarray(p, dtype=float), qs))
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
        self.error_model.write(self.model, p)
        G = self.error_model.placement_jacobian(p)
        if columns is not None:
            G = G[:, list(columns)]  # before the product: it then costs n / n_params
        G_joints, G_camera = G[:-6], G[-6:]
        qs = np.asarray(qs, dtype=float)
        regressors = self._regressors(qs)
        M = self.model.jointPlacements[self._root].homogeneous  # a copy (as an array)
        poses = PoseStack(pose_from_regressor(regressors[:, :, 6 * self._root - 6 :][:, :, :6], M))
        J = (regressors.reshape(-1, G_joints.shape[0]) @ G_joints).reshape(len(qs), 6, -1)
        J += G_camera  # one GEMM for all N, the mount added in place
        return poses, J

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
        """oMt at each configuration by Pinocchio, (N, 4, 4) [m]."""
        model, data, fid = self.model, self.data, self.frame_id
        fk, place = pin.forwardKinematics, pin.updateFramePlacement
        out = np.empty((len(qs), 4, 4))
        for k, q in enumerate(qs):
            fk(model, data, q)
            out[k] = place(model, data, fid).homogeneous
        return out

    def _batch_chain(self) -> tuple[Chain, Callable[[np.ndarray], Any]] | None:
        if self._chain is None:
            from pinocal.exceptions import InvalidInput
            from pinocal.model import batch  # here: batch imports the observation kinds

            try:
                chain = batch.Chain.of(self.error_model.robot)
                self._chain = (chain, batch.placements_function(self.error_model))
            except InvalidInput:
                self._chain = False
        return self._chain if isinstance(self._chain, tuple) else None

    def _batched_poses(
        self, found: tuple[Chain, Callable[[np.ndarray], Any]], p: np.ndarray, qs: np.ndarray
    ) -> np.ndarray:
        from pinocal.model.batch import Motions, camera_poses_batch

        chain, placements = found
        if self._motions is None or not np.array_equal(self._motions[0], qs):
            self._motions = (qs.copy(), Motions.of(chain, qs))  # a fit asks for the same qs
        joints, camera = placements(p[None])
        out = np.zeros((len(qs), 4, 4))
        out[:, :3] = camera_poses_batch(chain, joints, camera, self._motions[1])[0]
        out[:, 3, 3] = 1.0
        return out


#: From this many configurations on, :meth:`Kinematics.poses` uses the batched chain product.
BATCH_FROM = 128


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
