"""The options of ``pinocal plan``, each declared once as a field (:mod:`pinocal.jobs.declare`).
Light to import (no numpy): the parser is built from them."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from pinocal.exceptions import InvalidInput
from pinocal.jobs import option_table as text
from pinocal.jobs.base_options import OutputOptions, RobotOptions, TargetOnRobot
from pinocal.jobs.declare import option
from pinocal.jobs.keywords import normalise
from pinocal.jobs.options import check_robot

KIND_CHOICES = ("target-in-camera", "tool-in-tracker", "point-in-tracker")
#: The levels a plan can be made for (``auto`` needs data to choose: calibrate only).
ERROR_MODELS = ("frames", "offsets", "dh", "generic")
CRITERIA = ("D", "E", "A", "pose")
PURPOSES = ("calibration", "check")


@dataclass(frozen=True, kw_only=True)
class PlanOptions(RobotOptions, TargetOnRobot, OutputOptions):
    """The options of ``pinocal plan``, each declared once as a field (:mod:`pinocal.jobs.declare`)
    by the name of its flag (``purpose`` is ``--for``; ``camera_frame``/``camera_offset`` are
    ``--frame``/``--offset``; ``target_frame``/``target_offset`` a target on the robot: the
    bases' fields, :mod:`pinocal.jobs.base_options`).

    Values are converted as the command line converts them (paths, poses as six numbers) and
    checked once, here, with the messages the command prints.
    """

    job: ClassVar[str] = "plan"
    error_model: str = option(
        "--error-model",
        default="generic",
        choices=ERROR_MODELS,
        help=text.error_model_help(ERROR_MODELS, "generic"),
    )
    observation: str = option(
        "--observation", default="target-in-camera", choices=KIND_CHOICES, help=""
    )
    #: the target (or tracker) pose in the base, x, y, z [m], roll, pitch, yaw [rad]
    plate: tuple[float, ...] | None = option(
        "--plate",
        default=None,
        kind="numbers6",
        unit="m, rad",
        metavar="X,Y,Z,R,P,Y",
        help="target (or tracker) pose in the base [m, rad] (default: chosen automatically)",
    )
    #: point-in-tracker: marker positions in the measured frame [m]
    marker_positions: tuple[tuple[float, ...], ...] = option(
        "--marker-positions",
        "--markers",
        default="0,0,0",  # a string default goes through the parser's type: no numpy at import
        kind="markers",
        unit="m",
        metavar="X,Y,Z;...",
        deprecated=("--markers",),
        help="point-in-tracker: marker positions in the measured frame [m] (default 0,0,0); "
        "--markers is a deprecated alias",
    )
    n_poses: int = option("--n-poses", default=20, help="configurations to plan (default 20)")
    purpose: str = option(
        "--for",
        default="calibration",
        choices=PURPOSES,
        help="calibration (default), or check: a short set for pinocal check, most sensitive "
        "to a bumped mount and moved joint zeros (8 is typical)",
    )
    seed: int = option(
        "--seed",
        default=0,
        help=f"{text.SEED_HELP}; seeds the candidates, the fixed frame and the random set "
        "compared with",
    )
    criterion: str = option(
        "--criterion",
        default="pose",
        choices=CRITERIA,
        help="pose (default): the predicted mean squared held-out position error in the "
        "sensor's frame [mm^2] at uniformly sampled safe visible configurations held apart; or "
        "D (log det), E (smallest eigenvalue, O1^2), A (sum of variances) of the information of "
        "the scaled parameters (dimensionless)",
    )
    candidates: int = option("--candidates", default=5000, help="candidate pool (default 5000)")
    fov: float | None = option(
        "--fov",
        default=None,
        unit="deg",
        help="full view-cone angle [deg] (camera 60, tracker 90)",
    )
    #: distance range of the seen points (min, max) [m]
    range: tuple[float, ...] | None = option(
        "--range",
        default=None,
        kind="numbers2",
        unit="m",
        metavar="MIN,MAX",
        help="distance range of the seen points [m] (camera 0.3,1.5; tracker 0.5,far side)",
    )
    max_tilt: float | None = option(
        "--max-tilt", default=None, unit="deg", help="largest target tilt [deg] (60; tracker 80)"
    )
    floor: float | None = option(
        "--floor",
        default=0.0,
        kind="floor",
        unit="m",
        help="floor height in the base [m], or none (default 0)",
    )
    existing: Path | None = option(
        "--existing", default=None, help="measurement or plan file to add to"
    )
    noise_mm: float = option(
        "--noise-mm", default=0.8, unit="mm", help="sensor position noise [mm]"
    )
    noise_deg: float = option(
        "--noise-deg", default=0.1, unit="deg", help="sensor angle noise [deg]"
    )
    out: Path = option(
        "--out", help="plan CSV to write; <stem>.json and the report <stem>.html go beside it"
    )
    error_curve: bool = option(
        "--error-curve",
        default=False,
        help="also plan 10, 15, 20, 30, 40 configurations and plot the predicted error against N "
        "for planned and random sets in plan.html (about 20 s)",
    )

    #: The ``--help`` order's head (the bases' fields would come first); then force, quiet.
    help_order: ClassVar[tuple[str, ...]] = (
        "robot", "urdf", "camera_frame", "camera_offset", "target_frame", "target_offset",
        "error_model", "observation", "plate", "marker_positions", "n_poses", "purpose", "seed",
        "criterion", "candidates", "fov", "range", "max_tilt", "floor", "existing", "noise_mm",
        "noise_deg", "out", "error_curve",
    )  # fmt: skip

    def __post_init__(self) -> None:
        normalise(self)
        object.__setattr__(self, "marker_positions", _markers(self.marker_positions))
        object.__setattr__(self, "floor", _floor(self.floor))
        check_robot(self)
        if not (self.noise_mm > 0 and self.noise_deg > 0):
            raise InvalidInput("--noise-mm and --noise-deg must be > 0 to plan")


def _markers(value: Any) -> tuple[tuple[float, ...], ...]:  # noqa: ANN401
    """Marker positions from ``x,y,z;x,y,z`` text or a sequence of points [m]."""
    points = [p for p in value.split(";") if p.strip()] if isinstance(value, str) else value
    return tuple(_point(p) for p in points)


def _point(value: Any) -> tuple[float, ...]:  # noqa: ANN401
    """One marker position x, y, z [m]."""
    items = value.split(",") if isinstance(value, str) else value
    try:
        point = tuple(float(v) for v in items)
    except (TypeError, ValueError):
        point = ()
    if len(point) != 3 or not all(math.isfinite(v) for v in point):
        raise InvalidInput(f"marker_positions: three numbers x, y, z expected, got {value!r}")
    return point


def _floor(value: Any) -> float | None:  # noqa: ANN401
    """The floor height [m] from a number or its text, None for ``none`` (no floor)."""
    if value is None or (isinstance(value, str) and value.strip().lower() == "none"):
        return None
    try:
        return float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"floor={value!r}: a height [m] or none expected") from exc
