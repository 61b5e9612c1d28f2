"""Two chains: the camera's pose in the frame of a target that rides on another branch.

A head camera ``c`` seeing a board on the hand link ``l`` measures ``cMt = lMc^-1 · lMt`` with

    lMc(q, p) = oMl(q, p)^-1 · oMc(q, p),

so every observation kind sees ``lMc`` where a one-chain robot has ``oMc``, and its fixed frame is
the board's pose ``lMt`` in the link. With LOCAL perturbations ``oMc <- oMc exp6(J_c dp)`` and
``oMl <- oMl exp6(J_l dp)``,

    lMc <- lMc · exp6((J_c - Ad(cMl) · J_l) dp),

so the LOCAL regressor of ``lMc`` is ``R_c - Ad(cMl) · R_l`` (Pinocchio's frame kinematic
regressors of the two frames). The columns of a joint below the branch point are the same in both
terms (the joint moves both frames alike) and cancel exactly.

Only Pinocchio evaluates these (one ``forwardKinematics`` and two regressors per configuration):
at calibration sizes (tens of configurations, ~20 joints) that costs milliseconds, and the compiled
serial-chain engine is not used for a tree (:class:`pinocal.model.kinematics.Kinematics`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def relative_placements(
    model: pin.Model, data: pin.Data, camera: int, target: int, qs: np.ndarray
) -> np.ndarray:
    """``lMc`` at each configuration, shape (N, 4, 4) [m].

    Args:
        model: The model (placements already written), and ``data`` its data.
        camera: Index of the camera frame, ``target`` of the target frame, in ``model.frames``.
        qs: Configurations, shape (N, nq).
    """
    fk, place = pin.forwardKinematics, pin.updateFramePlacement
    out = np.empty((len(qs), 4, 4))
    for k, q in enumerate(qs):
        fk(model, data, q)
        oMc = place(model, data, camera)
        out[k] = place(model, data, target).actInv(oMc).homogeneous
    return out


def relative_regressors(
    model: pin.Model, data: pin.Data, camera: int, target: int, qs: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``lMc`` and its LOCAL regressor ``R_c - Ad(cMl) R_l`` at each configuration.

    Returns:
        Poses (N, 4, 4) [m] and regressors (N, 6, 6 (njoints - 1)).
    """
    fk, regress, local = pin.forwardKinematics, pin.computeFrameKinematicRegressor, pin.LOCAL
    poses = np.empty((len(qs), 4, 4))
    out = np.empty((len(qs), 6, 6 * (model.njoints - 1)))
    for k, q in enumerate(qs):
        fk(model, data, q)
        R_c = regress(model, data, camera, local)  # places both frames in data.oMf
        R_l = regress(model, data, target, local)
        lMc = data.oMf[target].actInv(data.oMf[camera])
        poses[k] = lMc.homogeneous
        out[k] = R_c - lMc.toActionMatrixInverse() @ R_l
    return poses, out


def relative_jacobian(
    model: pin.Model, data: pin.Data, camera: int, target: int, q: np.ndarray
) -> np.ndarray:
    """d lMc / dq in the camera frame (LOCAL), shape (6, nv): ``J_c - Ad(cMl) J_l`` (both
    frames placed here: ``computeFrameJacobian`` does not update ``data.oMf``)."""
    pin.framesForwardKinematics(model, data, q)
    J_c = pin.computeFrameJacobian(model, data, q, camera, pin.LOCAL)
    J_l = pin.computeFrameJacobian(model, data, q, target, pin.LOCAL)
    lMc = data.oMf[target].actInv(data.oMf[camera])
    return J_c - lMc.toActionMatrixInverse() @ J_l


def shared_joints(model: pin.Model, camera: int, target: int) -> tuple[int, ...]:
    """Ids of the joints that carry both frames (below the branch point), base first."""
    on_camera = set(model.supports[model.frames[camera].parentJoint])
    return tuple(
        int(j) for j in model.supports[model.frames[target].parentJoint] if j in on_camera and j
    )
