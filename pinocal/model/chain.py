"""Which joints and which frame of a URDF make the calibrated chain.

A camera on an arm sees through the joints between the root and the frame that carries it; every
other joint (gripper fingers, a head, the other arm) is locked. When no frame is given, the
measured frame is the deepest link rigidly attached to the arm's last joint *before* the gripper:
a joint whose name says gripper, finger, jaw... moves fingers, not the camera.

Joint kinds are Pinocchio's: revolute (``RX``, ``RY``, ``RZ``, ``RevoluteUnaligned``), unbounded
revolute (URDF ``continuous``; ``nq = 2``, q = (cos, sin)) and prismatic.
"""

from __future__ import annotations

import re

import pinocchio as pin

from pinocal.exceptions import InvalidInput

REVOLUTE_JOINTS = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
#: URDF ``continuous`` joints: q = (cos theta, sin theta), nq = 2, nv = 1.
UNBOUNDED_JOINTS = (
    "JointModelRUBX",
    "JointModelRUBY",
    "JointModelRUBZ",
    "JointModelRevoluteUnboundedUnaligned",
)
PRISMATIC_JOINTS = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")
SUPPORTED_JOINTS = REVOLUTE_JOINTS + UNBOUNDED_JOINTS + PRISMATIC_JOINTS
#: Words in a joint name that mark an end-effector joint, never part of the calibrated chain.
GRIPPER = re.compile(r"gripper|finger|jaw|thumb|knuckle|claw|palm|hand", re.IGNORECASE)


def is_unbounded(jmodel: pin.JointModel) -> bool:
    """Whether a joint is an unbounded revolute one (URDF ``continuous``, q = (cos, sin))."""
    return jmodel.shortname() in UNBOUNDED_JOINTS


def gripper_joints(model: pin.Model) -> set[int]:
    """Movable joints named like a gripper joint, and every joint below one."""
    out: set[int] = set()
    for j in range(1, model.njoints):
        if GRIPPER.search(model.names[j]) or model.parents[j] in out:
            out.add(j)
    return out


def arm_end_joint(model: pin.Model) -> int:
    """The last joint of the arm: the deepest joint that is not a gripper joint, the end of the
    longest chain where the joints branch (a mobile manipulator's head and wheels, a humanoid's
    other limbs: :func:`off_chain_joints`, locked); the first such chain in URDF order on a tie.

    Raises:
        InvalidInput: The model has no such joint.
    """
    grippers = gripper_joints(model)
    arm = [j for j in range(1, model.njoints) if j not in grippers]
    if not arm:
        raise InvalidInput("the model has no movable joint outside its gripper to calibrate")
    return max(arm, key=lambda j: len(model.supports[j]))


def off_chain_joints(model: pin.Model) -> tuple[str, ...]:
    """The movable joints, grippers aside, off the chain to :func:`arm_end_joint` (empty for a
    serial arm)."""
    end, grippers = arm_end_joint(model), gripper_joints(model)
    on_chain = set(model.supports[end])
    return tuple(model.names[j] for j in range(1, model.njoints) if j not in grippers | on_chain)


def default_measured_frame(model: pin.Model) -> str:
    """The deepest link rigidly attached to the arm's last joint, gripper-named links last.

    Links whose name says gripper, finger... are chosen only when the last joint carries no other
    link (so100's ``gripper`` body, to which its ``jaw`` is hinged). Ties go to the last link in
    URDF order (``tool0`` over ``ee_link`` on a UR arm).

    Raises:
        InvalidInput: See :func:`arm_end_joint`.
    """
    end = arm_end_joint(model)
    bodies = [
        k
        for k, frame in enumerate(model.frames)
        if frame.parentJoint == end and frame.type == pin.FrameType.BODY
    ]

    def rank(k: int) -> tuple[bool, int, int]:
        return (not GRIPPER.search(model.frames[k].name), _depth(model, k), k)

    return model.frames[max(bodies, key=rank)].name


def _depth(model: pin.Model, frame_id: int) -> int:
    """Number of frames between a frame and the root of the frame tree."""
    depth = 0
    while frame_id != 0 and depth < model.nframes:
        frame_id = model.frames[frame_id].parentFrame
        depth += 1
    return depth


def frame_id(model: pin.Model, name: str) -> int:
    """Index of the frame ``name``; a link (BODY) wins over a joint of the same name.

    URDFs may name a link like a joint (so100's ``gripper``), where ``model.getFrameId(name)``
    raises.
    """
    ids = [k for k, frame in enumerate(model.frames) if frame.name == name]
    if not ids:
        return model.nframes  # Pinocchio's "not found"
    order = (pin.FrameType.BODY, pin.FrameType.OP_FRAME, pin.FrameType.FIXED_JOINT)
    for kind in order:
        for k in ids:
            if model.frames[k].type == kind:
                return k
    return ids[0]


def chain_joints(model: pin.Model, frame: str) -> tuple[int, ...]:
    """Ids of the joints between the root and ``frame``, base first."""
    parent = model.frames[frame_id(model, frame)].parentJoint
    return tuple(int(j) for j in model.supports[parent][1:])
