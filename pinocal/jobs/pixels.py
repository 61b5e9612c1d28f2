"""The ``pixels`` observation kind on the command line: its options, reading, and simulation.

``calibrate --observation pixels --target T.json --intrinsics CAM.yaml [--estimate-intrinsics]``
fits reprojection errors [px]; ``simulate --observation pixels`` writes detections of the target's
points (and, with ``--images DIR``, rendered images plus the ``joints.csv`` that ``pinocal detect``
reads, so that the whole image -> detection -> calibration chain can be run).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import TYPE_CHECKING

from pinocal.exceptions import InvalidInput

if TYPE_CHECKING:
    from pinocal.jobs.calibrate_options import CalibrateOptions
    from pinocal.jobs.options import Options
    from pinocal.jobs.simulate_options import SimulateOptions

log = logging.getLogger(__name__)


def sigma_px(args: Options) -> float:
    """The pixel noise [px]: simulated (>= 0), or assumed by calibrate (> 0)."""
    value = 0.5 if args.sigma_px is None else float(args.sigma_px)
    calibrating = hasattr(args, "estimate_intrinsics")
    if value < 0 or (calibrating and value == 0):
        raise InvalidInput(f"--sigma-px must be {'> 0' if calibrating else '>= 0'}, got {value}")
    return value


def _camera(args: Options):  # noqa: ANN202
    from pinocal.vision.intrinsics import read_intrinsics
    from pinocal.vision.targets import read_target

    target, intrinsics = args.target, args.intrinsics
    if target is None or intrinsics is None:
        missing = [flag for flag in ("target", "intrinsics") if getattr(args, flag) is None]
        raise InvalidInput(
            "--observation pixels needs " + " and ".join(f"--{flag}" for flag in missing)
        )
    return read_target(target), read_intrinsics(intrinsics)


def read(path: Path, robot, args: CalibrateOptions):  # noqa: ANN001, ANN201
    """The pixel measurements of ``path`` with the target and intrinsics of ``args``."""
    from pinocal.vision.pixelfile import read_pixels

    target, intrinsics = _camera(args)
    measurements = read_pixels(path, robot, target, intrinsics)
    if getattr(args, "estimate_intrinsics", False):
        measurements = measurements.with_intrinsics(measurements.intrinsics, True)
    return measurements


def simulate(  # noqa: ANN201
    args: SimulateOptions,
    true_robot,  # noqa: ANN001
    robot,  # noqa: ANN001
    plate,  # noqa: ANN001
    rng,  # noqa: ANN001
    planned,  # noqa: ANN001
    holdout: Path,
):
    """Write simulated detections (and images); returns the truth file's extra entries and the
    number of images rendered (None without ``--images``).

    The calibration and held-out files both hold ``--repetitions`` noisy detections (``--sigma-px``
    each) of every target point in view, as rows sharing the pose id.

    Args:
        args: The simulate options.
        true_robot: The robot with its true geometry.
        robot: The nominal robot (column names).
        plate: Where the target's centre is (``plate.oMc``).
        rng: Random generator.
        planned: Configurations of a plan, shape (N, nq) (None: ``--n-poses`` sampled ones).
        holdout: Path of the held-out file (written with ``--holdout N``).
    """
    import pinocchio as pin

    from pinocal.io import write_text_atomic
    from pinocal.model.robot import camera_pose
    from pinocal.simulation.camera import sample_calibration_configurations
    from pinocal.simulation.pixels import centred, exact_pixels, noisy_detections
    from pinocal.vision.pixelfile import measurements_csv

    target, intrinsics = _camera(args)
    oMt = centred(target, plate.oMc)
    noise = sigma_px(args)
    accept = _board_test(args, target, intrinsics, oMt)

    def sample(n: int):  # noqa: ANN202
        return sample_calibration_configurations(true_robot, plate, n, rng, accept=accept)

    qs = sample(args.n_poses) if planned is None else planned
    if planned is not None and accept is not None:
        data = true_robot.model.createData()
        cut = sum(not accept(camera_pose(true_robot, data, q)) for q in planned)
        if cut:
            log.warning("%d of %d planned configurations: board not wholly in view", cut, len(qs))
    held_qs = sample(args.holdout) if args.holdout else None
    for path, configurations in ((args.out, qs), (holdout, held_qs)):
        if configurations is not None:
            exact = exact_pixels(true_robot, oMt, target, intrinsics, configurations)
            uvs = noisy_detections(exact.uv, rng, noise, args.repetitions)
            write_text_atomic(path, measurements_csv(exact, robot, uvs))
    rendered = None
    if args.images is not None:
        rendered = render_images(
            args.images, true_robot, robot, oMt, target, intrinsics, qs, rng, args.repetitions
        )
    xyzquat = pin.SE3ToXYZQUAT(oMt)
    return {
        "target_pose": {"xyz": xyzquat[:3].tolist(), "quat_xyzw": xyzquat[3:].tolist()},
        "sigma_px": noise,
        "views": "all"
        if args.all_views
        else {"margin_px": args.margin_px, "min_corner_angle_deg": args.min_corner_angle},
    }, rendered


def _board_test(args: SimulateOptions, target, intrinsics, oMt):  # noqa: ANN001, ANN202
    """The test of a camera pose oMc that keeps detectable boards only (None with --all-views)."""
    from pinocal.simulation.pixels import detectable_view

    if args.all_views:
        return None
    if args.margin_px < 0:
        raise InvalidInput(f"--margin-px must be >= 0, got {args.margin_px}")
    if not 0 <= args.min_corner_angle < 90:
        raise InvalidInput(f"--min-corner-angle must be in [0, 90), got {args.min_corner_angle}")
    if intrinsics.width <= 0 or intrinsics.height <= 0:
        raise InvalidInput(
            f"{args.intrinsics}: no image size (image_width, image_height) to keep the board "
            "inside the image; add it, or pass --all-views"
        )
    return detectable_view(target, intrinsics, oMt, args.margin_px, args.min_corner_angle)


def render_images(
    folder: Path,
    true_robot,  # noqa: ANN001
    robot,  # noqa: ANN001
    oMt,  # noqa: ANN001
    target,  # noqa: ANN001
    intrinsics,  # noqa: ANN001
    qs,  # noqa: ANN001
    rng,  # noqa: ANN001
    shots: int = 1,
) -> int:
    """``shots`` PNGs per configuration and ``joints.csv`` (``image, pose, <joints>``) in folder.

    The shots of one configuration share its pose id (a still camera taking several images: the
    same scene, independent sensor noise), so the detections are averaged as repetitions.

    Returns:
        The number of images written.
    """
    import csv
    import io

    import cv2

    from pinocal.io import write_bytes_atomic, write_text_atomic
    from pinocal.model.robot import angles_from_configuration, camera_pose
    from pinocal.vision.render import render_shots, texture

    folder.mkdir(parents=True, exist_ok=True)
    board = texture(target)
    data = true_robot.model.createData()
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["image", "pose", *robot.joint_names])
    count = 0
    for k, (q, angles) in enumerate(zip(qs, angles_from_configuration(robot, qs), strict=True)):
        cMt = camera_pose(true_robot, data, q).actInv(oMt)
        for s, image in enumerate(render_shots(target, intrinsics, cMt, rng, shots, board=board)):
            name = f"image_{k:04d}.png" if shots == 1 else f"image_{k:04d}_{s:02d}.png"
            ok, png = cv2.imencode(".png", image)
            if not ok:
                raise InvalidInput(f"cannot encode image {name}")
            write_bytes_atomic(folder / name, png.tobytes())
            writer.writerow([name, k, *(repr(float(v)) for v in angles)])
            count += 1
    write_text_atomic(folder / "joints.csv", buffer.getvalue())
    return count
