"""``pinocal detect``: find the target in images (a folder or a ROS bag), write a pixels file."""

from __future__ import annotations

import argparse
from pathlib import Path

from pinocal.cli.arguments import add_force, add_out, add_quiet, check_outputs


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``detect``."""
    det = sub.add_parser(
        "detect",
        help="detect the target in images and write a pixels measurement file",
        description="Detect a chessboard, ChArUco board or circle grid in every image (a folder "
        "with a joints file, or the still configurations of a ROS bag) and write the pixels file "
        "(pose, <joints>, point, u, v), OUT_report.json and a contact sheet OUT_sheet.png. Images "
        "where detection fails are listed in the report, not fatal.",
    )
    source = det.add_mutually_exclusive_group(required=True)
    source.add_argument("--images", type=Path, metavar="DIR", help="folder of images")
    source.add_argument("--bag", type=Path, help="ROS 2 bag folder or ROS 1 .bag file")
    det.add_argument(
        "--joints", type=Path, help="CSV 'image, [pose,] <joint>...' [rad or m] (with --images)"
    )
    det.add_argument("--target", type=Path, required=True, help="target file (JSON)")
    det.add_argument(
        "--intrinsics",
        type=Path,
        help="camera_info / OpenCV YAML (checked against the image size; a bag's camera_info "
        "is written next to OUT when not given)",
    )
    det.add_argument("--image-topic", help="bag image topic (default: the first Image topic)")
    det.add_argument("--joints-topic", help="bag JointState topic (default: the first)")
    det.add_argument(
        "--still-tolerance",
        type=float,
        default=1e-3,
        help="largest joint motion of a still configuration in a bag [rad or m] (default 1e-3)",
    )
    det.add_argument(
        "--min-still", type=float, default=0.5, help="shortest still stretch [s] (default 0.5)"
    )
    add_out(det, "pixels CSV to write; <stem>_report.json and <stem>_sheet.png go beside it")
    add_force(det)
    add_quiet(det)
    det.set_defaults(run=run_detect)


def output_paths(args: argparse.Namespace) -> list[Path]:
    """Every file ``detect`` writes: the pixels CSV, its report and contact sheet (and a bag's
    camera_info when no --intrinsics are given)."""
    out = args.out
    paths = [out, out.with_name(out.stem + "_report.json"), out.with_name(out.stem + "_sheet.png")]
    if args.bag is not None and args.intrinsics is None:
        paths.append(out.with_name(out.stem + "_camera_info.yaml"))
    return paths


def run_detect(args: argparse.Namespace) -> int:
    """Detect, write the outputs, print a one-line summary."""
    check_outputs(output_paths(args), args.force)  # before the images are read
    from pinocal.exceptions import InvalidInput
    from pinocal.vision import detect as vision
    from pinocal.vision.intrinsics import read_intrinsics, write_intrinsics
    from pinocal.vision.targets import read_target

    target = read_target(args.target)
    intrinsics = read_intrinsics(args.intrinsics) if args.intrinsics else None
    if args.images is not None:
        if args.joints is None:
            raise InvalidInput("--images needs --joints (CSV 'image, [pose,] <joint>...')")
        joint_names, joints, poses, names, images, detections = vision.detect_folder(
            args.images, args.joints, target
        )
    else:
        from pinocal.vision.bags import StillOptions, read_bag

        options = StillOptions(args.still_tolerance, args.min_still)
        session = read_bag(args.bag, args.image_topic, args.joints_topic, options=options)
        joint_names, joints, images = session.joint_names, session.joints, list(session.images)
        poses = list(range(len(images)))
        names = [f"{args.bag.name}@{t}" for t in session.stamps]
        detections = [vision.detect(image, target) for image in images]
        if intrinsics is None and session.intrinsics is not None:
            write_intrinsics(args.out.with_name(args.out.stem + "_camera_info.yaml"),
                             session.intrinsics)  # fmt: skip
        intrinsics = intrinsics or session.intrinsics
    if intrinsics is not None and intrinsics.width and images:
        h, w = images[0].shape[:2]
        if (w, h) != (intrinsics.width, intrinsics.height):
            raise InvalidInput(
                f"images are {w}x{h} px but the intrinsics are for "
                f"{intrinsics.width}x{intrinsics.height}"
            )
    reports = vision.write_outputs(args.out, joint_names, joints, poses, names, images, detections)
    failed = [r.image for r in reports if r.message]
    if not args.quiet:
        print(
            f"detected the target in {len(reports) - len(failed)} of {len(reports)} images"
            + (f" (failed: {', '.join(failed)})" if failed else "")
            + f"; wrote {args.out}"
        )
    return 0
