"""``pinocal compensate``: joint targets in, commands that reach them under gravity out (CSV).

The arm twists under gravity by ``c ⊙ τ_g(q)`` (the ``compliance`` block of calibration.json,
:mod:`pinocal.compliance`); the commands are the targets minus that deflection, so the arm reaches
the configuration the (corrected) geometric model was asked for. Give the robot as to ``pinocal
calibrate`` (its torques are the ones the fit used). The job is
:func:`pinocal.jobs.compensate.compensate_job`; its options are the fields of
:class:`pinocal.jobs.compensate_options.CompensateOptions`.
"""

from __future__ import annotations

import argparse
import sys

from pinocal.cli.commands import help_of
from pinocal.cli.table import add_options, values
from pinocal.jobs.compensate_options import CompensateOptions


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``compensate``, its options from the fields of its options dataclass."""
    p = sub.add_parser(
        "compensate",
        help=help_of("compensate"),
        description="Read joint targets (CSV: a header with the robot's joint names [rad or m]; "
        "other columns are copied), write the commands that reach them once the joints twist "
        "under gravity as the calibration's compliance block says.",
    )
    add_options(p, CompensateOptions)
    p.set_defaults(run=run_compensate)


def run_compensate(args: argparse.Namespace) -> int:
    """Compensate, write the CSV, print a one-line summary; with ``--geometry``, a line per row
    that is not ok (exit 1 if any)."""
    from pinocal.jobs.compensate import compensate_job

    done = compensate_job(CompensateOptions(**values(args, CompensateOptions)))
    for line in done.failures:
        print(f"pinocal compensate: {line}", file=sys.stderr)
    if not args.quiet:
        print(_summary(done))
    return 1 if done.failures else 0


def _summary(done) -> str:  # noqa: ANN001 - a pinocal.jobs.compensate.CompensatedCommands
    """The one-line summary of what was compensated and written."""
    if done.geometry:
        return (
            f"compensated {done.n_configurations} configurations for the geometry"
            + (" and the compliance" if done.with_compliance else "")
            + f"; largest residual {done.largest_residual_mm:.3g} mm, "
            f"{done.largest_residual_mrad:.3g} mrad; "
            f"{len(done.failures)} not ok; wrote {done.out}"
        )
    return (
        f"compensated {done.n_configurations} configurations; largest correction "
        f"{_amount(done.largest_correction, done.largest_prismatic)} ({done.largest_joint}, "
        f"row {done.largest_row}); wrote {done.out}"
    )


def _amount(value: float, is_prismatic: bool) -> str:
    """A joint correction with its unit: ``3.49 mrad (0.2 deg)``, or ``1.2 mm``."""
    import math

    if is_prismatic:
        return f"{value * 1e3:.3g} mm"
    return f"{value * 1e3:.3g} mrad ({math.degrees(value):.3g} deg)"
