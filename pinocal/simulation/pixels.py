"""Simulated pixel detections of a target seen by the camera of a (true) robot."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.model.robot import Robot, camera_pose
from pinocal.observations.pixels import PixelNuisance, Pixels
from pinocal.vision.intrinsics import Intrinsics
from pinocal.vision.pixelfile import PixelMeasurements
from pinocal.vision.projection import project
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


def board_edge(target: Target) -> np.ndarray:
    """The points that must be in view for the whole board to be seen, (K, 3) [m], target frame.

    The edge of the drawn board, white border included (:func:`pinocal.vision.render.outline`),
    for a target that can be drawn; its points for one of explicit points.
    """
    from pinocal.vision.render import outline, texture

    try:
        return outline(texture(target))
    except InvalidInput:  # explicit points: nothing drawn around them
        return target.points


def board_in_image(
    intrinsics: Intrinsics, cMt: pin.SE3, edge: npt.ArrayLike, margin_px: float = 20.0
) -> bool:
    """Whether the whole board is in front of the camera, at least ``margin_px`` inside the image.

    Args:
        intrinsics: The camera, with its image size [px].
        cMt: Target pose in the camera's optical frame [m].
        edge: The board's :func:`board_edge`, (K, 3) [m] in the target frame.
        margin_px: Smallest distance of the board's image from the image border [px].

    Raises:
        InvalidInput: Intrinsics without the image size.
    """
    w, h = intrinsics.width, intrinsics.height
    if w <= 0 or h <= 0:
        raise InvalidInput(
            "the board-in-image test needs the image size (image_width, image_height)"
        )
    X = np.asarray(edge, dtype=float) @ cMt.rotation.T + cMt.translation
    if X[:, 2].min() <= 1e-3:
        return False
    # Beyond the image corners' field of view the lens polynomial can fold far points back into
    # the image: compare normalised radii with the corners' first.
    xy = X[:, :2] / X[:, 2:]
    if (np.hypot(xy[:, 0], xy[:, 1]) > _field_radius(intrinsics)).any():
        return False
    uv = project(intrinsics, X)
    lo, hi = margin_px - 0.5, np.array([w, h]) - 0.5 - margin_px
    return bool(np.isfinite(uv).all() and (uv >= lo).all() and (uv <= hi).all())


def corner_angle(intrinsics: Intrinsics, cMt: pin.SE3, points: npt.ArrayLike, step: float) -> float:
    """The smallest angle between the images of the board's x and y axes at ``points`` [deg].

    90 for a board seen face on; a board seen very obliquely has squares drawn as thin rhombi
    (OpenCV's chessboard detector fails on them below about 35 deg).

    Args:
        intrinsics: The camera.
        cMt: Target pose in the camera's optical frame [m].
        points: Board points in the target frame, (K, 3) [m].
        step: Length of the axis steps [m] (a square).
    """
    P = np.asarray(points, dtype=float)
    X = [(P + d) @ cMt.rotation.T + cMt.translation for d in (0.0, [step, 0, 0], [0, step, 0])]
    if min(float(x[:, 2].min()) for x in X) <= 1e-3:
        return 0.0
    uv0, ux, uy = (project(intrinsics, x) for x in X)
    a, b = ux - uv0, uy - uv0
    cos = np.abs((a * b).sum(axis=1)) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    return float(np.degrees(np.arccos(np.clip(cos, 0.0, 1.0))).min())


def detectable_view(
    target: Target,
    intrinsics: Intrinsics,
    oMt: pin.SE3,
    margin_px: float = 20.0,
    min_corner_angle_deg: float = 40.0,
) -> Callable[[pin.SE3], bool]:
    """A test of camera poses oMc: the whole board in the image and not seen too obliquely.

    Args:
        target: The target.
        intrinsics: The camera, with its image size [px].
        oMt: Target pose in the base [m].
        margin_px: Smallest distance of the board's image from the image border [px]
            (:func:`board_in_image`).
        min_corner_angle_deg: Smallest :func:`corner_angle` [deg].

    Raises:
        InvalidInput: Negative margin, an angle outside [0, 90), intrinsics without image size.
    """
    if margin_px < 0:
        raise InvalidInput(f"margin_px must be >= 0, got {margin_px}")
    if not 0 <= min_corner_angle_deg < 90:
        raise InvalidInput(f"min_corner_angle_deg must be in [0, 90), got {min_corner_angle_deg}")
    if intrinsics.width <= 0 or intrinsics.height <= 0:
        raise InvalidInput(
            "the board-in-image test needs the image size (image_width, image_height)"
        )
    edge = board_edge(target)
    step = target.square if target.square > 0 else 0.01

    def test(oMc: pin.SE3) -> bool:
        cMt = oMc.actInv(oMt)
        return board_in_image(intrinsics, cMt, edge, margin_px) and (
            min_corner_angle_deg == 0
            or corner_angle(intrinsics, cMt, target.points, step) >= min_corner_angle_deg
        )

    return test


def _field_radius(intrinsics: Intrinsics) -> float:
    """The largest normalised (undistorted) radius of the image corners."""
    import cv2

    w, h = intrinsics.width, intrinsics.height
    corners = np.array([[[-0.5, -0.5]], [[w - 0.5, -0.5]], [[-0.5, h - 0.5]], [[w - 0.5, h - 0.5]]])
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)
    xy = cv2.undistortPoints(
        corners, intrinsics.K, intrinsics.dist, R=np.eye(3), P=np.eye(3), criteria=criteria
    ).reshape(-1, 2)
    return float(np.hypot(xy[:, 0], xy[:, 1]).max())


def simulate_pixels(
    true_robot: Robot,
    oMt: pin.SE3,
    target: Target,
    intrinsics: Intrinsics,
    qs: npt.ArrayLike,
    rng: np.random.Generator,
    sigma_px: float = 0.0,
    true_intrinsics: Intrinsics | None = None,
    repetitions: int = 1,
) -> PixelMeasurements:
    """Detections of the target points in view at each configuration of the true robot.

    Args:
        true_robot: The robot whose camera takes the images.
        oMt: Target pose in the base [m].
        target: The target.
        intrinsics: The nominal intrinsics the measurements carry.
        qs: Configurations, shape (N, nq).
        rng: Random generator of the pixel noise.
        sigma_px: Gaussian noise on each pixel coordinate of one detection [px].
        true_intrinsics: The camera's real intrinsics (default: ``intrinsics``).
        repetitions: Independent detections averaged into each entry.

    Raises:
        InvalidInput: Negative noise, fewer than one repetition.
    """
    exact = exact_pixels(true_robot, oMt, target, intrinsics, qs, true_intrinsics)
    detections = noisy_detections(exact.uv, rng, sigma_px, repetitions)
    return replace(
        exact, uv=detections.mean(axis=0), repetitions=np.full(len(exact.uv), repetitions)
    )


def exact_pixels(
    true_robot: Robot,
    oMt: pin.SE3,
    target: Target,
    intrinsics: Intrinsics,
    qs: npt.ArrayLike,
    true_intrinsics: Intrinsics | None = None,
) -> PixelMeasurements:
    """The noise-free image positions of the target points in view (see :func:`simulate_pixels`)."""
    qs = np.asarray(qs, dtype=float)
    data = true_robot.model.createData()
    poses = [camera_pose(true_robot, data, q) for q in qs]
    kind = Pixels(empty_measurements(target, intrinsics, true_robot.joint_names))
    truth = PixelNuisance(oMt, intrinsics=true_intrinsics or intrinsics)
    return kind.measure(qs, poses, truth)


def noisy_detections(
    uv: npt.ArrayLike, rng: np.random.Generator, sigma_px: float, repetitions: int = 1
) -> np.ndarray:
    """``repetitions`` independent noisy detections of exact pixels uv (M, 2): (R, M, 2) [px].

    Raises:
        InvalidInput: Negative noise, fewer than one repetition.
    """
    if sigma_px < 0:
        raise InvalidInput(f"sigma_px must be >= 0, got {sigma_px}")
    if repetitions < 1:
        raise InvalidInput(f"repetitions must be at least 1, got {repetitions}")
    uv = np.asarray(uv, dtype=float)
    shape = (repetitions, *uv.shape)
    if sigma_px == 0:
        return np.broadcast_to(uv, shape).copy()
    return uv + rng.normal(0.0, sigma_px, shape)
