"""Simulated sensors of every observation kind, with the noise in the sensor's own frame.

- ``target-in-camera``: the camera reports tMc = oMf^-1 oMt with noise on its (x, y, z, rpy);
- ``tool-in-tracker``: the tracker reports wMf = oMw^-1 oMf with noise on its (x, y, z, rpy),
  i.e. in the tracker frame;
- ``point-in-tracker``: the tracker reports each marker's oMw^-1 oMf p_i with Gaussian noise on
  each tracker coordinate.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.model.robot import Robot, camera_pose
from pinocal.simulation.camera import NoiseModel, noisy, random_configurations

KINDS = ("target-in-camera", "tool-in-tracker", "point-in-tracker")


def default_tracker(robot: Robot, rng: np.random.Generator, samples: int = 2000) -> pin.SE3:
    """A tracker in front of the arm, 1.5 reach away at mid height, its z axis towards the base."""
    data = robot.model.createData()
    poses = [camera_pose(robot, data, q) for q in random_configurations(robot, rng, samples)]
    reach = max(np.linalg.norm(T.translation) for T in poses)
    position = np.array([1.5 * reach + 0.5, 0.0, 0.5 * reach])
    z = -position / np.linalg.norm(position)
    x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    return pin.SE3(np.column_stack([x, np.cross(z, x), z]), position)


def random_markers(n: int, rng: np.random.Generator, radius: float = 0.08) -> np.ndarray:
    """n marker positions in the measured frame, uniform in a cube of half-width radius [m]."""
    if n < 1:
        raise InvalidInput(f"--n-markers must be at least 1, got {n}")
    return rng.uniform(-radius, radius, (n, 3))


def simulate_sensor(
    observation: str,
    true_robot: Robot,
    qs: npt.ArrayLike,
    frame: pin.SE3,
    rng: np.random.Generator,
    noise: NoiseModel = NoiseModel(),
    repetitions: int = 1,
    markers: np.ndarray | None = None,
) -> list[list]:
    """Every raw noisy measurement, ``repetitions`` per configuration of the true robot.

    Args:
        observation: The kind (:data:`KINDS`).
        true_robot: The robot with its true geometry.
        qs: Configurations, shape (N, nq).
        frame: The fixed frame in the base: target pose oMt, or tracker pose oMw [m].
        rng: Random generator.
        noise: Sensor noise (sigma_position per coordinate [m], sigma_angle per rpy angle [rad]).
        repetitions: Measurements per configuration.
        markers: Marker positions in the measured frame, shape (K, 3) [m] (point kind).

    Returns:
        Per configuration, a list of SE3 (pose kinds) or of (marker id, xyz) (point kind).
    """
    if observation not in KINDS:
        raise InvalidName("observation kind", observation, KINDS)
    if repetitions < 1:
        raise InvalidInput(f"repetitions must be at least 1, got {repetitions}")
    data = true_robot.model.createData()
    out = []
    for q in np.asarray(qs, dtype=float):
        T = camera_pose(true_robot, data, q)
        if observation == "target-in-camera":
            out.append([noisy(T.actInv(frame), noise, rng) for _ in range(repetitions)])
        elif observation == "tool-in-tracker":
            out.append([noisy(frame.actInv(T), noise, rng) for _ in range(repetitions)])
        else:
            exact = [frame.actInv(T.act(p)) for p in np.asarray(markers)]
            out.append(
                [
                    (i, x + rng.normal(0.0, noise.sigma_position, 3))
                    for _ in range(repetitions)
                    for i, x in enumerate(exact)
                ]
            )
    return out
