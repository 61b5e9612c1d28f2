"""Self-collision of a robot whose target rides on it (two chains): the arm holding the board must
not pass through the torso or the head.

The robot's own collision geometry (:class:`pinocal.plan.candidates.CollisionChecker`, its SRDF's
disabled pairs) without the world's floor and target box: the target moves with the hand. Without
an SRDF, pairs in collision at the neutral configuration or in nearly all (:data:`ALWAYS`) of
:data:`SAMPLES` random ones are taken to be touching by design (overlapping meshes of links bolted
together, a wrist's sensor inside its link) and are not checked, as a setup assistant would
disable them; pairs of adjacent links are skipped as in the checker.
"""

from __future__ import annotations

import logging

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.model.robot import Robot
from pinocal.plan.candidates import CAMERA_KIND, CollisionChecker, Setup
from pinocal.simulation.camera import random_configuration

log = logging.getLogger(__name__)
#: Random configurations drawn to find the pairs in contact by design (without an SRDF).
SAMPLES = 100
#: Share of those configurations in which a pair collides for it to be in contact by design.
ALWAYS = 0.95


class SelfCollision(CollisionChecker):
    """The robot's collisions with itself only (see the module docstring)."""

    def __init__(self, robot: Robot, rng: np.random.Generator):
        """Build the checker; ``rng`` draws the configurations that find the pairs in contact by
        design when the robot has no SRDF."""
        super().__init__(robot, Setup(CAMERA_KIND, pin.SE3.Identity(), floor=None))
        if self.n_geometries and self.srdf is None:
            self._drop_design_contacts(rng)

    def _environment_pairs(self) -> None:
        """No floor and no target box in the world."""

    def _colliding(self, q: np.ndarray) -> np.ndarray:
        """Whether each collision pair collides at q, shape (n_pairs,) bool."""
        pin.computeCollisions(self.model, self.data, self.geom, self.geom_data, q, False)
        return np.array([r.isCollision() for r in self.geom_data.collisionResults], dtype=bool)

    def _drop_design_contacts(self, rng: np.random.Generator) -> None:
        share = np.mean(
            [self._colliding(random_configuration(self.robot, rng)) for _ in range(SAMPLES)], axis=0
        )
        touching = self._colliding(pin.neutral(self.model)) | (share >= ALWAYS)
        pairs = [  # copies: the vector hands out references, which removal shifts
            pin.CollisionPair(
                self.geom.collisionPairs[int(k)].first, self.geom.collisionPairs[int(k)].second
            )
            for k in np.flatnonzero(touching)
        ]
        for pair in pairs:
            self.geom.removeCollisionPair(pair)
        self.geom_data = self.geom.createData()
        self.n_pairs = len(self.geom.collisionPairs)
        log.info(
            "%s has no SRDF: %d pairs in contact by design (at the neutral configuration or in "
            "%d%% of %d random ones) not checked",
            self.robot.name,
            len(pairs),
            round(100 * ALWAYS),
            SAMPLES,
        )

    def free(self, q: npt.ArrayLike) -> bool:
        """Whether configuration q (nq,) is free of self-collision (True without geometry)."""
        if not self.n_geometries:
            return True
        return not pin.computeCollisions(
            self.model, self.data, self.geom, self.geom_data, np.asarray(q, dtype=float), True
        )


def collision_checker(robot: Robot, setup: Setup, rng: np.random.Generator) -> CollisionChecker:
    """What a plan checks: the robot, the floor and the target box in the world, or for a target
    that rides on the robot (two chains) the robot's collisions with itself."""
    if robot.target_frame is None:
        return CollisionChecker(robot, setup)
    return SelfCollision(robot, rng)
