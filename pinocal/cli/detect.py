"""``pinocal detect``: find the target in images (a folder or a ROS bag), write a pixels file.

The job is :func:`pinocal.jobs.detect.detect_job`; this parses the flags into its options and
prints.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pinocal.cli.arguments import add_force, add_out, add_quiet, options_of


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


def run_detect(args: argparse.Namespace) -> int:
    """Detect (:func:`pinocal.jobs.detect.detect_job`), write the outputs, print a one-line
    summary."""
    from pinocal.jobs.detect import DetectOptions, detect_job

    found = detect_job(options_of(args, DetectOptions))
    found.write(args.force)
    failed = found.failed
    if not args.quiet:
        print(
            f"detected the target in {found.n_detected} of {len(found.detections)} images"
            + (f" (failed: {', '.join(failed)})" if failed else "")
            + f"; wrote {args.out}"
        )
    return 0
