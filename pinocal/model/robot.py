"""Loading an arm: a Pinocchio model reduced to the chain that carries the camera.

A :class:`Robot` is a ``pin.Model`` plus the name of its camera frame. Models are never edited in
place: every function here that changes geometry returns a new Robot with ``model.copy()``.

Two chains: a camera on one branch of the robot (a head) that sees a target riding on another (a
board in the hand) makes a robot with a ``target_frame``. The model then keeps the joints of both
branches down to the root (those below the branch point are shared), and the measured pose is the
camera's in the target frame, ``lMc = oMl^-1 · oMc`` (:func:`camera_pose`): the fixed frame every
observation kind estimates is then the target's pose in that frame, and nothing else changes.
"""

from __future__ import annotations

import importlib.resources
import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.model import catalogue
from pinocal.model.catalogue import EMBEDDED
from pinocal.model.chain import (
    PRISMATIC_JOINTS,
    SUPPORTED_JOINTS,
    arm_end_joint,
    default_measured_frame,
    frame_id,
    is_unbounded,
    off_chain_joints,
)

log = logging.getLogger(__name__)

DEFAULT_CAMERA = {"space_arm": "camera", "ur5": "tool0", "panda": "panda_hand_tcp"}


@dataclass(frozen=True)
class Robot:
    """A serial arm and its camera frame.

    Attributes:
        model: Pinocchio model whose joints are exactly the chain from the base to the camera.
        camera_frame: Name of the camera frame in ``model``.
        name: Short robot name (``space_arm``, ``ur5``, or the URDF's file stem).
        urdf: The URDF the model was read from, if any (never written by pinocal).
        locked: Joints of the URDF that are not on the camera chain, fixed at their neutral value.
        target_frame: The frame that carries the target when it rides on the robot (a link of
            another branch: a board in the hand); None when the target is fixed in the world.
    """

    model: pin.Model
    camera_frame: str
    name: str = ""
    urdf: Path | None = None
    locked: tuple[str, ...] = field(default_factory=tuple)
    target_frame: str | None = None

    @cached_property  # the model is never changed in place: computed once per Robot
    def camera_frame_id(self) -> int:
        """Index of the camera frame in ``model.frames``."""
        return frame_id(self.model, self.camera_frame)

    @cached_property
    def target_frame_id(self) -> int | None:
        """Index of the target frame in ``model.frames``; None for a target fixed in the world."""
        return None if self.target_frame is None else frame_id(self.model, self.target_frame)

    @cached_property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the actuated joints, in configuration order."""
        return tuple(self.model.names[1:])

    @cached_property
    def joint_columns(self) -> tuple[tuple[int, int, bool], ...]:
        """Per actuated joint: the index of its value (``idx_v``), of its first configuration
        entry (``idx_q``), and whether it is continuous (q = (cos, sin)); read once, as Pinocchio
        copies a joint model on every access."""
        joints = self.model.joints[1:]
        return tuple((int(j.idx_v), int(j.idx_q), is_unbounded(j)) for j in joints)

    def with_model(self, model: pin.Model) -> Robot:
        """The same robot with another model of identical structure."""
        return Robot(model, self.camera_frame, self.name, self.urdf, self.locked, self.target_frame)


def embedded_path(name: str) -> Path:
    """Folder of an embedded robot, inside the installed package."""
    if name not in EMBEDDED:
        raise InvalidName("embedded robot", name, EMBEDDED)
    try:
        folder = Path(str(importlib.resources.files("pinocal.robots")))
    except ModuleNotFoundError:  # running from a source tree that is not installed
        folder = Path(__file__).resolve().parents[2] / "robots"
    return folder / name


def example_robot_urdf(name: str) -> Path:
    """Path of an example-robot-data URDF, e.g. ``ur5`` or ``panda``.

    Raises:
        InvalidName: Not an example-robot-data name; the message lists the robots pinocal can
            calibrate, arms first.
    """
    path = catalogue.example_robot_path(name)
    if path is None:
        raise InvalidName("robot", name, (), groups=catalogue.calibratable_robots())
    return path


def robot_urdf(name: str) -> Path:
    """URDF path of a named robot: embedded first, then example-robot-data."""
    if name in EMBEDDED:
        return embedded_path(name) / f"{name}.urdf"
    return example_robot_urdf(name)


def load_robot(
    robot: str | Path,
    camera_frame: str | None = None,
    camera_offset: npt.ArrayLike | None = None,
    target_frame: str | None = None,
    target_offset: npt.ArrayLike | None = None,
) -> Robot:
    """Load an arm by name (``space_arm``, an example-robot-data name) or URDF path.

    Args:
        robot: Robot name, or path of a ``.urdf`` file.
        camera_frame: Frame that carries the camera; defaults to the robot's known tool frame.
        camera_offset: Optional nominal camera mount (x, y, z, roll, pitch, yaw) [m, rad] relative
            to ``camera_frame`` (URDF rpy convention); adds a frame named ``camera``.
        target_frame: The link that carries the target when it rides on the robot (two chains);
            None for a target fixed in the world.
        target_offset: Optional nominal target pose (x, y, z, roll, pitch, yaw) [m, rad] in
            ``target_frame``; adds a frame named ``target``.

    Returns:
        The robot reduced to the joints between the base and the camera frame (and the target
        frame, if given).

    Raises:
        InvalidName: Unknown robot or frame name (the message lists the valid ones).
        InvalidInput: Missing or malformed URDF, or a joint type pinocal cannot calibrate.
    """
    path, name = _resolve(robot)
    model = _read_urdf(path)
    if target_offset is not None and target_frame is None:
        raise InvalidInput("a target offset needs the frame that carries the target")
    if camera_frame is None:
        if target_frame is not None:
            raise InvalidInput("a target on the robot needs the camera frame (--frame)")
        camera_frame = DEFAULT_CAMERA.get(name) or _default_frame(model, name)
    target = None if target_frame is None else check_frame(model, target_frame)
    robot_ = Robot(model, check_frame(model, camera_frame), name, path, target_frame=target)
    robot_ = reduce_to_chain(robot_)
    if camera_offset is not None:
        robot_ = add_camera_offset(robot_, camera_offset)
    if target_offset is not None:
        robot_ = add_target_offset(robot_, target_offset)
    return robot_


def _default_frame(model: pin.Model, name: str) -> str:
    """The default measured frame; where the joints branch, said in one line (the frame, the
    joints of the chain, those locked)."""
    frame = default_measured_frame(model)
    locked = off_chain_joints(model)
    if locked:
        chain = [model.names[j] for j in model.supports[arm_end_joint(model)][1:]]
        shown = ", ".join(locked[:6]) + (f" and {len(locked) - 6} more" if len(locked) > 6 else "")
        log.warning(
            "%s branches: measured frame %s, at the end of its longest chain (%d joints, %s to "
            "%s); %s locked; choose another with --frame",
            name,
            frame,
            len(chain),
            chain[0],
            chain[-1],
            shown,
        )
    return frame


def _resolve(robot: str | Path) -> tuple[Path, str]:
    text = str(robot)
    if text.endswith(".urdf") or Path(text).suffix or "/" in text:
        return Path(text), Path(text).stem
    return robot_urdf(text), text


def _read_urdf(path: Path) -> pin.Model:
    if not path.is_file():
        raise InvalidInput(f"{path}: URDF file not found")
    try:
        return pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InvalidInput(f"{path}: malformed URDF ({first})") from exc


def check_frame(model: pin.Model, name: str) -> str:
    """Return ``name`` if the model has such a frame, else raise listing the valid frames."""
    names = [frame.name for frame in model.frames]
    if name not in names:
        raise InvalidName("frame", name, names)
    return name


def reduce_to_chain(robot: Robot) -> Robot:
    """Lock every joint that is not between the root and the camera frame (e.g. gripper fingers),
    nor between the root and the target frame of a two-chain robot.

    Locked joints stay at their neutral value (zero angle, or (cos, sin) = (1, 0) for a continuous
    joint).

    Raises:
        InvalidInput: A kept joint of a kind pinocal cannot calibrate, or a target frame on the
            camera's own chain (it would not move relative to the camera).
    """
    model = robot.model
    parent = model.frames[frame_id(model, robot.camera_frame)].parentJoint
    chain = set(model.supports[parent])
    if robot.target_frame is not None:
        target = set(model.supports[model.frames[frame_id(model, robot.target_frame)].parentJoint])
        if target <= chain:
            raise InvalidInput(
                f"target frame {robot.target_frame!r} is on the camera's chain (the camera "
                f"frame {robot.camera_frame!r} rides on it or with it): choose a link of "
                "another branch, such as the hand of an arm seen by a head camera"
            )
        chain |= target
    for joint_id in chain - {0}:
        if model.joints[joint_id].shortname() not in SUPPORTED_JOINTS:
            raise InvalidInput(
                f"joint {model.names[joint_id]!r} is {model.joints[joint_id].shortname()}; "
                "pinocal calibrates revolute (bounded or continuous) and prismatic joints only"
            )
    lock = [j for j in range(1, model.njoints) if j not in chain]
    if not lock:
        return robot.with_model(model.copy())
    locked = tuple(model.names[j] for j in lock)
    reduced = pin.buildReducedModel(_unclash(model, lock), lock, pin.neutral(model))
    log.info("locked joints off the camera chain: %s", ", ".join(locked))
    return Robot(reduced, robot.camera_frame, robot.name, robot.urdf, locked, robot.target_frame)


def _unclash(model: pin.Model, joints: list[int]) -> pin.Model:
    """A copy whose joints ``joints`` no longer share their name with a link.

    A locked joint becomes a frame of its own name, and ``pin.buildReducedModel`` then fails on a
    URDF that names a link like that joint (so100's ``gripper``); the copy renames such joints
    ``<name> (joint)``.
    """
    model = model.copy()
    bodies = {frame.name for frame in model.frames if frame.type == pin.FrameType.BODY}
    for j in joints:
        name = model.names[j]
        if name not in bodies:
            continue
        model.names[j] = f"{name} (joint)"
        for k, frame in enumerate(model.frames):
            if frame.name == name and frame.type == pin.FrameType.JOINT:
                frame.name = model.names[j]
                model.frames[k] = frame
    return model


def add_camera_offset(robot: Robot, offset: npt.ArrayLike, name: str = "camera") -> Robot:
    """A new robot with a frame ``name`` at ``offset`` (x, y, z, r, p, y) from the camera frame."""
    offset = np.asarray(offset, dtype=float)
    if offset.shape != (6,) or not np.all(np.isfinite(offset)):
        raise InvalidInput(
            f"camera offset must be 6 finite numbers x,y,z,roll,pitch,yaw; got {offset}"
        )
    model = robot.model.copy()
    if model.existFrame(name):
        raise InvalidInput(f"cannot add camera frame {name!r}: the model already has one")
    parent = model.frames[robot.camera_frame_id]
    placement = parent.placement * pin.SE3(pin.rpy.rpyToMatrix(*offset[3:]), offset[:3])
    frame = pin.Frame(
        name,
        parent.parentJoint,
        robot.camera_frame_id,
        placement,
        pin.FrameType.OP_FRAME,
    )
    model.addFrame(frame)
    return Robot(model, name, robot.name, robot.urdf, robot.locked, robot.target_frame)


def add_target_offset(robot: Robot, offset: npt.ArrayLike, name: str = "target") -> Robot:
    """A new two-chain robot whose target frame is a frame ``name`` at ``offset`` (x, y, z, r, p,
    y) [m, rad] from its target frame."""
    if robot.target_frame is None:
        raise InvalidInput("a target offset needs the frame that carries the target")
    swapped = Robot(robot.model, robot.target_frame, robot.name, robot.urdf, robot.locked)
    added = add_camera_offset(swapped, offset, name)
    return Robot(added.model, robot.camera_frame, robot.name, robot.urdf, robot.locked, name)


def camera_pose(robot: Robot, data: pin.Data, q: npt.ArrayLike) -> pin.SE3:
    """The camera pose at configuration q (a copy, safe to keep): oMt in the base, or for a
    two-chain robot the camera's pose in the target frame, ``lMc = oMl^-1 · oMc``."""
    pin.forwardKinematics(robot.model, data, np.asarray(q, dtype=float))
    oMc = pin.updateFramePlacement(robot.model, data, robot.camera_frame_id).copy()
    target = robot.target_frame_id
    if target is None:
        return oMc
    return pin.updateFramePlacement(robot.model, data, target).actInv(oMc)


def camera_in_base(robot: Robot, data: pin.Data, q: npt.ArrayLike) -> pin.SE3:
    """The camera pose oMc in the base at configuration q, for one chain or two (a copy)."""
    pin.forwardKinematics(robot.model, data, np.asarray(q, dtype=float))
    return pin.updateFramePlacement(robot.model, data, robot.camera_frame_id).copy()


def target_in_base(robot: Robot, data: pin.Data, q: npt.ArrayLike, lMt: pin.SE3) -> pin.SE3:
    """A two-chain robot's target pose in the base at q, ``oMl(q) · lMt``, for the target's
    pose ``lMt`` in the link that carries it (as calibration.json gives it)."""
    link = frame_id(robot.model, target_link(robot)[0])
    pin.forwardKinematics(robot.model, data, np.asarray(q, dtype=float))
    return pin.updateFramePlacement(robot.model, data, link) * lMt


def target_link(robot: Robot) -> tuple[str, pin.SE3]:
    """The URDF link that carries a two-chain robot's target frame, and that frame's pose in it.

    The frame is the link itself (identity), or one added with ``--target-offset``.
    """
    model, k = robot.model, robot.target_frame_id
    if k is None:
        raise InvalidInput("the robot has no target frame")
    body = k
    while model.frames[body].type != pin.FrameType.BODY and body > 0:
        body = model.frames[body].parentFrame  # frames of one joint: placements in that joint
    return model.frames[body].name, model.frames[body].placement.actInv(model.frames[k].placement)


def target_in_link(robot: Robot, pose: pin.SE3) -> pin.SE3:
    """A pose in a two-chain robot's target frame, expressed in the link that carries it."""
    return target_link(robot)[1] * pose


def configuration_from_angles(robot: Robot, values: npt.ArrayLike) -> np.ndarray:
    """Pinocchio configurations of joint values, one per joint: (..., nv) -> (..., nq).

    A continuous joint's angle theta [rad] becomes (cos theta, sin theta); every other value
    [rad or m] is copied.
    """
    values = np.asarray(values, dtype=float)
    model = robot.model
    if values.shape[-1:] != (model.nv,):
        raise InvalidInput(
            f"expected {model.nv} joint values per configuration, got {values.shape}"
        )
    qs = np.empty((*values.shape[:-1], model.nq))
    for v, q, unbounded in robot.joint_columns:
        angle = values[..., v]
        if unbounded:
            qs[..., q], qs[..., q + 1] = np.cos(angle), np.sin(angle)
        else:
            qs[..., q] = angle
    return qs


def angles_from_configuration(robot: Robot, qs: npt.ArrayLike) -> np.ndarray:
    """Joint values of Pinocchio configurations, one per joint: (..., nq) -> (..., nv).

    A continuous joint's (cos, sin) becomes its angle in [-pi, pi] [rad].
    """
    qs = np.asarray(qs, dtype=float)
    model = robot.model
    if qs.shape[-1:] != (model.nq,):
        raise InvalidInput(f"expected configurations of size {model.nq}, got {qs.shape}")
    values = np.empty((*qs.shape[:-1], model.nv))
    for jmodel in model.joints[1:]:
        if is_unbounded(jmodel):
            c, s = qs[..., jmodel.idx_q], qs[..., jmodel.idx_q + 1]
            values[..., jmodel.idx_v] = np.arctan2(s, c)
        else:
            values[..., jmodel.idx_v] = qs[..., jmodel.idx_q]
    return values


#: How far past a URDF limit a joint reading is accepted (with a warning): encoders overshoot soft
#: limits, and URDF limits are rounded, by a fraction of a degree or a millimetre; a joint's zero
#: offset (what calibration corrects) is of the same order. So the slack is the larger of
#: ``LIMIT_SLACK_RAD`` [rad] (``LIMIT_SLACK_M`` [m] for a prismatic joint) and ``LIMIT_SLACK_SHARE``
#: of the joint's range. Degrees written as radians exceed a limit by a factor of 57, far beyond.
LIMIT_SLACK_RAD = float(np.deg2rad(2.0))
LIMIT_SLACK_M = 2e-3
LIMIT_SLACK_SHARE = 0.02
#: Below this, a reading past a limit is rounding and passes silently [rad or m].
LIMIT_TOLERANCE = 1e-9


def limit_slack(robot: Robot) -> np.ndarray:
    """How far past its limits each joint's reading is accepted, shape (nv,) [rad or m]."""
    low, high = joint_limits(robot)
    absolute = np.where(prismatic(robot), LIMIT_SLACK_M, LIMIT_SLACK_RAD)
    span = np.where(np.isfinite(high - low), high - low, 0.0)
    return np.maximum(absolute, LIMIT_SLACK_SHARE * span)


def prismatic(robot: Robot) -> np.ndarray:
    """Whether each joint value (velocity index) is a prismatic joint's [m], shape (nv,) bool."""
    out = np.zeros(robot.model.nv, dtype=bool)
    for jmodel in robot.model.joints[1:]:
        out[jmodel.idx_v] = jmodel.shortname() in PRISMATIC_JOINTS
    return out


def check_limits(robot: Robot, angles: npt.ArrayLike, where: Sequence[str]) -> None:
    """Joint values (one per joint, continuous ones unlimited) within the URDF limits.

    A value past a limit by at most :func:`limit_slack` is accepted with a warning that names the
    joint, the amount and the rows.

    Args:
        robot: The arm.
        angles: Joint values, shape (K, nv) [rad or m].
        where: Where each row comes from, for the message (``"data.csv: line 3"``), (K,).

    Raises:
        InvalidInput: A value beyond a limit by more than the slack (the first one, with its
            place, column, the limits and the slack).
    """
    angles = np.atleast_2d(np.asarray(angles, dtype=float))
    low, high = joint_limits(robot)
    past = np.maximum(low - angles, angles - high)  # > 0 past a limit, by that much
    slack = limit_slack(robot)
    bad = past > slack + LIMIT_TOLERANCE
    if bad.any():
        k, j = (int(v) for v in np.argwhere(bad)[0])
        raise InvalidInput(
            f"{where[k]}, column {robot.joint_names[j]!r}: {angles[k, j]:.6g} is outside "
            f"the URDF limits [{low[j]:.6g}, {high[j]:.6g}] by {past[k, j]:.3g}, more than the "
            f"{slack[j]:.3g} a reading may overshoot (degrees instead of radians? the wrong "
            "column order?)"
        )
    units = np.where(prismatic(robot), "m", "rad")
    for column in np.flatnonzero(np.any(past > LIMIT_TOLERANCE, axis=0)):
        j = int(column)
        rows = np.flatnonzero(past[:, j] > LIMIT_TOLERANCE)
        log.warning(
            "joint %r: %d reading(s) past its URDF limits [%.6g, %.6g] by up to %.3g %s "
            "(accepted: within the %.3g %s a reading may overshoot), first at %s",
            robot.joint_names[j],
            len(rows),
            low[j],
            high[j],
            float(past[rows, j].max()),
            units[j],
            float(slack[j]),
            units[j],
            where[int(rows[0])],
        )


def joint_limits(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper joint values, shape (nv,) [rad or m]; -inf, inf for a continuous joint."""
    model = robot.model
    lower, upper = np.empty(model.nv), np.empty(model.nv)
    for jmodel in model.joints[1:]:
        if is_unbounded(jmodel):
            lower[jmodel.idx_v], upper[jmodel.idx_v] = -np.inf, np.inf
        else:
            lower[jmodel.idx_v] = model.lowerPositionLimit[jmodel.idx_q]
            upper[jmodel.idx_v] = model.upperPositionLimit[jmodel.idx_q]
    return lower, upper
