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
from pinocal.simulation.camera import NoiseModel, pose_noise, random_configurations, shifted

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
    qs = np.asarray(qs, dtype=float)
    if observation == "point-in-tracker":
        points = np.asarray(markers)
        shocks = rng.normal(0.0, noise.sigma_position, (len(qs), repetitions, len(points), 3))
        return [_points(camera_pose(true_robot, data, q), frame, points, shock)
                for q, shock in zip(qs, shocks, strict=True)]  # fmt: skip
    shocks = pose_noise(noise, rng, (len(qs), repetitions))  # all drawn at once, in order
    out = []
    for q, shock in zip(qs, shocks, strict=True):
        T = camera_pose(true_robot, data, q)
        measured = T.actInv(frame) if observation == "target-in-camera" else frame.actInv(T)
        out.append([shifted(measured, s) for s in shock])
    return out


def _points(oMf: pin.SE3, frame: pin.SE3, markers: np.ndarray, shock: np.ndarray) -> list:
    """The (marker id, xyz) rows of one configuration: each marker's position in the tracker
    [m] plus its noise, shock[r, i] (repetitions, K, 3) [m], repetition by repetition."""
    exact = [frame.actInv(oMf.act(p)) for p in markers]
    return [(i, x + shock[r, i]) for r in range(len(shock)) for i, x in enumerate(exact)]
