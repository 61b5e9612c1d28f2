"""Simulated hand-eye calibration: the plate, visible configurations, and the camera's noise."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.model.robot import Robot, camera_pose, configuration_from_angles
from pinocal.model.sampling import (  # noqa: F401 (re-exported: simulation's own names)
    AngleBatch,
    random_configuration,
    random_configurations,
    sampling_limits,
)
from pinocal.model.two_chains import relative_jacobian
from pinocal.observations.measurements import Measurements, average_poses
from pinocal.observations.noise import NoiseModel

if TYPE_CHECKING:
    from pinocal.progress import Progress

#: Configurations drawn at a time by the samplers (:class:`AngleBatch`).
DRAWS = 4096


def _holes() -> np.ndarray:
    return np.array([[0.1, 0.1, 0], [-0.1, 0.1, 0], [-0.1, -0.1, 0], [0.1, -0.1, 0]])


@dataclass(frozen=True)
class Plate:
    """The calibration plate.

    Attributes:
        oMc: Plate pose in the robot base [m] (unknown to the solvers).
        holes: Hole centres in the plate frame, shape (4, 3) [m].
        size: Edge length of the square plate [m].
    """

    oMc: pin.SE3 = field(default_factory=lambda: pin.SE3(np.eye(3), np.array([1.6, 0, 0])))
    holes: np.ndarray = field(default_factory=_holes)
    size: float = 0.3


@dataclass(frozen=True)
class Visibility:
    """When the camera sees the plate, and how far from singular a configuration must be.

    Attributes:
        min_distance, max_distance: Camera-to-plate distance range [m].
        max_view_angle: Plate centre's angle from the optical axis z_t [rad].
        max_tilt: Angle between the plate normal and -z_t [rad].
        min_singular_value: Smallest singular value of the camera's 6 x nq Jacobian.
    """

    min_distance: float = 0.3
    max_distance: float = 1.5
    max_view_angle: float = np.deg2rad(25.0)
    max_tilt: float = np.deg2rad(60.0)
    min_singular_value: float = 0.05


def sees_plate(oMt: pin.SE3, plate: Plate, visibility: Visibility) -> bool:
    """Whether the camera at oMt sees the plate within the visibility limits."""
    tMc = oMt.actInv(plate.oMc)
    centre = tMc.translation
    distance = np.linalg.norm(centre)
    if not visibility.min_distance <= distance <= visibility.max_distance:
        return False
    view = np.arccos(np.clip(centre[2] / distance, -1, 1))
    tilt = np.arccos(np.clip(-tMc.rotation[2, 2], -1, 1))  # plate normal vs -z_t
    return bool(view <= visibility.max_view_angle and tilt <= visibility.max_tilt)


def count_views(oMts: npt.ArrayLike, plate: Plate, visibility: Visibility) -> int:
    """How many of the camera poses oMts, shape (S, 4, 4) [m], see the plate (as sees_plate)."""
    oMts = np.asarray(oMts, dtype=float)
    R, t = oMts[:, :3, :3], oMts[:, :3, 3]
    centre = np.einsum("sji,sj->si", R, plate.oMc.translation - t)  # R^T (t_c - t)
    distance = np.linalg.norm(centre, axis=1)
    near = (distance >= visibility.min_distance) & (distance <= visibility.max_distance)
    cos_view = centre[:, 2] / np.where(distance > 0, distance, 1.0)
    cos_tilt = -(R[:, :, 2] @ plate.oMc.rotation[:, 2])  # plate normal vs -z_t
    view = np.arccos(np.clip(cos_view, -1, 1)) <= visibility.max_view_angle
    tilt = np.arccos(np.clip(cos_tilt, -1, 1)) <= visibility.max_tilt
    return int(np.count_nonzero(near & view & tilt))


def far_from_singular(robot: Robot, data: pin.Data, q: np.ndarray, threshold: float) -> bool:
    """Whether the smallest singular value of the camera Jacobian exceeds ``threshold`` (for two
    chains, of the camera's pose in the target frame)."""
    if robot.target_frame_id is not None:
        J = relative_jacobian(robot.model, data, robot.camera_frame_id, robot.target_frame_id, q)
    else:
        J = pin.computeFrameJacobian(robot.model, data, q, robot.camera_frame_id, pin.LOCAL)
    return bool(np.linalg.svd(J, compute_uv=False)[-1] > threshold)


def sample_calibration_configurations(
    robot: Robot,
    plate: Plate,
    n: int,
    rng: np.random.Generator,
    visibility: Visibility = Visibility(),
    max_tries: int = 2_000_000,
    accept: Callable[[pin.SE3], bool] | None = None,
    free: Callable[[np.ndarray], bool] | None = None,
    progress: Progress | None = None,
) -> np.ndarray:
    """n random configurations from which the camera sees the plate, shape (n, nq).

    Args:
        robot: The robot whose camera looks.
        plate: The plate it must see.
        n: How many configurations.
        rng: Random generator.
        visibility: Distance and angle limits.
        max_tries: Configurations drawn at most.
        accept: A further test of the camera pose oMc [m] (e.g. the whole target inside the
            image, :func:`pinocal.simulation.pixels.board_in_image`).
        free: A test of the configuration q (nq,), e.g. free of self-collision
            (:class:`pinocal.plan.self_collision.SelfCollision`); None accepts all.
        progress: A bar of n steps, advanced as configurations are found.

    Raises:
        InvalidInput: If fewer than n were found in ``max_tries`` samples.
    """
    from pinocal.simulation.screen import ViewScreen  # the batched kinematics, when used

    data = robot.model.createData()
    found: list[np.ndarray] = []
    low, high = sampling_limits(robot)  # random_configuration's draw, its limits found once
    screen = ViewScreen.of(robot)
    tries = 0
    while tries < max_tries:
        batch, before = AngleBatch.draw(rng, low, high, min(DRAWS, max_tries - tries)), len(found)
        candidates = np.arange(len(batch.angles))  # every draw, or the few the screen passes
        if screen is not None:
            qs = configuration_from_angles(robot, batch.angles)
            candidates = np.flatnonzero(screen.may_see(qs, plate, visibility))
        for k in candidates:
            q = configuration_from_angles(robot, batch.angles[k])
            if _usable(robot, data, q, plate, visibility, accept, free):
                found.append(q)
                if len(found) == n:
                    batch.keep(rng, k + 1)
                    return np.array(found)
        tries += len(batch.angles)
        if progress is not None:
            progress.update(len(found) - before)
    raise InvalidInput(
        f"found only {len(found)} of {n} configurations that see the plate in {max_tries} tries; "
        "move the plate or relax the visibility limits"
    )


def _usable(
    robot: Robot,
    data: pin.Data,
    q: np.ndarray,
    plate: Plate,
    visibility: Visibility,
    accept: Callable[[pin.SE3], bool] | None,
    free: Callable[[np.ndarray], bool] | None,
) -> bool:
    """Whether the camera sees the plate from q, far from a singularity, and q passes ``accept``
    and ``free`` (:func:`sample_calibration_configurations`'s tests, in that order)."""
    oMc = camera_pose(robot, data, q)
    return (
        sees_plate(oMc, plate, visibility)
        and far_from_singular(robot, data, q, visibility.min_singular_value)
        and (accept is None or accept(oMc))
        and (free is None or free(q))
    )


def sample_reference_configurations(
    robot: Robot, n: int, rng: np.random.Generator, min_singular_value: float = 0.05
) -> np.ndarray:
    """n random non-singular configurations over the whole joint range, shape (n, nq)."""
    data = robot.model.createData()
    found: list[np.ndarray] = []
    low, high = sampling_limits(robot)
    while len(found) < n:
        batch = AngleBatch.draw(rng, low, high, DRAWS)
        for k, angles in enumerate(batch.angles):
            q = configuration_from_angles(robot, angles)
            if far_from_singular(robot, data, q, min_singular_value):
                found.append(q)
                if len(found) == n:
                    batch.keep(rng, k + 1)
                    break
    return np.array(found)


def noisy(tMc: pin.SE3, noise: NoiseModel, rng: np.random.Generator) -> pin.SE3:
    """tMc with Gaussian noise added to its (x, y, z, roll, pitch, yaw)."""
    return shifted(tMc, pose_noise(noise, rng))


def pose_noise(
    noise: NoiseModel, rng: np.random.Generator, shape: tuple[int, ...] = ()
) -> np.ndarray:
    """The noise of as many calls of :func:`noisy` as ``shape`` holds (e.g. (N, repetitions)),
    the same numbers in the same order: each one's position noise [m], then its rpy noise [rad];
    shape (*shape, 2, 3)."""
    scale = np.array([[noise.sigma_position], [noise.sigma_angle]])
    return rng.normal(0.0, scale, size=(*shape, 2, 3))


def shifted(tMc: pin.SE3, shock: np.ndarray) -> pin.SE3:
    """tMc with ``shock`` (2, 3) added: to its (x, y, z) [m], and to its (roll, pitch, yaw)
    [rad]."""
    xyz = tMc.translation + shock[0]
    rpy = pin.rpy.matrixToRpy(tMc.rotation) + shock[1]
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), xyz)


def simulate_raw(
    true_robot: Robot,
    plate: Plate,
    qs: npt.ArrayLike,
    rng: np.random.Generator,
    noise: NoiseModel = NoiseModel(),
    repetitions: int = 1,
) -> list[list[pin.SE3]]:
    """Every noisy measurement of tMc: ``repetitions`` per configuration of the true robot."""
    if repetitions < 1:
        raise InvalidInput(f"repetitions must be at least 1, got {repetitions}")
    data = true_robot.model.createData()
    qs = np.asarray(qs, dtype=float)
    shocks = pose_noise(noise, rng, (len(qs), repetitions))  # all drawn at once, in order
    out = []
    for q, shock in zip(qs, shocks, strict=True):
        tMc = camera_pose(true_robot, data, q).actInv(plate.oMc)
        out.append([shifted(tMc, s) for s in shock])
    return out


def simulate_measurements(
    true_robot: Robot,
    plate: Plate,
    qs: npt.ArrayLike,
    rng: np.random.Generator,
    noise: NoiseModel = NoiseModel(),
    repetitions: int = 1,
) -> Measurements:
    """Measurements of the true robot, each the SE(3) mean of ``repetitions`` noisy ones."""
    qs = np.asarray(qs, dtype=float)
    raw = simulate_raw(true_robot, plate, qs, rng, noise, repetitions)
    tMc = np.array([average_poses(group).homogeneous for group in raw])
    counts = np.full(len(qs), repetitions)
    return Measurements(qs, tMc, counts, true_robot.joint_names)
