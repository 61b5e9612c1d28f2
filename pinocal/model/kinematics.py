"""Camera poses and their Jacobians with respect to the parameter errors.

The Jacobian of the camera pose oMt(q, p) in its own (LOCAL) frame is

    J(q) = R(q) · G_joints(p) + G_camera(p),

with R Pinocchio's frame kinematic regressor (derivative w.r.t. ``M_j <- M_j exp6(delta_j)``) and G
the error model's placement Jacobian. The camera mount rows enter directly because
``oMt = oMi(q) · iMt``.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import overload

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.model.error_models.base import ErrorModel


class Kinematics:
    """Evaluates camera poses for parameter vectors of one error model.

    It owns a private copy of the nominal model and rewrites its placements on every call, so the
    result depends only on the arguments, the caller's model is never touched, and no model is
    rebuilt per evaluation.
    """

    def __init__(self, error_model: ErrorModel):
        self.error_model = error_model
        self.model = error_model.robot.model.copy()
        self.data = self.model.createData()
        self.frame_id = error_model.robot.camera_frame_id

    def poses(self, p: npt.ArrayLike, qs: npt.ArrayLike) -> PoseStack:
        """Camera poses oMt [m] at configurations qs (N, nq) for parameter errors p."""
        self.error_model.write(self.model, p)
        return PoseStack(self._placements(np.asarray(qs, dtype=float), None))

    def poses_and_jacobians(
        self, p: npt.ArrayLike, qs: npt.ArrayLike
    ) -> tuple[PoseStack, np.ndarray]:
        """Camera poses and their LOCAL Jacobians d oMt / dp, shape (N, 6, n)."""
        self.error_model.write(self.model, p)
        G = self.error_model.placement_jacobian(p)
        G_joints, G_camera = G[:-6], G[-6:]
        qs = np.asarray(qs, dtype=float)
        regressors = np.empty((len(qs), 6, G_joints.shape[0]))
        poses = PoseStack(self._placements(qs, regressors))
        return poses, regressors @ G_joints + G_camera  # one stacked product for all N

    def _placements(self, qs: np.ndarray, regressors: np.ndarray | None) -> np.ndarray:
        """oMt at each configuration, (N, 4, 4), and the LOCAL regressors into ``regressors``.

        The loop does only the Pinocchio calls and two copies into preallocated arrays: it is
        the floor of every residual and Jacobian evaluation.
        """
        model, data, fid = self.model, self.data, self.frame_id
        fk, place, regress, local = (
            pin.forwardKinematics,
            pin.updateFramePlacement,
            pin.computeFrameKinematicRegressor,
            pin.LOCAL,
        )
        out = np.empty((len(qs), 4, 4))
        for k in range(len(qs)):
            fk(model, data, qs[k])
            out[k] = place(model, data, fid).homogeneous
            if regressors is not None:
                regressors[k] = regress(model, data, fid, local)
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
