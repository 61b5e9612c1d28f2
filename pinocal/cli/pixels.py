"""The ``pixels`` observation kind on the command line: its options, reading, and simulation.

``calibrate --observation pixels --target T.json --intrinsics CAM.yaml [--estimate-intrinsics]``
fits reprojection errors [px]; ``simulate --observation pixels`` writes detections of the target's
points (and, with ``--images DIR``, rendered images plus the ``joints.csv`` that ``pinocal detect``
reads, so that the whole image -> detection -> calibration chain can be run).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pinocal.exceptions import InvalidInput


def add_arguments(parser: argparse.ArgumentParser, simulate: bool) -> None:
    """The pixels kind's options on ``simulate`` or ``calibrate``."""
    parser.add_argument(
        "--target", type=Path, metavar="T.json", help="pixels: the target file (points, grids)"
    )
    parser.add_argument(
        "--intrinsics",
        type=Path,
        metavar="CAM.yaml",
        help="pixels: camera intrinsics, ROS camera_info or OpenCV YAML",
    )
    parser.add_argument(
        "--sigma-px",
        type=float,
        default=0.5 if simulate else None,
        help="pixels: detection noise per image coordinate [px]"
        + " (default 0.5)",
    )
    if simulate:
        parser.add_argument(
            "--images",
            type=Path,
            metavar="DIR",
            help="pixels: also render the camera's images of the target into DIR, with joints.csv",
        )
    else:
        parser.add_argument(
            "--estimate-intrinsics",
            action="store_true",
            help="pixels: refine fx, fy, cx, cy and the distortion with the kinematics",
        )


def sigma_px(args: argparse.Namespace) -> float:
    """The pixel noise [px]: simulated (>= 0), or assumed by calibrate (> 0)."""
    value = 0.5 if args.sigma_px is None else float(args.sigma_px)
    calibrating = hasattr(args, "estimate_intrinsics")
    if value < 0 or (calibrating and value == 0):
        raise InvalidInput(f"--sigma-px must be {'> 0' if calibrating else '>= 0'}, got {value}")
    return value


def _camera(args: argparse.Namespace):  # noqa: ANN202
    from pinocal.vision.intrinsics import read_intrinsics
    from pinocal.vision.targets import read_target

    missing = [flag for flag in ("target", "intrinsics") if getattr(args, flag) is None]
    if missing:
        raise InvalidInput(
            "--observation pixels needs " + " and ".join(f"--{flag}" for flag in missing)
        )
    return read_target(args.target), read_intrinsics(args.intrinsics)


def read(path: Path, robot, args: argparse.Namespace):  # noqa: ANN001, ANN201
    """The pixel measurements of ``path`` with the target and intrinsics of ``args``."""
    from pinocal.vision.pixelfile import read_pixels

    target, intrinsics = _camera(args)
    measurements = read_pixels(path, robot, target, intrinsics)
    if getattr(args, "estimate_intrinsics", False):
        measurements = measurements.with_intrinsics(measurements.intrinsics, True)
    return measurements


def simulate(args, true_robot, robot, plate, rng, qs, holdout_qs, holdout: Path) -> dict:  # noqa: ANN001
    """Write simulated detections (and images); returns the truth file's extra entries.

    Args:
        args: The simulate arguments.
        true_robot: The robot with its true geometry.
        robot: The nominal robot (column names).
        plate: Where the target's centre is (``plate.oMc``).
        rng: Random generator.
        qs: Calibration configurations, shape (N, nq).
        holdout_qs: Held-out configurations (None without --holdout).
        holdout: Path of the held-out file.
    """
    from pinocal.io import write_text_atomic
    from pinocal.vision.pixelfile import measurements_csv
    from pinocal.vision.simulate import centred, simulate_pixels

    target, intrinsics = _camera(args)
    oMt = centred(target, plate.oMc)
    noise = sigma_px(args)
    m = simulate_pixels(true_robot, oMt, target, intrinsics, qs, rng, noise)
    write_text_atomic(args.out, measurements_csv(m, robot))
    if holdout_qs is not None:
        held = simulate_pixels(true_robot, oMt, target, intrinsics, holdout_qs, rng, 0.0)
        write_text_atomic(holdout, measurements_csv(held, robot))
    if args.images is not None:
        render_images(args.images, true_robot, robot, oMt, target, intrinsics, qs, rng)
    import pinocchio as pin

    xyzquat = pin.SE3ToXYZQUAT(oMt)
    return {
        "target_pose": {"xyz": xyzquat[:3].tolist(), "quat_xyzw": xyzquat[3:].tolist()},
        "sigma_px": noise,
    }


def render_images(folder: Path, true_robot, robot, oMt, target, intrinsics, qs, rng) -> None:  # noqa: ANN001
    """One PNG per configuration and ``joints.csv`` (``image, pose, <joints>``) in ``folder``."""
    import csv
    import io

    import cv2

    from pinocal.io import write_bytes_atomic, write_text_atomic
    from pinocal.model.robot import angles_from_configuration, camera_pose
    from pinocal.vision.render import render, texture

    folder.mkdir(parents=True, exist_ok=True)
    board = texture(target)
    data = true_robot.model.createData()
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["image", "pose", *robot.joint_names])
    for k, (q, angles) in enumerate(zip(qs, angles_from_configuration(robot, qs), strict=True)):
        cMt = camera_pose(true_robot, data, q).actInv(oMt)
        image = render(target, intrinsics, cMt, rng, board=board)
        name = f"image_{k:04d}.png"
        ok, png = cv2.imencode(".png", image)
        if not ok:
            raise InvalidInput(f"cannot encode image {name}")
        write_bytes_atomic(folder / name, png.tobytes())
        writer.writerow([name, k, *(repr(float(v)) for v in angles)])
    write_text_atomic(folder / "joints.csv", buffer.getvalue())
