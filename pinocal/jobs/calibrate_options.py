"""The options of ``pinocal calibrate``, each declared once as a field
(:mod:`pinocal.jobs.declare`): the parser, the keywords of :func:`pinocal.calibrate_files` and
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
from pinocal.jobs.options import (
    check_noise,
    check_payload,
    check_prior,
    check_robot,
    check_tolerance,
)


@dataclass(frozen=True, kw_only=True)
class CalibrateOptions(
    RobotOptions, TargetOnRobot, Observation, PixelsCamera, PayloadOptions, OutputOptions
):
    """The options of ``pinocal calibrate``, by the names of its flags (units in the names: ``_mm``,
    ``_deg``; each field's help and unit in its declaration).

    Values are converted as the command line converts them (numbers, paths, poses as six numbers)
    and checked once, here, with the messages the command prints.
    """

    job: ClassVar[str] = "calibrate"
    error_model: str = option(
        "--error-model", default="auto", help=text.ERROR_MODEL_HELP, choices=text.ERROR_MODELS
    )
    data: Path = option(
        "--data",
        help="measurement CSV (pose, joints, x,y,z,qx,qy,qz,qw; point-in-tracker: pose, joints, "
        "point, x,y,z)",
    )
    start: str = option(
        "--start",
        default="hand-eye",
        help="starting mount: from a closed-form hand-eye solution of the data (default) or the "
        "nominal one",
        choices=("hand-eye", "nominal"),
    )
    method: str = option(
        "--method",
        default="lm",
        help="solver: lm (Levenberg-Marquardt, default), pso (the paper's particle swarm; needs "
        "--robust off), pso+lm (PSO, then LM from its best particle)",
        choices=("lm", "pso", "pso+lm"),
    )
    formulation: str = option(
        "--formulation",
        default="plate",
        help="residuals: absolute, with the fixed frame's pose estimated (the target's, or the "
        "tracker's; default plate), or relative poses of adjacent configurations (the "
        "paper's) or of all pairs (target-in-camera only)",
        choices=("adjacent", "all-pairs", "plate"),
    )
    validate: tuple[Path, ...] | None = option(
        "--validate",
        default=None,
        help="held-out measurement CSV(s) of the same kind (one or several sessions), judged "
        "with the fixed frames of the fit, each with its predicted band; never used to choose "
        "the error model (the ladder's table shows them for information)",
        kind="paths",
        metavar="FILE",
    )
    select_on: tuple[Path, ...] | None = option(
        "--select-on",
        default=None,
        help="measurement CSV(s) of the same kind that drive --error-model auto's choice "
        "instead of leave-one-configuration-out errors; their figures are labelled 'used for "
        "the choice' (optimistic), beside the chosen model's leave-one-out score",
        kind="paths",
        metavar="FILE",
    )
    cv: int | None = option(
        "--cv",
        default=None,
        help="K-fold cross-validation over the configurations (seeded by --seed): held-out "
        "errors of every error-model level (and prior) in calibration.json and the report",
        metavar="K",
    )
    prior_mm: float | None = option(
        "--prior-mm",
        default=None,
        help="Gaussian tolerance of every length error of the arm [mm] (MAP fit; not the mount)",
        unit="mm",
        metavar="MM",
    )
    prior_deg: float | None = option(
        "--prior-deg",
        default=None,
        help="Gaussian tolerance of every angle error of the arm [deg] (MAP fit; not the mount)",
        unit="deg",
        metavar="DEG",
    )
    prior: Path | None = option(
        "--prior",
        default=None,
        help='per-parameter tolerances, JSON {"<parameter>": mm or deg} (instead of --prior-mm '
        "and --prior-deg)",
        metavar="FILE",
    )
    truth: Path | None = option(
        "--truth", default=None, help="truth file written by 'pinocal simulate' (for reports)"
    )
    noise_mm: float | None = option(
        "--noise-mm",
        default=None,
        help=text.noise_mm_help(text.ESTIMATED),
        unit="mm",
        metavar="MM",
    )
    noise_deg: float | None = option(
        "--noise-deg",
        default=None,
        help=text.noise_deg_help(text.ESTIMATED),
        unit="deg",
        metavar="DEG",
    )
    # what the arm's errors could plausibly be (pinocal.fit.precision.Tolerance)
    tolerance_mm: float = option(
        "--tolerance-mm",
        default=5.0,
        help="what a length error of the arm could plausibly be [mm] (default 5): a parameter "
        "the data determine worse (standard error at the noise) is not estimated, and an "
        "estimate beyond 10 tolerances is refused",
        unit="mm",
        metavar="MM",
    )
    tolerance_deg: float = option(
        "--tolerance-deg",
        default=0.5,
        help="the same for an angle error [deg] (default 0.5)",
        unit="deg",
        metavar="DEG",
    )
    repair_flips: bool = option(
        "--repair-flips",
        default=False,
        help="give each cluster of rows measured in one other frame (a relabelled marker body, a "
        "symmetric board seen turned, a body redefined mid-run) its own measured-frame "
        "transform, so that its rows count again (the clusters are always reported)",
    )
    sigma_px: float | None = option("--sigma-px", default=None, help=text.SIGMA_PX_HELP, unit="px")
    estimate_intrinsics: bool = option(
        "--estimate-intrinsics",
        default=False,
        help="pixels: refine fx, fy, cx, cy and the distortion with the kinematics",
    )
    # the robust loss, the errors' scale, joint compliance
    robust: str = option(
        "--robust",
        default="huber",
        help="robust loss against gross errors (flipped target poses, joints logged while "
        "moving): huber (default: no change on clean data), cauchy (rejects them outright), "
        "or off (plain least squares; the only choice with --method pso, which minimises "
        "the plain cost); down-weighted measurements are listed in calibration.json",
        choices=("off", "huber", "cauchy"),
    )
    robust_threshold: float = option(
        "--robust-threshold",
        default=3.0,
        help="residual beyond which a measurement is down-weighted, in noise units (RMS "
        "standard deviations of the assumed noise; default 3)",
        unit="noise units",
        metavar="U",
    )
    scale_errors: bool = option(
        "--scale-errors",
        default=False,
        help="scale the standard errors and predicted errors by the fitted residual "
        "(residual_scale), for a noise assumption that is only roughly right",
    )
    compliance: str = option(
        "--compliance",
        default="auto",
        help="joint compliance under gravity (q' = q + c * tau_g(q), from the URDF's inertias): "
        "auto (default: a rung of --error-model auto's ladder, taken only where the held-out "
        "error is lower by more than the 2% tie rule), on (on the chosen or given level), "
        "off, signed (on, a negative compliance allowed: an arm with a spring balancer). A "
        "joint's compliance is estimated only where its gravity torque varies enough over the "
        "data to be seen above the noise; it is >= 0 (but with signed) and held at 0 under 2 "
        "standard errors",
        choices=("auto", "on", "off", "signed"),
    )
    seed: int = option("--seed", default=0, help=f"{text.SEED_HELP}; seeds PSO and the --cv folds")
    max_iterations: int | None = option(
        "--max-iterations",
        default=None,
        help="iteration budget of the solver (default: LM 100, PSO 500)",
    )
    out: Path | None = option(
        "--out",
        default=None,
        required=True,  # on the command line; calibrate_files writes nothing without it
        help="output folder (calibration.json, the corrected URDF, report.html)",
    )
    no_report: bool = option(
        "--no-report",
        default=False,
        help="write no report.html and no figures (calibration.json, URDF and timing.json only)",
    )

    #: The ``--help`` order (the bases' fields would come first).
    help_order: ClassVar[tuple[str, ...]] = (
        "robot", "urdf", "camera_frame", "camera_offset", "target_frame", "target_offset",
        "observation", "error_model", "data", "start", "method", "formulation", "validate",
        "select_on", "cv", "prior_mm", "prior_deg", "prior", "truth", "noise_mm", "noise_deg",
        "tolerance_mm", "tolerance_deg", "repair_flips", "target", "intrinsics", "sigma_px",
        "estimate_intrinsics", "robust", "robust_threshold", "scale_errors", "compliance",
        "payload_kg", "payload_com", "seed", "max_iterations", "out", "force", "quiet",
        "no_report",
    )  # fmt: skip

    def __post_init__(self) -> None:
        from pinocal.fit.solvers import check_method

        normalise(self)
        check_robot(self)
        if self.data is None:
            raise InvalidInput("data= (the measurement file) is required")
        check_method(self.method, self.robust)  # a combination that needs no data fails at once
        check_noise(self)
        check_tolerance(self)
        check_prior(self)
        check_payload(self)
