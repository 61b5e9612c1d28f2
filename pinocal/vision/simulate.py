"""Simulated pixel detections of a target seen by the camera of a (true) robot."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.model.robot import Robot, camera_pose
from pinocal.vision.intrinsics import Intrinsics
from pinocal.vision.pixelfile import PixelMeasurements
from pinocal.vision.targets import Target


def centred(target: Target, oMp: pin.SE3) -> pin.SE3:
    """The pose oMt of ``target`` centred on a plate at oMp (same axes, z out of the plate)."""
    centre = 0.5 * (target.points.min(axis=0) + target.points.max(axis=0))
    return oMp * pin.SE3(np.eye(3), -centre)


def empty_measurements(
    target: Target, intrinsics: Intrinsics, joint_names: tuple[str, ...] = ()
) -> PixelMeasurements:
    """Pixel measurements with no configuration, to build a kind that :meth:`measure` s."""
    empty = np.zeros(0, dtype=int)
    return PixelMeasurements(
        np.zeros((0, 0)), empty, empty, np.zeros((0, 2)), empty, target, intrinsics, joint_names
    )


def simulate_pixels(
    true_robot: Robot,
    oMt: pin.SE3,
    target: Target,
    intrinsics: Intrinsics,
    qs: npt.ArrayLike,
    rng: np.random.Generator,
    sigma_px: float = 0.0,
    true_intrinsics: Intrinsics | None = None,
) -> PixelMeasurements:
    """Detections of the target points in view at each configuration of the true robot.

    Args:
        true_robot: The robot whose camera takes the images.
        oMt: Target pose in the base [m].
        target: The target.
        intrinsics: The nominal intrinsics the measurements carry.
        qs: Configurations, shape (N, nq).
        rng: Random generator of the pixel noise.
        sigma_px: Gaussian noise on each pixel coordinate [px].
        true_intrinsics: The camera's real intrinsics (default: ``intrinsics``).

    Raises:
        InvalidInput: Negative noise.
    """
    from pinocal.observations.pixels import PixelNuisance, Pixels

    if sigma_px < 0:
        raise InvalidInput(f"sigma_px must be >= 0, got {sigma_px}")
    qs = np.asarray(qs, dtype=float)
    data = true_robot.model.createData()
    poses = [camera_pose(true_robot, data, q) for q in qs]
    kind = Pixels(empty_measurements(target, intrinsics, true_robot.joint_names))
    truth = PixelNuisance(oMt, intrinsics=true_intrinsics or intrinsics)
    m = kind.measure(qs, poses, truth)
    if sigma_px > 0:
        m = replace(m, uv=m.uv + rng.normal(0.0, sigma_px, m.uv.shape))
    return m
