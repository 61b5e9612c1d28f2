"""The calibrated kinematics of a Universal Robots arm as the ``kinematics`` YAML of ROS
``ur_description`` (its ``kinematics_params`` / ``default_kinematics.yaml`` file).

``ur_description`` builds the arm from ``base_link``: a fixed turn of pi about z to
``base_link_inertia``, then six revolute joints, each turning about the z axis of its own frame,
placed by ``<joint>: {x, y, z, roll, pitch, yaw}`` [m, rad, URDF rpy] relative to the previous one
(``shoulder``: shoulder_pan_joint, ``upper_arm``: shoulder_lift_joint, ``forearm``: elbow_joint,
``wrist_1``, ``wrist_2``, ``wrist_3``), then fixed ``flange`` and ``tool0`` frames on wrist_3.

A URDF of the same arm (example-robot-data's is the older ROS 1 description) puts its joint frames
elsewhere on the same axes, and turns some joints about y. So the YAML is not the URDF's joint
origins copied: each joint i of the calibrated model gets the frame ``F_i`` that ur_description
would give it, derived from the model's own axes at q = 0:

- z along the joint's axis (the same direction: the joint angles stay the controller's);
- turned about that axis as ur_description's nominal frames are (``_NOMINAL_RPY``: the same for
  every UR type, only the lengths differ), the calibrated axis reached by the smallest rotation;
  wrist_3's frame turns with the calibrated link, so that ur_description's ``tool0`` is the URDF's
  ``tool0`` (the flange) carried by the calibrated wrist_3;
- the origin where ur_description (Denavit-Hartenberg) puts it: shoulder on axis 1 at the foot of
  the common normal with axis 2; upper_arm on axis 2 nearest that point; forearm on axis 3 nearest
  upper_arm's; wrist_1 and wrist_2 at the foot of the common normal with the next axis; wrist_3 on
  axis 6 at the flange (the nominal ``tool0`` origin).

``F_i = oMi(0) C_i`` with ``C_i`` a fixed screw along and about joint i's own axis, which commutes
with the joint's rotation: so ``F_i(q) = F_{i-1}(q) Y_i Rz(q_i)`` at every configuration, with the
YAML placement ``Y_i = F_{i-1}(0)^-1 F_i(0)``, and the YAML reproduces the calibrated model's joint
axes and flange exactly (to rounding, tests/test_ur_kinematics.py). On the nominal ur5 the values
are ur_description's ur5 defaults. The measured frame's (camera's) calibrated mount is not part of
the arm's kinematics: it stays in the corrected URDF.
"""

from __future__ import annotations

import hashlib
import logging

import numpy as np
import pinocchio as pin

from pinocal.model.robot import Robot

log = logging.getLogger("pinocal")

#: ur_description's name of each joint's placement, in chain order.
UR_JOINTS = (
    ("shoulder", "shoulder_pan_joint"),
    ("upper_arm", "shoulder_lift_joint"),
    ("forearm", "elbow_joint"),
    ("wrist_1", "wrist_1_joint"),
    ("wrist_2", "wrist_2_joint"),
    ("wrist_3", "wrist_3_joint"),
)
#: The rotations of ur_description's nominal placements [rad, URDF rpy] (default_kinematics.yaml
#: of every UR type; the lengths differ, these do not).
_NOMINAL_RPY = (
    (0.0, 0.0, 0.0),
    (np.pi / 2, 0.0, 0.0),
    (0.0, 0.0, 0.0),
    (0.0, 0.0, 0.0),
    (np.pi / 2, 0.0, 0.0),
    (np.pi / 2, np.pi, np.pi),
)
#: base_link -> base_link_inertia, and wrist_3_link -> flange -> tool0, as ur_description has them.
BASE_INERTIA = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, np.pi), np.zeros(3))
WRIST3_FLANGE = pin.SE3(pin.rpy.rpyToMatrix(0.0, -np.pi / 2, -np.pi / 2), np.zeros(3))
WRIST3_TOOL0 = WRIST3_FLANGE * pin.SE3(pin.rpy.rpyToMatrix(np.pi / 2, 0.0, np.pi / 2), np.zeros(3))


def ur_joint_ids(robot: Robot) -> list[int] | None:
    """The model's joint indices of the six UR joints in chain order, or None if the arm is not a
    UR (its actuated joints are not exactly the six UR joints, any prefix allowed, all revolute)."""
    model = robot.model
    names = list(model.names)[1:]
    if len(names) != len(UR_JOINTS):
        return None
    for name, (_, ur) in zip(names, UR_JOINTS, strict=True):
        if not name.endswith(ur):
            return None
    if any(model.joints[j].nq != 1 or model.joints[j].nv != 1 for j in range(1, 7)):
        return None
    return list(range(1, 7))


def _axis(model: pin.Model, j: int) -> np.ndarray:
    """Joint j's rotation axis in its own frame (unit; revolute joints only)."""
    joint = model.joints[j]
    data = joint.createData()
    joint.calc(data, np.zeros(joint.nq))
    S = np.asarray(data.S).reshape(6)
    if np.linalg.norm(S[:3]) > 1e-12 or abs(np.linalg.norm(S[3:]) - 1.0) > 1e-9:
        raise ValueError(f"{model.names[j]} is not a revolute joint")
    return S[3:]


def _nearest(p: np.ndarray, u: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The point of line (p, u) nearest point r (u unit)."""
    return p + float(u @ (r - p)) * u


def _foot(p: np.ndarray, u: np.ndarray, r: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The point of line (p, u) nearest line (r, w): the foot of their common normal (unit
    directions; nearly parallel lines: the point nearest r)."""
    b, d = float(u @ w), p - r
    denominator = 1.0 - b * b
    if denominator < 1e-12:
        return _nearest(p, u, r)
    return p + (b * float(w @ d) - float(u @ d)) / denominator * u


def _smallest_turn(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation of least angle taking unit vector a onto unit vector b."""
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(a @ b)
    if s < 1e-15:
        return np.eye(3)
    return pin.exp3(axis / s * np.arctan2(s, c))


def ur_frames(robot: Robot, nominal: Robot | None = None) -> list[pin.SE3] | None:
    """ur_description's frames ``F_1..F_6`` of the arm at q = 0, in ``base_link`` [m] (None if not
    a UR arm); ``F_0`` = base_link_inertia is :data:`BASE_INERTIA`.

    Args:
        robot: The (calibrated) arm.
        nominal: The arm as loaded, for the flange (its ``tool0`` origin on wrist_3); default
            ``robot`` (whose ``tool0`` may carry a calibrated camera mount).
    """
    ids = ur_joint_ids(robot)
    if ids is None:
        return None
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    pin.updateFramePlacements(model, data)
    base = _frame_pose(model, data, "base_link") or pin.SE3.Identity()
    oMis = [base.actInv(data.oMi[j]) for j in ids]  # in base_link
    axes = [M.rotation @ _axis(model, j) for M, j in zip(oMis, ids, strict=True)]
    origins = [M.translation for M in oMis]
    jMflange = _flange(nominal or robot, ids[-1])  # wrist_3's frame as ur_description's, if known
    points = [_foot(origins[0], axes[0], origins[1], axes[1])]
    points.append(_nearest(origins[1], axes[1], points[0]))
    points.append(_nearest(origins[2], axes[2], points[1]))
    points.append(_foot(origins[3], axes[3], origins[4], axes[4]))
    points.append(_foot(origins[4], axes[4], origins[5], axes[5]))
    points.append(_nearest(origins[5], axes[5], (oMis[5] * jMflange).translation))
    frames, R = [], BASE_INERTIA.rotation
    for k, rpy in enumerate(_NOMINAL_RPY):
        R = R @ pin.rpy.rpyToMatrix(*rpy)  # the nominal frame's orientation
        if k == 5 and (oMis[5] * jMflange).rotation[:, 2] @ axes[5] > 0.9:
            R = (oMis[5] * jMflange).rotation  # turned with the calibrated link: tool0 follows
        if R[:, 2] @ axes[k] < 0.9:
            log.warning(
                "%s turns about another axis than ur_description's (%s): no ur_description "
                "kinematics written",
                UR_JOINTS[k][1],
                np.round(axes[k], 3).tolist(),
            )
            return None
        frames.append(pin.SE3(_smallest_turn(R[:, 2], axes[k]) @ R, points[k]))
        R = frames[-1].rotation
    return frames


def _frame_pose(model: pin.Model, data: pin.Data, suffix: str) -> pin.SE3 | None:
    for k, frame in enumerate(model.frames):
        if frame.name.endswith(suffix) and frame.type == pin.FrameType.BODY:
            return data.oMf[k].copy()
    return None


def _flange(robot: Robot, wrist_3: int) -> pin.SE3:
    """ur_description's wrist_3_link frame in wrist_3's joint frame, from the URDF's ``tool0``
    (or ``flange``) through ur_description's fixed transforms; the joint frame if neither."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    pin.updateFramePlacements(model, data)
    for name, wrist_3_to_it in (("tool0", WRIST3_TOOL0), ("flange", WRIST3_FLANGE)):
        pose = _frame_pose(model, data, name)
        if pose is not None:
            return data.oMi[wrist_3].actInv(pose) * wrist_3_to_it.inverse()
    return pin.SE3.Identity()


def ur_placements(robot: Robot, nominal: Robot | None = None) -> dict[str, pin.SE3] | None:
    """The six ur_description joint placements ``Y_i = F_{i-1}^-1 F_i`` by YAML name [m]."""
    frames = ur_frames(robot, nominal)
    if frames is None:
        return None
    parents = [BASE_INERTIA, *frames[:-1]]
    return {
        name: parent.actInv(frame)
        for (name, _), parent, frame in zip(UR_JOINTS, parents, frames, strict=True)
    }


def ur_kinematics_yaml(robot: Robot, nominal: Robot | None = None) -> str | None:
    """The arm's kinematics as ur_description's ``kinematics`` YAML, or None if not a UR arm.

    Args:
        robot: The calibrated arm (``ErrorModel.apply``), or any UR arm.
        nominal: The arm as loaded from its URDF, whose ``tool0`` gives the flange (the
            calibrated ``tool0`` may be the camera's fitted mount); default ``robot``.

    Returns:
        YAML text: ``kinematics:`` with ``shoulder`` ... ``wrist_3``, each ``x, y, z`` [m] and
        ``roll, pitch, yaw`` [rad, URDF rpy], and a ``hash`` (ur_robot_driver compares it with
        the controller's own calibration and warns that they differ: they do).
    """
    placements = ur_placements(robot, nominal)
    if placements is None:
        return None
    rows = []
    for name, Y in placements.items():
        values = [*Y.translation, *pin.rpy.matrixToRpy(Y.rotation)]
        rows.append((name, [float(v) for v in values]))
    digest = hashlib.sha256(repr(rows).encode()).hexdigest()[:16]
    lines = [
        f"# {robot.name}: calibrated kinematics written by pinocal for ur_description",
        "# (kinematics_params:=THIS_FILE); [m, rad, URDF rpy] of each joint in its parent's frame.",
        "kinematics:",
    ]
    for name, values in rows:
        lines.append(f"  {name}:")
        lines += [
            f"    {key}: {value!r}"
            for key, value in zip(("x", "y", "z", "roll", "pitch", "yaw"), values, strict=True)
        ]
    lines.append(f"  hash: pinocal_{digest}")
    return "\n".join(lines) + "\n"
