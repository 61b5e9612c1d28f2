"""Random joint configurations within a robot's limits (continuous joints in [-pi, pi]).

Used by the fit's reference identifiability (a well-spread set of configurations) and by the
simulation (:mod:`pinocal.simulation.camera` re-exports these names).
"""

from __future__ import annotations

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
    return np.array([configuration_from_angles(robot, a) for a in angles]).reshape(n, -1)


def sampling_limits(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """The joint limits configurations are drawn within: a continuous joint's are [-pi, pi]."""
    lower, upper = joint_limits(robot)
    unbounded = np.isinf(lower) | np.isinf(upper)
    return np.where(unbounded, -np.pi, lower), np.where(unbounded, np.pi, upper)
