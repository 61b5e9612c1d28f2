"""The ``plan`` subcommand: which configurations to record, written as a plan file and plan.json.

The job is :func:`pinocal.jobs.plan.plan_job`; its options are the fields of
:class:`pinocal.jobs.plan_options.PlanOptions`, from which the parser is built. This prints.
"""

from __future__ import annotations

import argparse

from pinocal.cli.commands import help_of
from pinocal.cli.table import add_options, values
from pinocal.jobs.plan_options import PlanOptions


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``plan``, its options from the fields of its options dataclass."""
    p = sub.add_parser("plan", help=help_of("plan"))
    add_options(p, PlanOptions)
    p.set_defaults(run=run_plan)


def run_plan(args: argparse.Namespace) -> int:
    """``pinocal plan``: the job (:func:`pinocal.jobs.plan.plan_job`) on the options of the flags;
    writes plan.csv (pose + joint columns, in visiting order), plan.json and (calibration plans)
    the report, and prints the summary."""
    from pinocal.io import check_outputs
    from pinocal.jobs.plan import outputs, plan_job

    options = PlanOptions(**values(args, PlanOptions))
    check_outputs(outputs(options), args.force)  # in the command's words, before the work
    plan = plan_job(options)
    plan.write(args.force)
    if not args.quiet:
        print(plan.summary)
        if plan.report_path is not None:
            print(f"plan report: {plan.report_path}")
        where = plan.record_path
        print(f"wrote {len(plan.qs)} configurations to {args.out}; predictions in {where}")
    return 0
