"""``pinocal detect``: find the target in images (a folder or a ROS bag), write a pixels file.

The job is :func:`pinocal.jobs.detect.detect_job`; its options are the fields of
:class:`pinocal.jobs.detect.DetectOptions`, from which the parser is built. This prints.
"""

from __future__ import annotations

import argparse

from pinocal.cli.commands import help_of
from pinocal.cli.table import add_options, values
from pinocal.jobs.detect import DetectOptions


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``detect``, its options from the fields of its options dataclass."""
    det = sub.add_parser(
        "detect",
        help=help_of("detect"),
        description="Detect a chessboard, ChArUco board or circle grid in every image (a folder "
        "with a joints file, or the still configurations of a ROS bag) and write the pixels file "
        "(pose, <joints>, point, u, v), OUT_report.json and a contact sheet OUT_sheet.png. Images "
        "where detection fails are listed in the report, not fatal.",
    )
    add_options(det, DetectOptions)
    det.set_defaults(run=run_detect)


def run_detect(args: argparse.Namespace) -> int:
    """Detect (:func:`pinocal.jobs.detect.detect_job`), write the outputs, print a one-line
    summary."""
    from pinocal.io import check_outputs
    from pinocal.jobs.detect import detect_job, outputs

    options = DetectOptions(**values(args, DetectOptions))
    check_outputs(outputs(options), args.force)  # in the command's words, before the images
    found = detect_job(options)
    found.write(args.force)
    failed = found.failed
    if not args.quiet:
        print(
            f"detected the target in {found.n_detected} of {len(found.detections)} images"
            + (f" (failed: {', '.join(failed)})" if failed else "")
            + f"; wrote {args.out}"
        )
    return 0
