"""The options of ``pinocal compensate``, each declared once as a field
(:mod:`pinocal.jobs.declare`). Light to import (no numpy)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from pinocal.jobs.base_options import OutputOptions, RobotOptions
from pinocal.jobs.declare import option
from pinocal.jobs.keywords import normalise
from pinocal.jobs.options import check_robot


@dataclass(frozen=True, kw_only=True)
class CompensateOptions(RobotOptions, OutputOptions):
    """The options of ``pinocal compensate``, by the names of its flags (``input`` is ``--in``;
    each field's help in its declaration).

    Values are converted as the command line converts them and checked once, here.
    """

    job: ClassVar[str] = "compensate"
    calibration: Path = option(
        "--calibration",
        help="calibration.json with a compliance block (or a file with the block alone); "
        "with --geometry, the calibrate folder or its calibration.json",
    )
    geometry: bool = option(
        "--geometry",
        default=False,
        help="also compensate the geometry: the commands with which the calibrated arm (and its "
        "compliance, if calibrated) puts the measured frame where the nominal URDF puts it at "
        "each row (for targets from the nominal URDF's IK); appends residual_mm, residual_mrad "
        "and ok columns, and exits 1 if a row does not converge or leaves the joint limits",
    )
    position_only: bool = option(
        "--position-only",
        default=False,
        help="with --geometry: reach the nominal position alone, the orientation reported (an "
        "arm with fewer than 6 joints cannot reach every 6-D pose)",
    )
    input: Path = option("--in", help="joint targets (CSV)")  # [rad or m]
    out: Path = option("--out", help="compensated commands (CSV, the input's columns)")

    #: The ``--help`` order's head (the bases' fields would come first); then force, quiet.
    help_order: ClassVar[tuple[str, ...]] = (
        "robot", "urdf", "camera_frame", "camera_offset", "calibration", "geometry",
        "position_only", "input", "out",
    )  # fmt: skip

    def __post_init__(self) -> None:
        normalise(self)
        check_robot(self)
