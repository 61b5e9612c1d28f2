"""Loading an arm: a Pinocchio model reduced to the chain that carries the camera.

A :class:`Robot` is a ``pin.Model`` plus the name of its camera frame. Models are never edited in
place: every function here that changes geometry returns a new Robot with ``model.copy()``.
"""

from __future__ import annotations

import importlib.resources
import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput, InvalidName

log = logging.getLogger(__name__)

#: Robots shipped inside pinocal (robots/ at the top of the repository).
EMBEDDED = ("space_arm",)
DEFAULT_CAMERA = {"space_arm": "camera", "ur5": "tool0", "panda": "panda_hand_tcp"}
SUPPORTED_JOINTS = (
    "JointModelRX",
    "JointModelRY",
    "JointModelRZ",
    "JointModelRevoluteUnaligned",
    "JointModelPX",
    "JointModelPY",
    "JointModelPZ",
    "JointModelPrismaticUnaligned",
)


@dataclass(frozen=True)
class Robot:
    """A serial arm and its camera frame.

    Attributes:
        model: Pinocchio model whose joints are exactly the chain from the base to the camera.
        camera_frame: Name of the camera frame in ``model``.
        name: Short robot name (``space_arm``, ``ur5``, or the URDF's file stem).
        urdf: The URDF the model was read from, if any (never written by pinocal).
        locked: Joints of the URDF that are not on the camera chain, fixed at their neutral value.
    """

    model: pin.Model
    camera_frame: str
    name: str = ""
    urdf: Path | None = None
    locked: tuple[str, ...] = field(default_factory=tuple)

    @property
    def camera_frame_id(self) -> int:
        """Index of the camera frame in ``model.frames``."""
        return self.model.getFrameId(self.camera_frame)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the actuated joints, in configuration order."""
        return tuple(self.model.names[1:])

    def with_model(self, model: pin.Model) -> Robot:
        """The same robot with another model of identical structure."""
        return Robot(model, self.camera_frame, self.name, self.urdf, self.locked)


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
    """Path of an example-robot-data URDF, e.g. ``ur5`` or ``panda``."""
    from example_robot_data import robots_loader

    if name not in robots_loader.ROBOTS:
        valid = sorted((*EMBEDDED, *robots_loader.ROBOTS))
        raise InvalidName("robot", name, valid)
    return Path(robots_loader.ROBOTS[name]().df_path).resolve()


def robot_urdf(name: str) -> Path:
    """URDF path of a named robot: embedded first, then example-robot-data."""
    if name in EMBEDDED:
        return embedded_path(name) / f"{name}.urdf"
    return example_robot_urdf(name)


def load_robot(
    robot: str | Path,
    camera_frame: str | None = None,
    camera_offset: npt.ArrayLike | None = None,
) -> Robot:
    """Load an arm by name (``space_arm``, an example-robot-data name) or URDF path.

    Args:
        robot: Robot name, or path of a ``.urdf`` file.
        camera_frame: Frame that carries the camera; defaults to the robot's known tool frame.
        camera_offset: Optional nominal camera mount (x, y, z, roll, pitch, yaw) [m, rad] relative
            to ``camera_frame`` (URDF rpy convention); adds a frame named ``camera``.

    Returns:
        The robot reduced to the joints between the base and the camera frame.

    Raises:
        InvalidName: Unknown robot or frame name (the message lists the valid ones).
        InvalidInput: Missing or malformed URDF, or a joint type pinocal cannot calibrate.
    """
    path, name = _resolve(robot)
    model = _read_urdf(path)
    if camera_frame is None:
        camera_frame = DEFAULT_CAMERA.get(name) or model.frames[model.nframes - 1].name
    robot_ = reduce_to_chain(Robot(model, check_frame(model, camera_frame), name, path))
    if camera_offset is not None:
        robot_ = add_camera_offset(robot_, camera_offset)
    return robot_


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
    """Lock every joint that does not move the camera frame (e.g. gripper fingers)."""
    model = robot.model
    parent = model.frames[model.getFrameId(robot.camera_frame)].parentJoint
    chain = set(model.supports[parent])
    for joint_id in chain - {0}:
        if model.joints[joint_id].shortname() not in SUPPORTED_JOINTS:
            raise InvalidInput(
                f"joint {model.names[joint_id]!r} is {model.joints[joint_id].shortname()}; "
                "pinocal calibrates revolute and prismatic joints only"
            )
    lock = [j for j in range(1, model.njoints) if j not in chain]
    if not lock:
        return robot.with_model(model.copy())
    reduced = pin.buildReducedModel(model, lock, pin.neutral(model))
    locked = tuple(model.names[j] for j in lock)
    log.info("locked joints off the camera chain: %s", ", ".join(locked))
    return Robot(reduced, robot.camera_frame, robot.name, robot.urdf, locked)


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
    parent = model.frames[model.getFrameId(robot.camera_frame)]
    placement = parent.placement * pin.SE3(pin.rpy.rpyToMatrix(*offset[3:]), offset[:3])
    frame = pin.Frame(
        name,
        parent.parentJoint,
        model.getFrameId(robot.camera_frame),
        placement,
        pin.FrameType.OP_FRAME,
    )
    model.addFrame(frame)
    return Robot(model, name, robot.name, robot.urdf, robot.locked)


def camera_pose(robot: Robot, data: pin.Data, q: npt.ArrayLike) -> pin.SE3:
    """The camera pose oMt in the base at configuration q (a copy, safe to keep)."""
    pin.forwardKinematics(robot.model, data, np.asarray(q, dtype=float))
    return pin.updateFramePlacement(robot.model, data, robot.camera_frame_id).copy()
