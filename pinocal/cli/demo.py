"""The ``demo`` subcommand: the paper's two cases on the embedded space arm.

The job is :func:`pinocal.jobs.demo.demo_job`; this parses the flags into its options and prints.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pinocal.cli.arguments import add_force, add_out, add_quiet, add_seed, options_of


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``demo``."""
    demo = sub.add_parser("demo", help="reproduce the paper on the embedded space arm")
    add_out(
        demo, "output folder (default pinocal-demo)", required=False, default=Path("pinocal-demo")
    )
    add_seed(demo, "the simulated errors, noise and configurations")
    add_force(demo)
    add_quiet(demo)
    demo.set_defaults(run=run_demo)


def run_demo(args: argparse.Namespace) -> int:
    """Run both cases, write the folder, print the summary and the table."""
    from pinocal.jobs.demo import DemoOptions, demo_job

    demo = demo_job(options_of(args, DemoOptions))
    demo.write(args.out, args.force)
    if not args.quiet:
        for line in demo.lines:
            print(line)
        print(demo.table)
        print(f"wrote {args.out}/results.json, table.txt, plots, scene.html and report.html")
    return 0
