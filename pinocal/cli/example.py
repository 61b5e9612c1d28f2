"""The ``example`` subcommand: pinocal on real data shipped with it.

The job is :func:`pinocal.jobs.example.example_job`; this parses the arguments into its options
and prints.
"""

from __future__ import annotations

import argparse
import functools
from typing import TYPE_CHECKING

from pinocal.cli import arguments
from pinocal.cli.arguments import options_of
from pinocal.jobs.example import EXAMPLES

if TYPE_CHECKING:
    from pinocal.examples.talos import Calibrate


def add_parser(sub: argparse._SubParsersAction, calibrate: Calibrate) -> None:
    """Register ``pinocal example NAME --out DIR``, its calibrations run by ``calibrate``
    (:func:`pinocal.cli.calibrate_in_process`: given by the CLI's main module, which this one
    does not import)."""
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
    parser.set_defaults(run=functools.partial(run_example, calibrate=calibrate))


def run_example(args: argparse.Namespace, calibrate: Calibrate) -> int:
    """``pinocal example NAME``: run it (:func:`pinocal.jobs.example.example_job`, each of its
    calibrations by ``calibrate``), print its report (unless --quiet)."""
    from pinocal.jobs.example import ExampleOptions, example_job

    done = example_job(options_of(args, ExampleOptions), calibrate)
    if not args.quiet:
        print(done.report, end="")
        print(f"wrote {args.out}/talos_example.md, data/ and the folders of the calibrations")
    return done.exit_code
