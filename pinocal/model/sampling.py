"""Random joint configurations within a robot's limits (continuous joints in [-pi, pi]).

Used by the fit's reference identifiability (a well-spread set of configurations) and by the
simulation (:mod:`pinocal.simulation.camera` re-exports these names).

The samplers that keep some draws and reject others draw in batches (:class:`AngleBatch`): one
call of the generator for thousands of configurations instead of one each. A batch holds the same
numbers as as many single draws, and gives back the draws it did not use, so that what is drawn
after it (the noise) is what it was with one draw at a time.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pinocal.model.robot import Robot, configuration_from_angles, joint_limits


def random_configuration(robot: Robot, rng: np.random.Generator) -> np.ndarray:
    """A configuration q (nq,) with joint values uniform within the limits.

    A continuous joint, whose limits are infinite, turns uniformly in [-pi, pi] [rad].
    """
    return configuration_from_angles(robot, rng.uniform(*sampling_limits(robot)))


def random_configurations(robot: Robot, rng: np.random.Generator, n: int) -> np.ndarray:
    """n configurations as n calls of :func:`random_configuration` give them, shape (n, nq)."""
    angles = rng.uniform(*sampling_limits(robot), size=(n, robot.model.nv))
    if not any(unbounded for _, _, unbounded in robot.joint_columns):  # q is the angles, copied
        return configuration_from_angles(robot, angles)
    # a continuous joint's cos and sin one configuration at a time, as random_configuration
    return np.array([configuration_from_angles(robot, a) for a in angles]).reshape(
        n, robot.model.nq
    )


def sampling_limits(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """The joint limits configurations are drawn within: a continuous joint's are [-pi, pi]."""
    lower, upper = joint_limits(robot)
    unbounded = np.isinf(lower) | np.isinf(upper)
    return np.where(unbounded, -np.pi, lower), np.where(unbounded, np.pi, upper)


@dataclass(frozen=True)
class AngleBatch:
    """``len(angles)`` draws of joint values, the numbers that as many calls of
    ``rng.uniform(low, high)`` (:func:`random_configuration`) draw, one row each.

    Attributes:
        angles: The draws, shape (count, nv) [rad or m].
        low, high: The limits they were drawn within, shape (nv,) [rad or m].
        state: The generator's state before the batch.
    """

    angles: np.ndarray
    low: np.ndarray
    high: np.ndarray
    state: Mapping[str, Any]

    @classmethod
    def draw(
        cls, rng: np.random.Generator, low: np.ndarray, high: np.ndarray, count: int
    ) -> AngleBatch:
        """``count`` draws within [low, high] (:func:`sampling_limits`)."""
        state = rng.bit_generator.state
        return cls(rng.uniform(low, high, size=(count, len(low))), low, high, state)

    def keep(self, rng: np.random.Generator, k: int) -> None:
        """Leave ``rng`` (the generator that drew the batch, not used since) as if only the
        first ``k`` rows had been drawn."""
        rng.bit_generator.state = self.state
        rng.uniform(self.low, self.high, size=(k, len(self.low)))
