"""Pinhole projection with OpenCV's distortion, and its analytic Jacobians.

A point X = (X, Y, Z) in the camera's optical frame (z forward, x right, y down in the image)
projects as ``x = X / Z``, ``y = Y / Z``, ``r2 = x^2 + y^2``,

    radial = (1 + k1 r2 + k2 r2^2 + k3 r2^3) / (1 + k4 r2 + k5 r2^2 + k6 r2^3)
    x'' = x radial + 2 p1 x y + p2 (r2 + 2 x^2),    y'' = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
    u = fx x'' + cx,                                 v = fy y'' + cy                     [px],

which is ``cv2.projectPoints`` without the thin-prism and tilt terms.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from pinocal.vision.intrinsics import Intrinsics


def _coefficients(intrinsics: Intrinsics) -> np.ndarray:
    """(k1, k2, p1, p2, k3, k4, k5, k6), zeros where the model has none."""
    out = np.zeros(8)
    out[: len(intrinsics.distortion)] = intrinsics.distortion
    return out


def project(intrinsics: Intrinsics, points: npt.ArrayLike) -> np.ndarray:
    """Pixel coordinates of camera-frame points (M, 3) [m], shape (M, 2) [px]."""
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    xd, yd = _distorted(_coefficients(intrinsics), P)[:2]
    return _pixels(intrinsics, xd, yd)


def _pixels(intrinsics: Intrinsics, xd: np.ndarray, yd: np.ndarray) -> np.ndarray:
    """u = fx x'' + cx, v = fy y'' + cy, shape (M, 2) [px]."""
    return np.stack(
        [intrinsics.fx * xd + intrinsics.cx, intrinsics.fy * yd + intrinsics.cy], axis=1
    )


def _distorted(c: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, ...]:
    """x'', y'' of points P (M, 3) and the intermediates their derivatives use: x, y, r2, r4, r6,
    the radial factor's numerator a and denominator b, radial = a / b."""
    k1, k2, p1, p2, k3, k4, k5, k6 = c
    Z = P[:, 2]
    x, y = P[:, 0] / Z, P[:, 1] / Z
    r2 = x * x + y * y
    r4, r6 = r2 * r2, r2 * r2 * r2
    a = 1 + k1 * r2 + k2 * r4 + k3 * r6
    b = 1 + k4 * r2 + k5 * r4 + k6 * r6
    radial = a / b
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return xd, yd, x, y, r2, r4, r6, a, b, radial


def project_with_jacobians(
    intrinsics: Intrinsics, points: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixels and their derivatives w.r.t. the points and the intrinsics.

    Args:
        intrinsics: The camera.
        points: Points in the camera's optical frame, shape (M, 3) [m], Z > 0.

    Returns:
        uv (M, 2) [px]; d uv / d X (M, 2, 3) [px/m]; d uv / d intrinsics.vector()
        (M, 2, 4 + n_distortion).
    """
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    c = _coefficients(intrinsics)
    k1, k2, p1, p2, k3, k4, k5, k6 = c
    fx, fy = intrinsics.fx, intrinsics.fy
    xd, yd, x, y, r2, r4, r6, a, b, radial = _distorted(c, P)
    Z = P[:, 2]
    d_radial = ((k1 + 2 * k2 * r2 + 3 * k3 * r4) * b - a * (k4 + 2 * k5 * r2 + 3 * k6 * r4)) / b**2
    uv = _pixels(intrinsics, xd, yd)

    # d(x'', y'') / d(x, y), then through d(x, y) / dX
    dxy = np.empty((len(P), 2, 2))
    dxy[:, 0, 0] = radial + 2 * x * x * d_radial + 2 * p1 * y + 6 * p2 * x
    dxy[:, 0, 1] = 2 * x * y * d_radial + 2 * p1 * x + 2 * p2 * y
    dxy[:, 1, 0] = 2 * x * y * d_radial + 2 * p1 * x + 2 * p2 * y
    dxy[:, 1, 1] = radial + 2 * y * y * d_radial + 6 * p1 * y + 2 * p2 * x
    dn = np.zeros((len(P), 2, 3))
    dn[:, 0, 0] = dn[:, 1, 1] = 1 / Z
    dn[:, 0, 2], dn[:, 1, 2] = -x / Z, -y / Z
    dX = np.array([[fx], [fy]]) * (dxy @ dn)

    n = len(intrinsics.distortion)
    dK = np.zeros((len(P), 2, 4 + n))
    dK[:, 0, 0], dK[:, 1, 1] = xd, yd
    dK[:, 0, 2] = dK[:, 1, 3] = 1.0
    if n:
        # d(x'', y'') / d(k1 k2 p1 p2 k3 k4 k5 k6)
        dr = np.stack(
            [r2 / b, r4 / b, 0 * r2, 0 * r2, r6 / b] + [-a * r / b**2 for r in (r2, r4, r6)], axis=1
        )
        dd = np.empty((len(P), 2, 8))
        dd[:, 0], dd[:, 1] = x[:, None] * dr, y[:, None] * dr
        dd[:, 0, 2], dd[:, 1, 2] = 2 * x * y, r2 + 2 * y * y
        dd[:, 0, 3], dd[:, 1, 3] = r2 + 2 * x * x, 2 * x * y
        dK[:, :, 4:] = np.array([[fx], [fy]])[None] * dd[:, :, :n]
    return uv, dX, dK
