"""The ``example`` subcommand: pinocal on real data shipped with it."""

from __future__ import annotations

import argparse
import contextlib
import io
import logging
from collections.abc import Sequence

from pinocal.cli import arguments
from pinocal.exceptions import InvalidName

#: The examples, with what each shows (``pinocal example NAME``).
EXAMPLES = {
    "talos": "TALOS humanoid, torso + arm, Qualisys motion capture (CNRS / Toward SAS, "
    "Apache-2.0): the left arm cross-validated beside the publisher's figures, the right arm's "
    "flipped rows and mid-run change",
}


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``pinocal example NAME --out DIR``."""
    parser = sub.add_parser(
        "example",
        help="run an example on real data shipped with pinocal (talos)",
        description="Run an example on real data shipped with pinocal, writing its data, each "
        "calibration and a Markdown report into --out.",
        epilog="Exit codes: 0 the example ran (some of its calibrations end in exit 1 on "
        "purpose: the report says why), 1 a calibration the example expects to succeed did "
        "not, 2 bad input.",
    )
    names = "; ".join(f"{name}: {what}" for name, what in EXAMPLES.items())
    parser.add_argument("name", metavar="NAME", help=f"the example ({names})")
    arguments.add_out(parser, "output folder (the converted data, each calibration, the report)")
    arguments.add_force(parser)
    arguments.add_quiet(parser)
    arguments.add_seed(parser, "the cross-validation folds")
    parser.set_defaults(run=run_example)


def run_example(args: argparse.Namespace) -> int:
    """``pinocal example NAME``: run it, print its report (unless --quiet)."""
    if args.name not in EXAMPLES:
        raise InvalidName("example", args.name, EXAMPLES)
    from pinocal.examples import talos

    example = talos.run_example(args.out, calibrate_in_process, args.seed, args.force)
    if not args.quiet:
        print(example.report, end="")
        print(f"wrote {args.out}/talos_example.md, data/ and the folders of the calibrations")
    return 0 if example.left.exit_code == 0 and example.repaired.exit_code == 0 else 1


def calibrate_in_process(argv: Sequence[str]) -> tuple[int, str]:
    """``pinocal calibrate argv`` in this process: its exit status and all it printed or logged.

    What an example runs its calibrations with (:data:`pinocal.examples.talos.Calibrate`).
    """
    from pinocal.cli import main

    buffer = io.StringIO()
    handler = logging.StreamHandler(buffer)
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    loggers = [logging.getLogger(name) for name in ("pinocal", "py.warnings")]
    propagate = [logger.propagate for logger in loggers]
    root, guard = logging.getLogger(), logging.NullHandler()
    root.addHandler(guard)  # main's basicConfig must not bind the root logger to the buffer
    for logger in loggers:
        logger.addHandler(handler)
        logger.propagate = False
    try:
        with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(buffer):
            code = main(["calibrate", *argv])
    finally:
        root.removeHandler(guard)
        for logger, before in zip(loggers, propagate, strict=True):
            logger.removeHandler(handler)
            logger.propagate = before
    return code, buffer.getvalue()
