"""Synthetic camera images of a target: the board drawn flat, then seen through the camera.

Each image pixel's ray (undistorted with the intrinsics) is intersected with the board plane
z = 0 of the target frame and the board texture is sampled there, so the image is exact for any
distortion; pixels are supersampled, then blurred and noised like a real camera. The texture is
drawn in the target frame of :mod:`pinocal.vision.targets` (x right, y up seen from the front).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.vision.intrinsics import Intrinsics
from pinocal.vision.targets import Target, charuco_board


@dataclass(frozen=True)
class Texture:
    """A board image and where it lies in the target frame.

    Attributes:
        image: Grey levels, shape (H, W), uint8 (white 255 around the pattern).
        x0, y1: Target-frame coordinates of the texture's top-left corner [m].
        ppm: Texture pixels per metre.
    """

    image: np.ndarray
    x0: float
    y1: float
    ppm: float

    def pixel(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Texture (column, row) of target-frame points xy (..., 2) [m]."""
        return (xy[..., 0] - self.x0) * self.ppm - 0.5, (self.y1 - xy[..., 1]) * self.ppm - 0.5


def texture(target: Target, ppm: float = 4000.0) -> Texture:
    """The board of ``target`` drawn at ``ppm`` pixels per metre.

    Raises:
        InvalidInput: A target of explicit points (nothing to draw).
    """
    import cv2

    s = target.square
    if target.type == "chessboard":
        cols, rows = target.grid
        x0, x1, y0, y1 = -2 * s, (cols + 1) * s, -2 * s, (rows + 1) * s
        image = _blank(x0, x1, y0, y1, ppm)
        tex = Texture(image, x0, y1, ppm)
        for i in range(-1, cols):
            for j in range(-1, rows):
                if (i + j) % 2 == 0:  # the square outside corner 0 is black
                    c0, r1 = map(float, tex.pixel(np.array([i * s, j * s])))
                    c1, r0 = map(float, tex.pixel(np.array([(i + 1) * s, (j + 1) * s])))
                    image[int(round(r0 + 0.5)) : int(round(r1 + 0.5)),
                          int(round(c0 + 0.5)) : int(round(c1 + 0.5))] = 0  # fmt: skip
        return tex
    if target.type == "charuco":
        cols, rows = target.grid
        margin = int(round(s * ppm))
        size = (int(round(cols * s * ppm)) + 2 * margin, int(round(rows * s * ppm)) + 2 * margin)
        image = charuco_board(target).generateImage(size, marginSize=margin)
        return Texture(np.ascontiguousarray(image), -margin / ppm, margin / ppm, ppm)
    if target.type == "circles":
        lo, hi = target.points.min(axis=0), target.points.max(axis=0)
        x0, x1, y0, y1 = lo[0] - 2 * s, hi[0] + 2 * s, lo[1] - 2 * s, hi[1] + 2 * s
        image = _blank(x0, x1, y0, y1, ppm)
        tex = Texture(image, x0, y1, ppm)
        radius = int(round(target.marker / 2 * ppm * 16))
        for p in target.points:
            c, r = tex.pixel(p[:2])
            centre = (int(round(float(c) * 16)), int(round(float(r) * 16)))  # pixel-centre units
            cv2.circle(image, centre, radius, 0, -1, cv2.LINE_AA, shift=4)
        return tex
    raise InvalidInput(
        f"cannot render a {target.type!r} target; valid: chessboard, charuco, circles"
    )


def outline(board: Texture, per_side: int = 16) -> np.ndarray:
    """Points along the edge of the drawn board (its white border included), (4 per_side, 3) [m].

    In the target frame, z = 0; the edges are sampled because the lens bends their images.
    """
    h, w = board.image.shape
    x0, x1 = board.x0, board.x0 + w / board.ppm
    y0, y1 = board.y1 - h / board.ppm, board.y1
    t = np.arange(per_side) / per_side
    xs = np.concatenate([x0 + t * (x1 - x0), np.full(per_side, x1), x1 - t * (x1 - x0),
                         np.full(per_side, x0)])  # fmt: skip
    ys = np.concatenate([np.full(per_side, y0), y0 + t * (y1 - y0), np.full(per_side, y1),
                         y1 - t * (y1 - y0)])  # fmt: skip
    return np.stack([xs, ys, np.zeros_like(xs)], axis=1)


def _blank(x0: float, x1: float, y0: float, y1: float, ppm: float) -> np.ndarray:
    return np.full((int(np.ceil((y1 - y0) * ppm)), int(np.ceil((x1 - x0) * ppm))), 255, np.uint8)


@functools.lru_cache(maxsize=4)
def rays(intrinsics: Intrinsics, supersample: int) -> np.ndarray:
    """Undistorted ray directions (x, y, 1) of every sub-pixel sample, (H n * W n, 3), read-only.

    They depend on the camera only, so they are computed once per camera (OpenCV's iterative
    undistortion of a million samples takes about a second).
    """
    import cv2

    w, h, n = intrinsics.width, intrinsics.height, supersample
    offsets = (np.arange(n) + 0.5) / n - 0.5
    u = (np.arange(w)[:, None] + offsets).ravel()
    v = (np.arange(h)[:, None] + offsets).ravel()
    uu, vv = np.meshgrid(u, v)
    pixels = np.stack([uu.ravel(), vv.ravel()], axis=1).reshape(-1, 1, 2)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)
    K, dist, eye = intrinsics.K, intrinsics.dist, np.eye(3)
    xy = cv2.undistortPoints(pixels, K, dist, R=eye, P=eye, criteria=criteria).reshape(-1, 2)
    out = np.concatenate([xy, np.ones((len(xy), 1))], axis=1)
    out.flags.writeable = False
    return out


def render(
    target: Target,
    intrinsics: Intrinsics,
    cMt: pin.SE3,
    rng: np.random.Generator,
    blur_sigma: float = 0.7,
    noise_sigma: float = 2.0,
    supersample: int = 2,
    board: Texture | None = None,
    background: int = 128,
) -> np.ndarray:
    """The camera's image of the target at pose cMt (target in the camera frame).

    Args:
        target: The target (chessboard, charuco or circles).
        intrinsics: The camera; its width and height are the image size [px].
        cMt: Target pose in the camera's optical frame [m].
        rng: Random generator of the image noise.
        blur_sigma: Gaussian blur [px].
        noise_sigma: Gaussian grey-level noise (0-255 scale).
        supersample: Samples per pixel along each axis.
        board: A precomputed :func:`texture` of the target.
        background: Grey level where the rays miss the board.

    Returns:
        Grey image, shape (height, width), uint8.
    """
    return render_shots(
        target, intrinsics, cMt, rng, 1, blur_sigma, noise_sigma, supersample, board, background
    )[0]


def render_shots(
    target: Target,
    intrinsics: Intrinsics,
    cMt: pin.SE3,
    rng: np.random.Generator,
    shots: int,
    blur_sigma: float = 0.7,
    noise_sigma: float = 2.0,
    supersample: int = 2,
    board: Texture | None = None,
    background: int = 128,
) -> list[np.ndarray]:
    """``shots`` images of a still camera: the same scene, independent sensor noise.

    The arguments are those of :func:`render`; the scene is drawn once (most of the cost) and each
    shot adds its own grey-level noise.

    Raises:
        InvalidInput: No image size, or fewer than one shot.
    """
    if shots < 1:
        raise InvalidInput(f"shots must be at least 1, got {shots}")
    clean = _clean_image(target, intrinsics, cMt, blur_sigma, supersample, board, background)
    return [
        np.clip(np.round(clean + rng.normal(0.0, noise_sigma, clean.shape)), 0, 255).astype(
            np.uint8
        )
        for _ in range(shots)
    ]


def _clean_image(
    target: Target,
    intrinsics: Intrinsics,
    cMt: pin.SE3,
    blur_sigma: float,
    supersample: int,
    board: Texture | None,
    background: int,
) -> np.ndarray:
    """The noise-free, blurred image (float grey levels, shape (height, width))."""
    import cv2

    if intrinsics.width <= 0 or intrinsics.height <= 0:
        raise InvalidInput("rendering needs the image size (image_width, image_height)")
    board = texture(target) if board is None else board
    w, h, n = intrinsics.width, intrinsics.height, supersample
    d = rays(intrinsics, supersample)
    tMc = cMt.inverse()
    d_t = d @ tMc.rotation.T  # ray directions in the target frame
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = -tMc.translation[2] / d_t[:, 2]
    xy = tMc.translation[:2] + lam[:, None] * d_t[:, :2]
    col, row = board.pixel(np.where((lam > 0)[:, None], xy, 1e9))
    shape = (h * n, w * n)
    sampled = cv2.remap(
        board.image,
        col.reshape(shape).astype(np.float32),
        row.reshape(shape).astype(np.float32),
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=background,
    ).astype(float)
    image = sampled.reshape(h, n, w, n).mean(axis=(1, 3))
    if blur_sigma > 0:
        image = cv2.GaussianBlur(image, (0, 0), blur_sigma)
    return image
