"""The ``pixels`` kind: a camera on the robot reports where the target's points fall in its image.

The measured frame f is the camera's optical frame (z forward, x right, y down in the image). The
target's points ``P_j`` (in the target frame, :mod:`pinocal.vision.targets`) are seen at pixels
``(u, v)_kj``; the target pose in the base ``oMt`` is the nuisance (6), and the intrinsics
(fx, fy, cx, cy, distortion) are further nuisance unknowns when ``estimate_intrinsics`` is set.
The error of an entry (k, j) is the reprojection error

    e = pi(K, d; oMf(q_k)^-1 · oMt · P_j) - (u, v)_kj    [px],

(:mod:`pinocal.vision.projection`), whitened by the detector's per-coordinate pixel noise. With
``X = oMf^-1 oMt P``, a change ``oMf <- oMf exp6(J dp)`` moves X by ``[-I, [X]x] J dp`` and
``oMt = oMt0 exp6(xi)`` moves it by ``R_f^T R_t [I, -[P]x] Jexp6(xi) dxi``.

Noise: :meth:`Pixels.noise_variances` reads its ``sigma_position`` argument as the pixel noise
sigma [px] of each coordinate (``sigma_angle`` is unused), so the uncertainty of a pixels problem
is computed with ``NoiseModel(sigma_position=sigma_px)``.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import NotIdentifiable
from pinocal.model.kinematics import PoseStack
from pinocal.model.lie import skew
from pinocal.observations.base import (
    AXES,
    NoiseBlocks,
    Nuisance,
    ObservationKind,
    frame_correction,
)
from pinocal.observations.measurements import average_poses
from pinocal.observations.words import WORDS, Words
from pinocal.vision.intrinsics import Intrinsics
from pinocal.vision.pixelfile import PixelMeasurements
from pinocal.vision.projection import project, project_with_jacobians

MIN_DEPTH = 1e-3  # [m] a point closer to the camera plane is not seen
# PnP's points must stand off one line by this fraction of their extent: SQPnP raised on ~25% of
# 5-point rows bent by 1e-3 of their length (0.3 px noise) and on none bent by 3e-3; a row of up
# to 20 corners and one corner of the next row stand off by 0.03 or more
MIN_PLANARITY = 1e-2

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PixelNuisance(Nuisance):
    """The target pose and the intrinsics to project with.

    Attributes:
        intrinsics: The camera's intrinsics (the nominal ones if not estimated).
    """

    intrinsics: Intrinsics | None = None


@dataclass(frozen=True)
class Pixels(ObservationKind):
    """Target points in the image of a camera on the robot (CSV ``point, u, v``)."""

    name: ClassVar[str] = "pixels"
    words: ClassVar[Words] = WORDS["pixels"]
    dim: ClassVar[int] = 2
    angular: ClassVar[tuple[bool, ...]] = (False, False)
    length_unit: ClassVar[str] = "px"
    measurements: PixelMeasurements

    @property
    def nuisance_names(self) -> tuple[str, ...]:
        target = tuple(f"target.{c}" for c in AXES)
        if not self.measurements.estimate_intrinsics:
            return target
        return target + tuple(f"intrinsics.{n}" for n in self.measurements.intrinsics.names)

    def reference(self, poses: Sequence[pin.SE3]) -> PixelNuisance:
        m = self.measurements
        oMts = [poses[k] * cMt for k, cMt in pnp_poses(m).items()]
        return PixelNuisance(average_poses(oMts), intrinsics=m.intrinsics)

    def nuisance(self, xi: npt.ArrayLike, reference: Nuisance) -> PixelNuisance:
        xi = np.asarray(xi, dtype=float)
        intrinsics = self.measurements.intrinsics
        if self.measurements.estimate_intrinsics:
            intrinsics = intrinsics.with_vector(intrinsics.vector() + xi[6:])
        return PixelNuisance(frame_correction(reference.frame, xi[:6]), intrinsics=intrinsics)

    def errors(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> np.ndarray:
        m = self.measurements
        X = camera_points(poses, nuisance.frame, m.config, m.points)
        return project(_intrinsics(nuisance), X) - m.uv

    def linearise(
        self, poses: Sequence[pin.SE3], jacobians: np.ndarray, xi: np.ndarray, reference: Nuisance
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        xi = np.asarray(xi, dtype=float)
        nuisance = self.nuisance(xi, reference)
        m, W = self.measurements, nuisance.frame
        assert W is not None  # the absolute formulation estimates the fixed frame
        R, t = _camera_target(PoseStack.of(poses), W)
        R, P = R[m.config], m.points  # fMt and the target point of each row
        X = (R @ P[..., None])[..., 0] + t[m.config]
        uv, dX, dK = project_with_jacobians(_intrinsics(nuisance), X)
        eye = np.broadcast_to(np.eye(3), (len(X), 3, 3))
        # dX / d(local twist of oMf) and / d(target twist), as the loop forms them (the same
        # products in the same order, so the same rounding)
        d_pose = np.concatenate([-eye, skew(X)], axis=2)  # (M, 3, 6)
        dp = dX @ d_pose @ jacobians[m.config]
        d_target = R @ np.concatenate([eye, -skew(P)], axis=2)
        dxi = dX @ d_target @ pin.Jexp6(xi[:6])
        if m.estimate_intrinsics:
            dxi = np.concatenate([dxi, dK], axis=2)
        return uv - m.uv, dp, dxi

    def _errors_loop(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> np.ndarray:
        """:meth:`errors`, one configuration at a time (the reference)."""
        m = self.measurements
        X = _camera_points_loop(poses, nuisance.frame, m.config, m.points)
        return project(_intrinsics(nuisance), X) - m.uv

    def _linearise_loop(
        self, poses: Sequence[pin.SE3], jacobians: np.ndarray, xi: np.ndarray, reference: Nuisance
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`linearise`, one measurement row at a time (the reference)."""
        xi = np.asarray(xi, dtype=float)
        nuisance = self.nuisance(xi, reference)
        m, W = self.measurements, nuisance.frame
        assert W is not None  # the absolute formulation estimates the fixed frame
        X = _camera_points_loop(poses, W, m.config, m.points)
        uv, dX, dK = project_with_jacobians(_intrinsics(nuisance), X)
        M = len(m.config)
        dp = np.empty((M, 2, jacobians.shape[2]))
        dxi = np.zeros((M, 2, self.n_nuisance))
        frame_jac = pin.Jexp6(xi[:6])
        for r, k in enumerate(m.config):
            d_pose = np.hstack([-np.eye(3), pin.skew(X[r])])  # dX / d(local twist of oMf)
            dp[r] = dX[r] @ d_pose @ jacobians[k]
            R = poses[k].rotation.T @ W.rotation
            d_target = R @ np.hstack([np.eye(3), -pin.skew(m.points[r])])
            dxi[r, :, :6] = dX[r] @ d_target @ frame_jac
        if m.estimate_intrinsics:
            dxi[:, :, 6:] = dK
        return uv - m.uv, dp, dxi

    def measure(
        self, qs: np.ndarray | None, poses: Sequence[pin.SE3], nuisance: Nuisance
    ) -> PixelMeasurements:
        """Exact pixels; for new ``qs``, every target point in front of the camera and inside the
        image (when the intrinsics give its size)."""
        m = self.measurements
        intrinsics = _intrinsics(nuisance)
        if qs is None:
            qs, config, point = m.qs, m.config, m.point
            uv = project(intrinsics, camera_points(poses, nuisance.frame, config, m.points))
        else:
            K = len(m.target)
            config = np.repeat(np.arange(len(qs)), K)
            point = np.tile(np.arange(K), len(qs))
            X = camera_points(poses, nuisance.frame, config, m.target.points[point])
            seen = X[:, 2] > MIN_DEPTH
            uv = np.full((len(X), 2), np.nan)
            uv[seen] = project(intrinsics, X[seen])
            seen &= in_image(intrinsics, uv)
            config, point, uv = config[seen], point[seen], uv[seen]
        return replace(
            m,
            qs=np.asarray(qs, dtype=float),
            config=np.asarray(config, dtype=int),
            point=np.asarray(point, dtype=int),
            uv=uv,
            repetitions=np.ones(len(uv), dtype=int),
        )

    def noise_jacobian(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> np.ndarray:
        return self.noise_blocks(poses, nuisance).dense()

    def noise_blocks(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> NoiseBlocks:
        return NoiseBlocks.per_row(len(self.measurements.config), 2)

    def noise_variances(self, sigma_position: float, sigma_angle: float) -> np.ndarray:
        """Pixel noise variances [px^2]: ``sigma_position`` is the pixel sigma here [px]."""
        return np.repeat(sigma_position**2 / self.measurements.repetitions, 2)

    def subset(self, index: npt.ArrayLike) -> Pixels:
        return Pixels(self.measurements.subset(index))

    def row_configurations(self) -> np.ndarray:
        return np.asarray(self.measurements.config, dtype=int)


def _intrinsics(nuisance: Nuisance) -> Intrinsics:
    intrinsics = getattr(nuisance, "intrinsics", None)
    if intrinsics is None:
        raise TypeError("the pixels kind needs a PixelNuisance carrying intrinsics")
    return intrinsics


def camera_points(
    poses: Sequence[pin.SE3], oMt: pin.SE3, config: np.ndarray, points: np.ndarray
) -> np.ndarray:
    """Target points ``oMf_k^-1 oMt P`` in the camera frame of each entry, shape (M, 3) [m]."""
    R, t = _camera_target(PoseStack.of(poses), oMt)
    return (R[config] @ np.asarray(points, dtype=float)[..., None])[..., 0] + t[config]


def _camera_target(poses: PoseStack, oMt: pin.SE3) -> tuple[np.ndarray, np.ndarray]:
    """The target pose in each camera ``fMt = oMf_k^-1 oMt``: rotations (N, 3, 3), translations
    (N, 3) [m]."""
    RfT = np.swapaxes(poses.rotations, 1, 2)
    return RfT @ oMt.rotation, (RfT @ (oMt.translation - poses.translations)[..., None])[..., 0]


def _camera_points_loop(
    poses: Sequence[pin.SE3], oMt: pin.SE3, config: np.ndarray, points: np.ndarray
) -> np.ndarray:
    """:func:`camera_points`, one configuration at a time (the reference)."""
    out = np.empty((len(config), 3))
    for k in np.unique(config):
        rows = np.flatnonzero(config == k)
        fMt = poses[k].actInv(oMt)
        out[rows] = points[rows] @ fMt.rotation.T + fMt.translation
    return out


def in_image(intrinsics: Intrinsics, uv: np.ndarray) -> np.ndarray:
    """Whether pixels (M, 2) fall inside the image (all True when its size is unknown)."""
    finite = np.isfinite(uv).all(axis=1)
    if intrinsics.width <= 0 or intrinsics.height <= 0:
        return finite
    with np.errstate(invalid="ignore"):
        inside = (uv[:, 0] >= -0.5) & (uv[:, 0] <= intrinsics.width - 0.5)
        inside &= (uv[:, 1] >= -0.5) & (uv[:, 1] <= intrinsics.height - 0.5)
    return finite & inside


def spans_a_plane(points: npt.ArrayLike) -> bool:
    """Whether target points (P, 3) [m] stand off one line by enough for a PnP pose.

    Points on one line (one row of a board, the rest outside the image) leave the rotation about
    that line free: OpenCV's SQPnP then fails an internal assertion (``cv2.error``) instead of
    reporting failure. Their second principal extent must be at least :data:`MIN_PLANARITY` of
    the first.
    """
    centred = np.asarray(points, dtype=float)
    centred = centred - centred.mean(axis=0)
    extent = np.linalg.svd(centred, compute_uv=False)  # singular values [m], largest first
    return bool(extent[0] > 0 and extent[1] >= MIN_PLANARITY * extent[0])


def solve_pnp(points: np.ndarray, uv: np.ndarray, intrinsics: Intrinsics) -> pin.SE3 | None:
    """The target pose in the camera ``cMt`` from points (P, 3) [m] seen at uv (P, 2) [px].

    OpenCV's SQPnP, refined by Levenberg-Marquardt; None with fewer than 4 points, points on one
    line (:func:`spans_a_plane`) or on failure.
    """
    import cv2

    if len(points) < 4 or not spans_a_plane(points):
        return None
    obj = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 1, 3)
    img = np.ascontiguousarray(uv, dtype=np.float64).reshape(-1, 1, 2)
    K, d = intrinsics.K, intrinsics.dist
    try:
        ok, rvec, tvec = cv2.solvePnP(obj, img, K, d, flags=cv2.SOLVEPNP_SQPNP)
        if not ok:
            return None
        rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, d, rvec, tvec)
    except cv2.error as exc:  # a degenerate set the test above lets through: not solvable
        log.debug("PnP of %d points failed: %s", len(points), exc)
        return None
    return pin.SE3(cv2.Rodrigues(rvec)[0], tvec.ravel())


def pnp_poses(m: PixelMeasurements) -> dict[int, pin.SE3]:
    """The target pose in the camera ``cMt`` of each configuration PnP can solve.

    Raises:
        NotIdentifiable: No configuration sees 4 points or more off one line.
    """
    out = {}
    for k in range(len(m)):
        rows = np.flatnonzero(m.config == k)
        cMt = solve_pnp(m.points[rows], m.uv[rows], m.intrinsics)
        if cMt is not None:
            out[k] = cMt
    if not out:
        raise NotIdentifiable(
            "no configuration sees 4 target points or more that are not all on one line (points "
            "of two rows or columns of a board): the target pose cannot be found"
        )
    return out
