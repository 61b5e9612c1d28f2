"""The ``example`` subcommand: pinocal on real data shipped with it.

The job is :func:`pinocal.jobs.example.example_job`; its options are the fields of
:class:`pinocal.jobs.example.ExampleOptions`, from which the parser is built. This prints.
"""

from __future__ import annotations

import argparse
import functools
from typing import TYPE_CHECKING

from pinocal.cli.commands import help_of
from pinocal.cli.table import add_options, values
from pinocal.jobs.example import ExampleOptions

if TYPE_CHECKING:
    from pinocal.examples.talos import Calibrate


def add_parser(sub: argparse._SubParsersAction, calibrate: Calibrate) -> None:
    """Register ``pinocal example NAME --out DIR``, its calibrations run by ``calibrate``
    (:func:`pinocal.cli.calibrate_in_process`: given by the CLI's main module, which this one
    does not import)."""
    parser = sub.add_parser(
        "example",
        help=help_of("example"),
        description="Run an example on real data shipped with pinocal, writing its data, each "
        "calibration and a Markdown report into --out.",
        epilog="Exit codes: 0 the example ran (some of its calibrations end in exit 1 on "
        "purpose: the report says why), 1 a calibration the example expects to succeed did "
        "not, 2 bad input.",
    )
    add_options(parser, ExampleOptions)
    parser.set_defaults(run=functools.partial(run_example, calibrate=calibrate))


def run_example(args: argparse.Namespace, calibrate: Calibrate) -> int:
    """``pinocal example NAME``: run it (:func:`pinocal.jobs.example.example_job`, each of its
    calibrations by ``calibrate``), print its report (unless --quiet)."""
    from pinocal.io import check_output_dir
    from pinocal.jobs.example import example_job

    options = ExampleOptions(**values(args, ExampleOptions))
    check_output_dir(options.out.absolute(), args.force)  # in the command's words, as the job
    done = example_job(options, calibrate)
    if not args.quiet:
        print(done.report, end="")
        print(f"wrote {args.out}/talos_example.md, data/ and the folders of the calibrations")
    return done.exit_code
