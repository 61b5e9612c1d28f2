"""The options of ``pinocal simulate``, each declared once as a field
(:mod:`pinocal.jobs.declare`): the parser, the keywords of :func:`pinocal.simulate_files` and
the grammar table are built from them. Light to import (no numpy)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from pinocal.exceptions import InvalidInput
from pinocal.jobs import option_table as text
from pinocal.jobs.base_options import (
    Observation,
    OutputOptions,
    PayloadOptions,
    PixelsCamera,
    RobotOptions,
    TargetOnRobot,
)
from pinocal.jobs.declare import option
from pinocal.jobs.keywords import normalise
from pinocal.jobs.options import check_noise, check_payload, check_robot

_INJECTED = "injected compliance"  # --compliance-scale or --compliance, not both


@dataclass(frozen=True, kw_only=True)
class SimulateOptions(
    RobotOptions, TargetOnRobot, Observation, PixelsCamera, PayloadOptions, OutputOptions
):
    """The options of ``pinocal simulate``, by the names of its flags (units in the names: ``_mm``,
    ``_deg``, ``_px``; each field's help and unit in its declaration).

    Values are converted as the command line converts them (numbers, paths, poses as six numbers)
    and checked once, here, with the messages the command prints.
    """

    job: ClassVar[str] = "simulate"
    error_model: str = option(
        "--error-model", default="generic", help=text.ERROR_MODEL_HELP, choices=text.ERROR_MODELS
    )
    n_poses: int = option("--n-poses", default=40, help="calibration configurations (default 40)")
    repetitions: int = option(
        "--repetitions", default=10, help="measurements per configuration (default 10)"
    )
    noise_mm: float = option(
        "--noise-mm",
        default=text.DEFAULT_NOISE_MM,
        help=text.noise_mm_help("default {}"),
        unit="mm",
        metavar="MM",
    )
    noise_deg: float = option(
        "--noise-deg",
        default=text.DEFAULT_NOISE_DEG,
        help=text.noise_deg_help("default {}"),
        unit="deg",
        metavar="DEG",
    )
    sigma_px: float = option("--sigma-px", default=0.5, help=text.SIGMA_PX_HELP, unit="px")
    images: Path | None = option(
        "--images",
        default=None,
        help="pixels: also render the camera's images of the target into DIR, with joints.csv "
        "(--repetitions shots per configuration, rows sharing its pose id)",
        metavar="DIR",
    )
    margin_px: float = option(
        "--margin-px",
        default=20.0,
        help="pixels: only configurations whose whole board (white border included) is at "
        "least PX inside the image (default 20)",
        unit="px",
        metavar="PX",
    )
    min_corner_angle: float = option(
        "--min-corner-angle",
        default=40.0,
        help="pixels: only configurations that see the board's squares with corners of at "
        "least DEG (not too obliquely for the detector; default 40)",
        unit="deg",
        metavar="DEG",
    )
    all_views: bool = option(
        "--all-views",
        default=False,
        help="pixels: keep every configuration that sees the target, ignoring --margin-px and "
        "--min-corner-angle (the points in view are simulated; 'pinocal detect' fails on "
        "images of boards partly outside the image or seen too obliquely)",
    )
    # the truth
    error_mm: float = option(
        "--error-mm",
        default=1.0,
        help="sigma of the injected length errors [mm] (default 1)",
        unit="mm",
    )
    error_deg: float = option(
        "--error-deg",
        default=0.2,
        help="sigma of the injected angle errors [deg] (default 0.2)",
        unit="deg",
    )
    #: x, y, z [m], roll, pitch, yaw [rad]
    plate: tuple[float, ...] | None = option(
        "--plate",
        "--fixed-frame",
        default=None,
        help="target (camera kinds) or tracker (tracker kinds) pose in the base "
        "(default: chosen automatically)",
        kind="vector6",
        unit="m, rad",
        metavar="X,Y,Z,R,P,Y",
    )
    plan: Path | None = option(
        "--plan",
        default=None,
        help="simulate at the configurations of a 'pinocal plan' file (overrides --n-poses); "
        "use the --plate it was planned with",
        metavar="PLAN.csv",
    )
    n_markers: int = option(
        "--n-markers",
        "--markers",
        default=3,
        help="point-in-tracker: number of markers on the measured frame (default 3); --markers "
        "is a deprecated alias",
        metavar="N",
        deprecated=("--markers",),
    )
    mount_error_deg: float | None = option(
        "--mount-error-deg",
        default=None,
        help="rotate the true mount of the measured frame by DEG about its x axis (a mount known "
        "only roughly)",
        unit="deg",
        metavar="DEG",
    )
    holdout: int = option(
        "--holdout",
        default=0,
        help="also write N held-out configurations of the same robot to <stem>.holdout.csv",
        metavar="N",
    )
    #: [mrad] RMS deflection
    compliance_scale: float | None = option(
        "--compliance-scale",
        default=None,
        help="inject joint compliance under gravity: each joint's of about K mrad RMS deflection "
        "over the joint range (drawn in [0.5 K, 1.5 K]; K = 1: the order of a geared arm "
        "under its own weight)",
        unit="mrad",
        metavar="K",
        group=_INJECTED,
    )
    compliance: Path | None = option(
        "--compliance",
        default=None,
        help='inject this joint compliance: JSON {"<joint>": c [rad/(N m) or m/N], ...} or a '
        "calibration.json's compliance block (joints not named are rigid)",
        metavar="FILE",
        group=_INJECTED,
    )
    seed: int = option(
        "--seed",
        default=0,
        help=f"{text.SEED_HELP}; seeds the injected errors, the configurations and the noise",
    )
    out: Path = option(
        "--out", help="measurement CSV to write; the truth goes to <stem>.truth.json"
    )

    #: The ``--help`` order (the bases' fields would come first).
    help_order: ClassVar[tuple[str, ...]] = (
        "robot", "urdf", "camera_frame", "camera_offset", "target_frame", "target_offset",
        "observation", "error_model", "n_poses", "repetitions", "noise_mm", "noise_deg",
        "target", "intrinsics", "sigma_px", "images", "margin_px", "min_corner_angle",
        "all_views", "error_mm", "error_deg", "plate", "plan", "n_markers", "mount_error_deg",
        "holdout", "compliance_scale", "compliance", "payload_kg", "payload_com", "seed", "out",
        "force", "quiet",
    )  # fmt: skip

    def __post_init__(self) -> None:
        normalise(self)
        check_robot(self)
        if self.repetitions < 1:
            raise InvalidInput(f"--repetitions must be at least 1, got {self.repetitions}")
        check_noise(self)
        check_payload(self)
