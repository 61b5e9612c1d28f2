"""Where to put a target that rides on the robot (two chains): a board in the hand, facing the
head camera.

For a two-chain robot the camera poses are ``lMc``, the camera's pose in the target link
(:func:`pinocal.model.robot.camera_pose`), and a :class:`pinocal.simulation.camera.Plate` is the
board's pose ``lMt`` in that link. The board is placed at the link's origin, its normal towards
where the camera is seen from the link most often, so that random configurations of both branches
see it (in front of the camera, facing it, within the distance range of
:class:`pinocal.simulation.camera.Visibility`).
"""

from __future__ import annotations

import logging

import numpy as np
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.model.robot import Robot, camera_pose
from pinocal.simulation.camera import Plate, Visibility, count_views, random_configurations

log = logging.getLogger(__name__)


def facing(normal: np.ndarray, origin: np.ndarray) -> pin.SE3:
    """A board frame at ``origin`` whose z axis (its normal) is the unit vector ``normal``."""
    z = normal / np.linalg.norm(normal)
    helper = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return pin.SE3(np.column_stack([x, np.cross(z, x), z]), origin)


def place_target(
    robot: Robot,
    rng: np.random.Generator,
    samples: int = 20000,
    visibility: Visibility = Visibility(),
) -> Plate:
    """The board pose in the target link that random configurations see most often.

    Candidates face the six axes of the link and the camera's position (seen from the link) in
    up to 200 sampled configurations where the link's origin is in the camera's view.

    Raises:
        InvalidInput: The robot has no target frame, or no candidate is ever seen.
    """
    if robot.target_frame is None:
        raise InvalidInput("the robot has no target frame: its target is fixed in the world")
    data = robot.model.createData()
    qs = random_configurations(robot, rng, samples)
    lMcs = np.array([camera_pose(robot, data, q).homogeneous for q in qs])
    in_view = np.flatnonzero(_origin_in_view(lMcs, visibility))
    normals = [*np.eye(3), *-np.eye(3)]
    normals += [lMcs[k, :3, 3] for k in in_view[:: max(1, len(in_view) // 200)]]
    candidates = [Plate(facing(n, np.zeros(3))) for n in normals if np.linalg.norm(n) > 1e-9]
    counts = [count_views(lMcs, plate, visibility) for plate in candidates]
    best = int(np.argmax(counts))
    if counts[best] == 0:
        raise InvalidInput(
            f"the camera {robot.camera_frame!r} never sees a board on {robot.target_frame!r} in "
            f"{samples} random configurations; give its pose with --target-offset, or choose "
            "frames that can face each other"
        )
    log.info(
        "board on %s facing %s, seen in %d of %d random configurations",
        robot.target_frame,
        np.round(candidates[best].oMc.rotation[:, 2], 3),
        counts[best],
        samples,
    )
    return candidates[best]


def _origin_in_view(lMcs: np.ndarray, visibility: Visibility) -> np.ndarray:
    """Whether the link's origin is within the camera's view cone and distance range, (S,)."""
    R, t = lMcs[:, :3, :3], lMcs[:, :3, 3]
    centre = -np.einsum("sji,sj->si", R, t)  # the origin in the camera frame, R^T (0 - t)
    distance = np.linalg.norm(centre, axis=1)
    near = (distance >= visibility.min_distance) & (distance <= visibility.max_distance)
    cos_view = centre[:, 2] / np.where(distance > 0, distance, 1.0)
    return near & (np.arccos(np.clip(cos_view, -1, 1)) <= visibility.max_view_angle)
