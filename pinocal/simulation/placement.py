"""Where a simulated target goes: the plate most random configurations see, or a board in the
hand of a robot whose target rides on it."""

from __future__ import annotations

import logging

import numpy as np
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.model.robot import Robot, camera_pose
from pinocal.simulation.camera import Plate, Visibility, count_views, random_configurations
from pinocal.simulation.hand_target import place_target

log = logging.getLogger(__name__)


def place_plate(robot: Robot, rng: np.random.Generator, samples: int = 20000) -> Plate:
    """A plate that random configurations see most often: on the base plane (z up) if any sees
    one there, else above or below it, or where the camera looks, whichever is seen more.

    The fallbacks serve small arms (so101's camera never looks down from 0.3 m above the base
    plane) and chains whose camera never looks down (pendulums): plates facing the camera 0.6 m
    along its optical axis in sampled configurations. A target that rides on the robot (two
    chains) is a board in its link instead (:func:`pinocal.simulation.hand_target.place_target`).
    """
    if robot.target_frame is not None:
        return place_target(robot, rng)
    data = robot.model.createData()
    poses = [camera_pose(robot, data, q) for q in random_configurations(robot, rng, samples)]
    oMts = np.array([T.homogeneous for T in poses])
    reach = float(np.max(np.linalg.norm(oMts[:, :2, 3], axis=1)))
    fractions = (0.3, 0.4, 0.5, 0.6, 0.7)
    base = [Plate(pin.SE3(np.eye(3), np.array([f * reach, 0.0, 0.0]))) for f in fractions]
    heights = (-0.6, -0.4, -0.2, 0.2, 0.4)
    raised = [
        Plate(pin.SE3(np.eye(3), np.array([f * reach, 0.0, h]))) for h in heights for f in fractions
    ]
    flip = pin.SE3(pin.utils.rotate("x", np.pi), np.array([0.0, 0.0, 0.6]))
    facing = [Plate(poses[k] * flip) for k in range(0, samples, max(1, samples // 200))]
    best, seen = None, 0
    for candidates in (base, raised + facing):
        counts = [count_views(oMts, plate, Visibility()) for plate in candidates]
        k = int(np.argmax(counts))
        if counts[k] > 0:
            best, seen = candidates[k], counts[k]
            break
    if best is None:
        raise InvalidInput(
            "found no plate position that the camera sees; "
            "give one with --plate x,y,z,roll,pitch,yaw"
        )
    log.info(
        "plate at %s, seen in %d of %d random configurations", best.oMc.translation, seen, samples
    )
    return best
