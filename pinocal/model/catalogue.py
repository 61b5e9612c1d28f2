"""The robots pinocal can calibrate by name: its embedded arm and example-robot-data's serial arms.

The list is derived, not typed: a robot of example-robot-data qualifies when its URDF builds and
every joint of its longest chain outside the gripper (:func:`pinocal.model.chain.arm_end_joint`)
is of a kind pinocal calibrates. Arms (4 joints or more) come first, then shorter chains
(pendulums, a finger), then the robots whose joints branch (TIAGo, a humanoid: the other
branches are locked by default). Building the ~70 models takes about 0.1 s, once per
process.
"""

from __future__ import annotations

import functools
import logging
from pathlib import Path

import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.model.chain import (
    SUPPORTED_JOINTS,
    chain_joints,
    default_measured_frame,
    off_chain_joints,
)

log = logging.getLogger(__name__)

#: Robots shipped inside pinocal (robots/ at the top of the repository).
EMBEDDED = ("space_arm",)
#: Fewer calibrated joints than this: listed as a short chain, not an arm.
MIN_ARM_JOINTS = 4


def example_robot_path(name: str) -> Path | None:
    """The URDF of an example-robot-data robot, or None if there is no such robot (or no URDF).

    The path is the loader's own (``<model path>/<path>/<urdf_subpath>/<urdf_filename>``), found
    without building the robot or its meshes.
    """
    from example_robot_data import robots_loader

    loader = robots_loader.ROBOTS.get(name)
    if loader is None or not getattr(loader, "urdf_filename", ""):
        return None
    relative = Path(loader.path) / loader.urdf_subpath / loader.urdf_filename
    try:
        root = robots_loader.getModelPath(str(relative))
    except OSError:
        return None
    return (Path(root) / relative).resolve()


def calibrated_chain(model: pin.Model) -> tuple[str, tuple[str, ...]] | None:
    """The default measured frame and the names of the joints to calibrate, or None.

    None when the model is not a serial arm or its chain has a joint kind pinocal cannot calibrate.
    """
    try:
        frame = default_measured_frame(model)
    except InvalidInput:
        return None
    joints = chain_joints(model, frame)
    if any(model.joints[j].shortname() not in SUPPORTED_JOINTS for j in joints):
        return None
    return frame, tuple(model.names[j] for j in joints)


@functools.lru_cache(maxsize=1)
def calibratable_robots() -> dict[str, tuple[str, ...]]:
    """Robot names pinocal can calibrate, by group: ``embedded``, ``arms``, ``short chains`` and the
    robots whose joints branch (a mobile manipulator, a humanoid: their longest chain)."""
    from example_robot_data import robots_loader

    arms: list[str] = []
    short: list[str] = []
    branched: list[str] = []
    for name in robots_loader.ROBOTS:
        path = example_robot_path(name)
        if path is None:
            continue
        try:
            model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            log.debug("%s: URDF does not build (%s)", name, exc)
            continue
        chain = calibrated_chain(model)
        if chain is not None and off_chain_joints(model):
            branched.append(name)
        elif chain is not None:
            (arms if len(chain[1]) >= MIN_ARM_JOINTS else short).append(name)
    return {
        "embedded": EMBEDDED,
        "arms": tuple(sorted(arms)),
        "short chains": tuple(sorted(short)),
        "branched (the longest chain, the rest locked)": tuple(sorted(branched)),
    }


def arm_names() -> tuple[str, ...]:
    """The embedded arm and example-robot-data's arms, in the order listed to users."""
    groups = calibratable_robots()
    return (*groups["embedded"], *groups["arms"])
