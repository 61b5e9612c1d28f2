"""The ``plan`` subcommand: which configurations to record, written as a plan file and plan.json.

The job is :func:`pinocal.jobs.plan.plan_job`; this parses the flags into its options and prints.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from pinocal.cli.arguments import (
    DeprecatedAlias,
    add_error_model,
    add_force,
    add_out,
    add_quiet,
    add_robot_arguments,
    add_seed,
    add_target_arguments,
    numbers,
    options_of,
)
from pinocal.jobs.plan import ERROR_MODELS, KIND_CHOICES, PlanOptions

if TYPE_CHECKING:  # numpy and pinocchio load when plan runs, not for --help
    import numpy as np


def markers(text: str) -> np.ndarray:
    """Parse ``x,y,z;x,y,z;...`` marker positions in the measured frame [m]."""
    import numpy as np

    return np.array([numbers(3)(part) for part in text.split(";") if part.strip()])


def floor(text: str) -> float | None:
    """Parse the floor height [m], or ``none``."""
    if text.strip().lower() == "none":
        return None
    value = numbers(1)(text)[0]
    return float(value)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``plan``."""
    p = sub.add_parser("plan", help="plan the calibration configurations: safe and informative")
    add_robot_arguments(p)
    add_target_arguments(p)
    add_error_model(p, ERROR_MODELS)
    p.add_argument("--observation", default="target-in-camera", choices=KIND_CHOICES)
    p.add_argument(
        "--plate",
        type=numbers(6),
        metavar="X,Y,Z,R,P,Y",
        help="target (or tracker) pose in the base [m, rad] (default: chosen automatically)",
    )
    p.add_argument(
        "--marker-positions",
        "--markers",
        dest="marker_positions",
        action=DeprecatedAlias,
        old=("--markers",),
        type=markers,
        default="0,0,0",  # a string default goes through type=markers: no numpy at import
        metavar="X,Y,Z;...",
        help="point-in-tracker: marker positions in the measured frame [m] (default 0,0,0); "
        "--markers is a deprecated alias",
    )
    p.add_argument("--n-poses", type=int, default=20, help="configurations to plan (default 20)")
    p.add_argument(
        "--for",
        dest="purpose",
        choices=("calibration", "check"),
        default="calibration",
        help="calibration (default), or check: a short set for pinocal check, most sensitive "
        "to a bumped mount and moved joint zeros (8 is typical)",
    )
    add_seed(p, "the candidates, the fixed frame and the random set compared with")
    p.add_argument(
        "--criterion",
        default="pose",
        choices=("D", "E", "A", "pose"),
        help="pose (default): the predicted mean squared held-out position error in the "
        "sensor's frame [mm^2] at uniformly sampled safe visible configurations held apart; or "
        "D (log det), E (smallest eigenvalue, O1^2), A (sum of variances) of the information of "
        "the scaled parameters (dimensionless)",
    )
    p.add_argument("--candidates", type=int, default=5000, help="candidate pool (default 5000)")
    p.add_argument("--fov", type=float, help="full view-cone angle [deg] (camera 60, tracker 90)")
    p.add_argument(
        "--range",
        type=numbers(2),
        metavar="MIN,MAX",
        help="distance range of the seen points [m] (camera 0.3,1.5; tracker 0.5,far side)",
    )
    p.add_argument("--max-tilt", type=float, help="largest target tilt [deg] (60; tracker 80)")
    p.add_argument(
        "--floor", type=floor, default=0.0, help="floor height in the base [m], or none (default 0)"
    )
    p.add_argument("--existing", type=Path, help="measurement or plan file to add to")
    p.add_argument("--noise-mm", type=float, default=0.8, help="sensor position noise [mm]")
    p.add_argument("--noise-deg", type=float, default=0.1, help="sensor angle noise [deg]")
    add_out(p, "plan CSV to write; <stem>.json and the report <stem>.html go beside it")
    p.add_argument(
        "--error-curve",
        action="store_true",
        help="also plan 10, 15, 20, 30, 40 configurations and plot the predicted error against N "
        "for planned and random sets in plan.html (about 20 s)",
    )
    add_force(p)
    add_quiet(p)
    p.set_defaults(run=run_plan)


def run_plan(args: argparse.Namespace) -> int:
    """``pinocal plan``: the job (:func:`pinocal.jobs.plan.plan_job`) on the options of the flags;
    writes plan.csv (pose + joint columns, in visiting order), plan.json and (calibration plans)
    the report, and prints the summary."""
    from pinocal.jobs.plan import plan_job

    plan = plan_job(options_of(args, PlanOptions))
    plan.write(args.force)
    if not args.quiet:
        print(plan.summary)
        if plan.report_path is not None:
            print(f"plan report: {plan.report_path}")
        where = plan.record_path
        print(f"wrote {len(plan.qs)} configurations to {args.out}; predictions in {where}")
    return 0
