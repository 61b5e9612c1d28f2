"""Compensating joint commands: the job behind ``pinocal compensate``.

The arm twists under gravity by ``c ⊙ τ_g(q)`` (the ``compliance`` block of calibration.json,
:mod:`pinocal.compliance`); the commands are the targets minus that deflection. With
``geometry``, they are the commands with which the calibrated arm (and its compliance) puts the
measured frame where the nominal URDF puts it (:mod:`pinocal.geometric_compensation`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pinocal.jobs.compensate_options import CompensateOptions
from pinocal.jobs.options import robot_of as _robot


@dataclass(frozen=True)
class CompensatedCommands:
    """What :func:`compensate_job` wrote and the figures of its summary.

    Attributes:
        out: The commands file (CSV, the input's columns).
        n_configurations: Its rows.
        geometry: Whether the geometry was compensated (``--geometry``).
        with_compliance: Whether the compliance was (always without ``geometry``).
        largest_correction: Compliance alone: the largest ``|command - target|`` [rad or m].
        largest_joint: Its joint's name.
        largest_row: Its row, from 1.
        largest_prismatic: Whether that joint is prismatic (the correction in m).
        largest_residual_mm: ``geometry``: the largest position residual [mm].
        largest_residual_mrad: ``geometry``: the largest orientation residual [mrad].
        failures: ``geometry``: one line per row that is not ok (did not converge, or left the
            joint limits); the command exits 1 if any.
    """

    out: Path
    n_configurations: int
    geometry: bool = False
    with_compliance: bool = True
    largest_correction: float = 0.0
    largest_joint: str = ""
    largest_row: int = 0
    largest_prismatic: bool = False
    largest_residual_mm: float = 0.0
    largest_residual_mrad: float = 0.0
    failures: tuple[str, ...] = ()


def compensate_job(args: CompensateOptions) -> CompensatedCommands:
    """``pinocal compensate``: read the targets, write the commands; ``args`` are its options."""
    import numpy as np

    from pinocal.compliance import compensate_table, load_compliance
    from pinocal.io import check_outputs, read_text_file, write_text_atomic
    from pinocal.model.robot import prismatic

    check_outputs([args.out], args.force)
    robot = _robot(args)
    if args.geometry:
        return _geometry(args, robot)
    compliance = load_compliance(args.calibration)
    text = read_text_file(args.input, "joints file")
    out, corrections = compensate_table(text, robot, compliance, str(args.input))
    write_text_atomic(args.out, out)
    k, j = np.unravel_index(int(np.argmax(np.abs(corrections))), corrections.shape)
    return CompensatedCommands(
        args.out,
        len(corrections),
        largest_correction=float(corrections[k, j]),
        largest_joint=robot.joint_names[j],
        largest_row=int(k) + 1,
        largest_prismatic=bool(prismatic(robot)[j]),
    )


def _geometry(args: CompensateOptions, robot) -> CompensatedCommands:  # noqa: ANN001
    """``geometry``: IK on the calibrated model, row by row."""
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
    return CompensatedCommands(
        args.out,
        len(result.commands),
        geometry=True,
        with_compliance=arm.compliance is not None,
        largest_residual_mm=float(np.max(result.position_residuals) * 1e3),
        largest_residual_mrad=float(np.max(result.orientation_residuals) * 1e3),
        failures=tuple(result.failures(robot.joint_names)),
    )
