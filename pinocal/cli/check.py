"""``pinocal check DIR --data new.csv``: is the calibration in DIR still good?

Parses the flags into :class:`pinocal.check.job.CheckOptions`, runs the job, prints its summary
(the job and every number live in :mod:`pinocal.check`). Exit 0 still valid, 1 drifted, 2 bad
input, 130 interrupted.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pinocal.cli.arguments import add_force, add_out, add_quiet, check_outputs
from pinocal.cli.commands import help_of


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``check``."""
    p = sub.add_parser(
        "check",
        help=help_of("check"),
        description="Re-fit only the fixed frame (tracker or target pose) of new measurements "
        "with the calibrated robot of DIR held fixed, compare each pose's error with the band "
        "the calibration predicts (its covariance plus the sensor noise), and test: exit 0 "
        "still valid, 1 drifted (naming the likeliest parameter group and the size of its "
        "change), 2 bad input. Each run appends a line to DIR/checks.jsonl and redraws "
        "DIR/checks.html (the history).",
    )
    p.add_argument("folder", type=Path, metavar="DIR", help="output folder of pinocal calibrate")
    p.add_argument(
        "--data",
        type=Path,
        required=True,
        help="new measurements, the calibration's kind and format (a handful of poses: "
        "pinocal plan --for check)",
    )
    p.add_argument(
        "--level",
        type=float,
        default=0.01,
        help="false-alarm probability of the verdict (default 0.01): an arm still as "
        "calibrated is called drifted at most this often",
    )
    p.add_argument(
        "--no-log",
        action="store_true",
        help="do not append to DIR/checks.jsonl (nor redraw DIR/checks.html)",
    )
    add_out(p, "also write the whole result as JSON (per pose, every group's test)", required=False)
    add_force(p)
    add_quiet(p)
    p.set_defaults(run=run_check)


def run_check(args: argparse.Namespace) -> int:
    """Check, print, write ``--out``; the exit code is the verdict's."""
    from pinocal.check.job import CheckOptions, check
    from pinocal.io import write_json_atomic

    if args.out is not None:
        check_outputs([args.out], args.force)
    options = CheckOptions(args.folder, args.data, args.level, not args.no_log)
    result = check(options)
    if args.out is not None:
        write_json_atomic(args.out, result.as_dict())
    if not args.quiet:
        print(result.words())
        if not args.no_log:
            print(
                f"logged in {args.folder / 'checks.jsonl'}; history: {args.folder / 'checks.html'}"
            )
    return result.exit_code
