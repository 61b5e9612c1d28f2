"""The ``pixels`` kind of the capture: each image matched to its joint state, then detected.

An image (``sensor_msgs/Image``) is a :class:`~pinocal.ros.capture_loop.Measurement` whose
``values`` are the pixels (grey or BGR, shape (H, W) or (H, W, 3)); it is matched in time to the
joint states like a pose or a point (:mod:`pinocal.ros.matching`), then the target is detected
with pinocal's own detector (:func:`pinocal.vision.detect.detect`). Each detected point is one
row ``pose, <joints>, point, u, v`` of the pixels file (:mod:`pinocal.vision.pixelfile`). An image
in which the target is not found, or whose size is not the camera's, is refused
(:class:`~pinocal.ros.matching.Refusal`, with its topic, stamp and age), like a stale measurement:
the loop waits for the next image, and stops once the sensor timeout has passed without enough.
No rclpy here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pinocal.ros.capture_loop import Measurement
from pinocal.ros.matching import Refusal
from pinocal.vision.intrinsics import Intrinsics
from pinocal.vision.targets import Target


@dataclass(frozen=True)
class ImageDetector:
    """Detects the target in the capture's images.

    Attributes:
        target: The calibration target (chessboard, charuco or circles).
        intrinsics: The camera (its image size is checked when it has one), or None.
    """

    target: Target
    intrinsics: Intrinsics | None = None

    def __post_init__(self) -> None:
        """Refuse a target OpenCV cannot find before the arm moves, not at the first image."""
        from pinocal.vision.detect import check_detectable

        check_detectable(self.target)

    def __call__(self, m: Measurement) -> list[tuple[int | None, np.ndarray]] | Refusal:
        """One image's rows: (target point id, u v [px]) per detected point, or why it is refused.

        Args:
            m: The image; ``m.values`` is the image array.
        """
        from pinocal.vision.detect import detect

        image = np.asarray(m.values)
        where, age = f"image stamped {m.stamp:.3f} s", m.received - m.stamp
        camera = self.intrinsics
        if camera is not None and camera.width > 0:
            h, w = image.shape[:2]
            if (w, h) != (camera.width, camera.height):
                size = f"{w}x{h} px, the camera's {camera.width}x{camera.height}"
                return Refusal(m.topic, age, f"{where} is {size}")
        found = detect(image, self.target)
        if not found.ok:
            return Refusal(m.topic, age, f"target not found in {where}: {found.message}")
        pairs = zip(found.ids, found.uv, strict=True)
        return [(int(i), np.asarray(uv, dtype=float)) for i, uv in pairs]
