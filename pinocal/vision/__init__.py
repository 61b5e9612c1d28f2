"""From camera images to pixel measurements: targets, intrinsics, projection, detection.

- :mod:`~pinocal.vision.targets`: the calibration target's points in its own frame;
- :mod:`~pinocal.vision.intrinsics` and :mod:`~pinocal.vision.projection`: the pinhole camera with
  OpenCV's distortion, and its analytic Jacobians;
- :mod:`~pinocal.vision.pixelfile`: the ``pixels`` measurement file;
- :mod:`~pinocal.vision.detect`, :mod:`~pinocal.vision.render`, :mod:`~pinocal.vision.bags`:
  OpenCV detection, synthetic images, ROS bags (OpenCV and rosbags are imported lazily).
"""
