"""Camera poses and their Jacobians with respect to the parameter errors.

The Jacobian of the camera pose oMt(q, p) in its own (LOCAL) frame is

    J(q) = R(q) · G_joints(p) + G_camera(p),

with R Pinocchio's frame kinematic regressor (derivative w.r.t. ``M_j <- M_j exp6(delta_j)``) and G
the error model's placement Jacobian. The camera mount rows enter directly because
``oMt = oMi(q) · iMt``.
"""

from __future__ import annotations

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

    def poses(self, p: npt.ArrayLike, qs: npt.ArrayLike) -> list[pin.SE3]:
        """Camera poses oMt [m] at configurations qs (N, nq) for parameter errors p."""
        self.error_model.write(self.model, p)
        return [self._pose(q) for q in np.asarray(qs, dtype=float)]

    def _pose(self, q: np.ndarray) -> pin.SE3:
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.frame_id).copy()

    def poses_and_jacobians(
        self, p: npt.ArrayLike, qs: npt.ArrayLike
    ) -> tuple[list[pin.SE3], np.ndarray]:
        """Camera poses and their LOCAL Jacobians d oMt / dp, shape (N, 6, n)."""
        self.error_model.write(self.model, p)
        G = self.error_model.placement_jacobian(p)
        G_joints, G_camera = G[:-6], G[-6:]
        qs = np.asarray(qs, dtype=float)
        poses, regressors = [], np.empty((len(qs), 6, G_joints.shape[0]))
        for k, q in enumerate(qs):
            poses.append(self._pose(q))
            regressors[k] = pin.computeFrameKinematicRegressor(
                self.model, self.data, self.frame_id, pin.LOCAL
            )
        return poses, regressors @ G_joints + G_camera  # one stacked product for all N
