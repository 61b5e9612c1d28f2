"""``pinocal compensate``: joint targets in, commands that reach them under gravity out (CSV).

The arm twists under gravity by ``c ⊙ τ_g(q)`` (the ``compliance`` block of calibration.json,
:mod:`pinocal.compliance`); the commands are the targets minus that deflection, so the arm reaches
the configuration the (corrected) geometric model was asked for. Give the robot as to ``pinocal
calibrate`` (its torques are the ones the fit used).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pinocal.cli.arguments import add_force, add_out, add_quiet, add_robot_arguments, check_outputs


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``compensate``."""
    p = sub.add_parser(
        "compensate",
        help="compensate joint commands for the calibrated joint compliance under gravity",
        description="Read joint targets (CSV: a header with the robot's joint names [rad or m]; "
        "other columns are copied), write the commands that reach them once the joints twist "
        "under gravity as the calibration's compliance block says.",
    )
    add_robot_arguments(p)
    p.add_argument(
        "--calibration",
        type=Path,
        required=True,
        help="calibration.json with a compliance block (or a file with the block alone); "
        "with --geometry, the calibrate folder or its calibration.json",
    )
    p.add_argument(
        "--geometry",
        action="store_true",
        help="also compensate the geometry: the commands with which the calibrated arm (and its "
        "compliance, if calibrated) puts the measured frame where the nominal URDF puts it at "
        "each row (for targets from the nominal URDF's IK); appends residual_mm, residual_mrad "
        "and ok columns, and exits 1 if a row does not converge or leaves the joint limits",
    )
    p.add_argument(
        "--position-only",
        action="store_true",
        help="with --geometry: reach the nominal position alone, the orientation reported (an "
        "arm with fewer than 6 joints cannot reach every 6-D pose)",
    )
    p.add_argument("--in", dest="input", type=Path, required=True, help="joint targets (CSV)")
    add_out(p, "compensated commands (CSV, the input's columns)")
    add_force(p)
    add_quiet(p)
    p.set_defaults(run=run_compensate)


def run_compensate(args: argparse.Namespace) -> int:
    """Compensate, write the CSV, print a one-line summary."""
    import numpy as np

    from pinocal.compliance import compensate_table, load_compliance
    from pinocal.io import read_text_file, write_text_atomic
    from pinocal.model.robot import load_robot, prismatic

    check_outputs([args.out], args.force)
    robot = load_robot(args.robot or args.urdf, args.camera_frame, args.camera_offset)
    if args.geometry:
        return _run_geometry(args, robot)
    compliance = load_compliance(args.calibration)
    text = read_text_file(args.input, "joints file")
    out, corrections = compensate_table(text, robot, compliance, str(args.input))
    write_text_atomic(args.out, out)
    if not args.quiet:
        k, j = np.unravel_index(int(np.argmax(np.abs(corrections))), corrections.shape)
        print(
            f"compensated {len(corrections)} configurations; largest correction "
            f"{_amount(corrections[k, j], bool(prismatic(robot)[j]))} ({robot.joint_names[j]}, "
            f"row {k + 1}); wrote {args.out}"
        )
    return 0


def _run_geometry(args: argparse.Namespace, robot) -> int:  # noqa: ANN001
    """``--geometry``: IK on the calibrated model; exit 1 if a row is not ok."""
    import numpy as np

    from pinocal.geometric_compensation import (
        IkOptions,
        compensate_geometry_table,
        load_calibrated_arm,
    )
    from pinocal.io import read_text_file, write_text_atomic

    arm = load_calibrated_arm(args.calibration, robot)
    text = read_text_file(args.input, "joints file")
    options = IkOptions(position_only=args.position_only)
    out, result = compensate_geometry_table(text, arm, str(args.input), options)
    write_text_atomic(args.out, out)
    failures = result.failures(robot.joint_names)
    for line in failures:
        print(f"pinocal compensate: {line}", file=sys.stderr)
    if not args.quiet:
        print(
            f"compensated {len(result.commands)} configurations for the geometry"
            + (" and the compliance" if arm.compliance is not None else "")
            + f"; largest residual {np.max(result.position_residuals) * 1e3:.3g} mm, "
            f"{np.max(result.orientation_residuals) * 1e3:.3g} mrad; "
            f"{len(failures)} not ok; wrote {args.out}"
        )
    return 1 if failures else 0


def _amount(value: float, is_prismatic: bool) -> str:
    """A joint correction with its unit: ``3.49 mrad (0.2 deg)``, or ``1.2 mm``."""
    import math

    if is_prismatic:
        return f"{value * 1e3:.3g} mm"
    return f"{value * 1e3:.3g} mrad ({math.degrees(value):.3g} deg)"
