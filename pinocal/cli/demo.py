"""The ``demo`` subcommand: the paper's two cases on the embedded space arm.

The job is :func:`pinocal.jobs.demo.demo_job`; its options are the fields of
:class:`pinocal.jobs.demo.DemoOptions`, from which the parser is built. This prints.
"""

from __future__ import annotations

import argparse

from pinocal.cli.commands import help_of
from pinocal.cli.table import add_options, values
from pinocal.jobs.demo import DemoOptions


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``demo``, its options from the fields of its options dataclass."""
    demo = sub.add_parser("demo", help=help_of("demo"))
    add_options(demo, DemoOptions)
    demo.set_defaults(run=run_demo)


def run_demo(args: argparse.Namespace) -> int:
    """Run both cases, write the folder, print the summary and the table."""
    from pinocal.io import check_output_dir
    from pinocal.jobs.demo import demo_job

    check_output_dir(args.out, args.force)  # in the command's words, before the work
    demo = demo_job(DemoOptions(**values(args, DemoOptions)))
    demo.write(args.out, args.force)
    if not args.quiet:
        for line in demo.lines:
            print(line)
        print(demo.table)
        print(f"wrote {args.out}/results.json, table.txt, plots, scene.html and report.html")
    return 0
