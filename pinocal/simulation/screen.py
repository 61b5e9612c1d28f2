"""Screening many random draws at once for a camera that may see the plate.

Most random configurations do not see the plate (about 1 in 200 of the UR5's do), so testing each
draw with Pinocchio's forward kinematics costs far more than the configurations kept. The screen
computes the camera poses of a whole batch of draws with the batched kinematics of
:mod:`pinocal.model.batch` and keeps those that pass the visibility limits widened by
:data:`SLACK`; each kept draw is then tested exactly as before (:func:`sees_plate` on Pinocchio's
pose), so the configurations found are the same. The widening makes the screen conservative: the
batched poses differ from Pinocchio's by rounding (~1e-15 m, rad), far below it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from pinocal.exceptions import InvalidInput
from pinocal.model.batch import Chain, Motions, camera_poses_batch
from pinocal.model.robot import Robot

if TYPE_CHECKING:
    from pinocal.simulation.camera import Plate, Visibility

#: How far the screen widens the visibility limits [m for distances, rad for angles].
SLACK = 1e-6


@dataclass(frozen=True)
class ViewScreen:
    """A robot's chain and placements, ready to pose batches of configurations.

    Attributes:
        chain: The joints from the base to the camera.
        joints: Joint placements in their parents, shape (1, njoints - 1, 4, 4) [m].
        camera: Camera placement in its parent joint, shape (1, 4, 4) [m].
    """

    chain: Chain
    joints: np.ndarray
    camera: np.ndarray

    @classmethod
    def of(cls, robot: Robot) -> ViewScreen | None:
        """The screen of ``robot``; None where the batched kinematics do not apply (a camera
        posed in a target frame on the robot, a joint other than a 1-DoF one, no joint)."""
        if robot.target_frame is not None:
            return None
        try:
            chain = Chain.of(robot)
        except InvalidInput:
            return None
        if not chain.joints:  # a camera on the base: nothing to screen
            return None
        model = robot.model
        joints = np.array([M.homogeneous for M in model.jointPlacements[1:]])
        camera = model.frames[robot.camera_frame_id].placement.homogeneous
        return cls(chain, joints[None], camera[None])

    def may_see(self, qs: npt.ArrayLike, plate: Plate, visibility: Visibility) -> np.ndarray:
        """Whether each configuration of qs, shape (N, nq), may see the plate: every one that
        :func:`sees_plate` accepts, and a few near the limits that it does not; shape (N,)."""
        motions = _motions(self.chain, np.asarray(qs, dtype=float))
        oMts = camera_poses_batch(self.chain, self.joints, self.camera, motions)[0]
        R, t = oMts[:, :, :3], oMts[:, :, 3]
        centre = np.einsum("sji,sj->si", R, plate.oMc.translation - t)  # R^T (t_c - t)
        distance = np.sqrt(np.einsum("si,si->s", centre, centre))
        near = (distance >= visibility.min_distance - SLACK) & (
            distance <= visibility.max_distance + SLACK
        )
        # the angles' limits as cosines (arccos decreases): view <= max <=> cos view >= cos max
        view = centre[:, 2] >= distance * np.cos(min(visibility.max_view_angle + SLACK, np.pi))
        cos_tilt = -(R[:, :, 2] @ plate.oMc.rotation[:, 2])  # plate normal vs -z_t
        tilt = cos_tilt >= np.cos(min(visibility.max_tilt + SLACK, np.pi))
        return near & view & tilt


def _motions(chain: Chain, qs: np.ndarray) -> Motions:
    """:meth:`Motions.of`, with the cosines and sines of all joints taken in one call each, once
    per configuration (not once per row of its pose), and no complex temporaries."""
    columns = list(chain.q_index)
    angles = qs[:, columns].T  # (joints, N): q [rad or m], a continuous joint's cos
    cos, sin = np.cos(angles), np.sin(angles)
    if any(chain.unbounded):  # q = (cos, sin) already
        unbounded = np.array(chain.unbounded)[:, None]
        cos = np.where(unbounded, angles, cos)
        sines = [c + 1 if u else c for c, u in zip(columns, chain.unbounded, strict=True)]
        sin = np.where(unbounded, qs[:, sines].T, sin)
    turns = np.empty(angles.shape, dtype=complex)  # cos q - i sin q
    turns.real, turns.imag = cos, -sin
    turns, slides = np.repeat(turns, 3, axis=1), np.repeat(angles, 3, axis=1)
    kinds = zip(turns, slides, chain.revolute, strict=True)
    return Motions(len(qs), tuple(turn if revolute else q for turn, q, revolute in kinds))
