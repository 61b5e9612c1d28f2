"""Every option of the jobs, declared once: its name, flags, kind, default, unit, help and the jobs
that take it (plain data: no argparse, no numpy; ``pinocal --help`` imports it).

From this table ``pinocal.cli.table`` builds the ``simulate``, ``calibrate`` and ``compensate``
parsers (in the table's order, which is each job's ``--help`` order), the jobs build the defaults
of their options dataclasses (:class:`pinocal.jobs.calibrate.CalibrateOptions`,
:class:`pinocal.jobs.simulate.SimulateOptions`,
:class:`pinocal.jobs.compensate.CompensateOptions`) and check keyword values
(:mod:`pinocal.jobs.keywords`), and ``scripts/cli_grammar.py`` reads the shared help texts.

One name can have one row per meaning: ``--noise-mm`` has a default in ``simulate`` (the noise it
adds) and none in ``calibrate`` (estimated or assumed); ``--compliance`` is a file in ``simulate``
and a choice in ``calibrate``. No job takes a name twice (``tests/test_jobs.py``).

Why not tyro, jsonargparse, cyclopts or simple-parsing, which build a parser from a typed
dataclass: each formats its own help (tyro and cyclopts draw rich panels and append defaults,
jsonargparse and simple-parsing append types, defaults and group headings) and words its own
errors, while pinocal's help texts, usage lines, mutually exclusive groups, deprecated
spellings and messages are pinned by its tests (``tests/test_cli_grammar.py``,
``tests/test_calibrate_cli.py``, ``tests/test_api.py``). A 60-line builder over this table
(``pinocal.cli.table``) keeps them exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

#: The kinds of value an option takes. ``vector6`` is x,y,z,roll,pitch,yaw [m, rad, URDF rpy],
#: ``vector3`` x,y,z [m]; ``paths`` one or more files; ``flag`` on or off.
KINDS = ("str", "int", "float", "path", "paths", "flag", "vector6", "vector3")
#: The mutually exclusive groups, and whether one of each must be given.
GROUPS = {"robot": True, "injected compliance": False}
JOBS = ("simulate", "calibrate", "compensate")
SIM, CAL, BOTH = ("simulate",), ("calibrate",), ("simulate", "calibrate")
COMP, ALL = ("compensate",), JOBS


@dataclass(frozen=True)
class Option:
    """One option of one or more jobs.

    Attributes:
        name: The keyword and the options field (``noise_mm``); the parser's ``dest``.
        flags: Its spellings on the command line, the first the canonical one.
        kind: One of :data:`KINDS`.
        help: The ``--help`` text (plain: a ``%`` is a percent sign).
        jobs: The jobs that take it.
        default: Its value when not given.
        unit: The unit of its value (``mm``, ``deg``, ``m, rad``; empty for none).
        metavar: The placeholder in ``--help`` (None: argparse's, the name in capitals).
        choices: The valid values, if a closed set.
        required: Whether the job needs it.
        group: A mutually exclusive group of :data:`GROUPS`.
        deprecated: Old spellings among ``flags`` (they still work, with a warning).
    """

    name: str
    flags: tuple[str, ...]
    kind: str
    help: str
    jobs: tuple[str, ...]
    default: Any = None  # noqa: ANN401 - a value of ``kind``
    unit: str = ""
    metavar: str | None = None
    choices: tuple[str, ...] | None = None
    required: bool = False
    group: str | None = None
    deprecated: tuple[str, ...] = ()


DEFAULT_NOISE_MM, DEFAULT_NOISE_DEG = 0.8, 0.1  # the paper's camera (pinocal.simulation.camera)
OBSERVATIONS = ("target-in-camera", "tool-in-tracker", "point-in-tracker", "pixels")
ERROR_MODELS = ("frames", "offsets", "dh", "generic", "auto")

# The options every subcommand spells and explains the same way (tests/test_cli_grammar.py,
# scripts/cli_grammar.py); pinocal.cli.arguments defines them for the other subcommands.
FORCE_HELP = "overwrite existing output files (without it, nothing that exists is replaced)"
QUIET_HELP = "print nothing but errors (no summary, no warnings, no progress bars)"
SEED_HELP = "random seed (default 0)"
ROBOT_HELP = "robot name: space_arm or an example-robot-data name (ur5, panda, ...)"
URDF_HELP = "path of a URDF file"
FRAME_HELP = (
    "the measured frame: camera, flange or marker body (default: the robot's tool frame); "
    "--camera-frame is an alias"
)
OFFSET_HELP = (
    "nominal mount of the measured frame relative to --frame [m, rad, URDF rpy]; "
    "--camera-offset is an alias"
)
TARGET_FRAME_HELP = (
    "a target that rides on the robot: the link of another branch that carries it (a board in "
    "the hand seen by a head camera on --frame); its pose in that link is estimated instead of a "
    "pose in the world (default: the target is fixed in the world)"
)
TARGET_OFFSET_HELP = (
    "nominal target pose in --target-frame [m, rad, URDF rpy] (simulate: where the board is; "
    "default: facing the camera, chosen automatically)"
)
#: What each error-model level calibrates, in the words of every ``--error-model`` help.
LEVEL_WORDS = {
    "frames": "measured-frame mount only",
    "offsets": "+ joint zero offsets",
    "dh": "+ D-H lengths and twists of each axis pair; the space arm: the paper's table",
    "generic": "6-D error per joint placement",
}
OBSERVATION_HELP = (
    "what a row measures: target-in-camera (target pose seen by a camera on the arm, "
    "default), tool-in-tracker (measured frame's pose in a fixed tracker), point-in-tracker "
    "(marker positions in a fixed tracker; columns point, x, y, z), pixels (target points in "
    "the image of a camera on the arm; columns point, u, v; needs --target, --intrinsics)"
)
ERROR_MODEL_HELP = (
    "how much to calibrate: frames (measured-frame mount only), offsets (+ joint zero "
    "offsets), dh (+ D-H lengths and twists of each axis pair; the space arm: the paper's "
    "table), generic (6-D error per joint placement; simulate's default), auto (calibrate's "
    "default: the simplest model of the ladder within one paired standard error of the "
    "lowest held-out error, by leave-one-configuration-out errors of the data, or --cv K "
    "folds, or the --select-on sessions; never by --validate)"
)
_ESTIMATED = (
    "default: estimated from the fit's residual if no configuration is measured twice, "
    "else {} assumed and tested"
)
PAYLOAD_KG_HELP = (
    "mass of a payload carried by the measured frame (tool, camera, marker body) [kg], "
    "added to the URDF's inertias for the joints' gravity torques (joint compliance)"
)
PAYLOAD_COM_HELP = (
    "its centre of mass in the measured frame [m] (default 0,0,0; needs --payload-kg)"
)


def _noise_mm_help(how: str) -> str:
    return (
        "sensor position noise sigma per axis [mm]: of the measured pose (camera or tracker) "
        f"or of each marker position; pixels: --sigma-px ({how.format(DEFAULT_NOISE_MM)})"
    )


def _noise_deg_help(how: str) -> str:
    return (
        "sensor angle noise sigma per rpy angle [deg] of a measured pose (target-in-camera, "
        "tool-in-tracker; the point and pixel kinds measure no angle) "
        f"({how.format(DEFAULT_NOISE_DEG)})"
    )


def _pixels(jobs: tuple[str, ...], sigma_px: float | None) -> tuple[Option, ...]:
    """The pixels kind's target, intrinsics and noise (``sigma_px``: the job's default)."""
    return (
        Option("target", ("--target",), "path", "pixels: the target file (points, grids)", jobs,
               metavar="T.json"),
        Option("intrinsics", ("--intrinsics",), "path",
               "pixels: camera intrinsics, ROS camera_info or OpenCV YAML", jobs,
               metavar="CAM.yaml"),
        Option("sigma_px", ("--sigma-px",), "float",
               "pixels: detection noise per image coordinate [px] (default 0.5)", jobs,
               sigma_px, "px"),
    )  # fmt: skip


def _seed(jobs: tuple[str, ...], uses: str) -> Option:
    return Option("seed", ("--seed",), "int", f"{SEED_HELP}; seeds {uses}", jobs, 0)


def _payload(jobs: tuple[str, ...]) -> tuple[Option, ...]:
    return (
        Option("payload_kg", ("--payload-kg",), "float", PAYLOAD_KG_HELP, jobs, unit="kg",
               metavar="M"),
        Option("payload_com", ("--payload-com",), "vector3", PAYLOAD_COM_HELP, jobs, unit="m",
               metavar="X,Y,Z"),
    )  # fmt: skip


# In each job's order (its --help lists them so); rows of other jobs interleave.
TABLE: tuple[Option, ...] = (
    Option("robot", ("--robot",), "str", ROBOT_HELP, ALL, group="robot"),
    Option("urdf", ("--urdf",), "path", URDF_HELP, ALL, group="robot"),
    Option("camera_frame", ("--frame", "--camera-frame"), "str", FRAME_HELP, ALL,
           metavar="FRAME"),
    Option("camera_offset", ("--offset", "--camera-offset"), "vector6", OFFSET_HELP, ALL,
           unit="m, rad", metavar="X,Y,Z,R,P,Y"),
    Option("target_frame", ("--target-frame",), "str", TARGET_FRAME_HELP, BOTH, metavar="LINK"),
    Option("target_offset", ("--target-offset",), "vector6", TARGET_OFFSET_HELP, BOTH,
           unit="m, rad", metavar="X,Y,Z,R,P,Y"),
    Option("observation", ("--observation",), "str", OBSERVATION_HELP, BOTH, "target-in-camera",
           choices=OBSERVATIONS),
    Option("error_model", ("--error-model",), "str", ERROR_MODEL_HELP, SIM, "generic",
           choices=ERROR_MODELS),
    Option("error_model", ("--error-model",), "str", ERROR_MODEL_HELP, CAL, "auto",
           choices=ERROR_MODELS),
    # simulate: how many configurations
    Option("n_poses", ("--n-poses",), "int", "calibration configurations (default 40)", SIM, 40),
    Option("repetitions", ("--repetitions",), "int",
           "measurements per configuration (default 10)", SIM, 10),
    # calibrate: the data and the fit
    Option("data", ("--data",), "path",
           "measurement CSV (pose, joints, x,y,z,qx,qy,qz,qw; point-in-tracker: pose, joints, "
           "point, x,y,z)", CAL, required=True),
    Option("start", ("--start",), "str",
           "starting mount: from a closed-form hand-eye solution of the data (default) or the "
           "nominal one", CAL, "hand-eye", choices=("hand-eye", "nominal")),
    Option("method", ("--method",), "str",
           "solver: lm (Levenberg-Marquardt, default), pso (the paper's particle swarm; needs "
           "--robust off), pso+lm (PSO, then LM from its best particle)", CAL, "lm",
           choices=("lm", "pso", "pso+lm")),
    Option("formulation", ("--formulation",), "str",
           "residuals: absolute, with the fixed frame's pose estimated (the target's, or the "
           "tracker's; default plate), or relative poses of adjacent configurations (the "
           "paper's) or of all pairs (target-in-camera only)", CAL, "plate",
           choices=("adjacent", "all-pairs", "plate")),
    Option("validate", ("--validate",), "paths",
           "held-out measurement CSV(s) of the same kind (one or several sessions), judged "
           "with the fixed frames of the fit, each with its predicted band; never used to choose "
           "the error model (the ladder's table shows them for information)", CAL,
           metavar="FILE"),
    Option("select_on", ("--select-on",), "paths",
           "measurement CSV(s) of the same kind that drive --error-model auto's choice "
           "instead of leave-one-configuration-out errors; their figures are labelled 'used for "
           "the choice' (optimistic), beside the chosen model's leave-one-out score", CAL,
           metavar="FILE"),
    Option("cv", ("--cv",), "int",
           "K-fold cross-validation over the configurations (seeded by --seed): held-out "
           "errors of every error-model level (and prior) in calibration.json and the report",
           CAL, metavar="K"),
    Option("prior_mm", ("--prior-mm",), "float",
           "Gaussian tolerance of every length error of the arm [mm] (MAP fit; not the mount)",
           CAL, unit="mm", metavar="MM"),
    Option("prior_deg", ("--prior-deg",), "float",
           "Gaussian tolerance of every angle error of the arm [deg] (MAP fit; not the mount)",
           CAL, unit="deg", metavar="DEG"),
    Option("prior", ("--prior",), "path",
           'per-parameter tolerances, JSON {"<parameter>": mm or deg} (instead of --prior-mm '
           "and --prior-deg)", CAL, metavar="FILE"),
    Option("truth", ("--truth",), "path", "truth file written by 'pinocal simulate' (for reports)",
           CAL),
    # the sensor's noise
    Option("noise_mm", ("--noise-mm",), "float", _noise_mm_help("default {}"), SIM,
           DEFAULT_NOISE_MM, "mm", "MM"),
    Option("noise_deg", ("--noise-deg",), "float", _noise_deg_help("default {}"), SIM,
           DEFAULT_NOISE_DEG, "deg", "DEG"),
    Option("noise_mm", ("--noise-mm",), "float", _noise_mm_help(_ESTIMATED), CAL, None, "mm",
           "MM"),
    Option("noise_deg", ("--noise-deg",), "float", _noise_deg_help(_ESTIMATED), CAL, None, "deg",
           "DEG"),
    # calibrate: what the arm's errors could plausibly be (pinocal.fit.precision.Tolerance)
    Option("tolerance_mm", ("--tolerance-mm",), "float",
           "what a length error of the arm could plausibly be [mm] (default 5): a parameter "
           "the data determine worse (standard error at the noise) is not estimated, and an "
           "estimate beyond 10 tolerances is refused", CAL, 5.0, "mm", "MM"),
    Option("tolerance_deg", ("--tolerance-deg",), "float",
           "the same for an angle error [deg] (default 0.5)", CAL, 0.5, "deg", "DEG"),
    Option("repair_flips", ("--repair-flips",), "flag",
           "give each cluster of rows measured in one other frame (a relabelled marker body, a "
           "symmetric board seen turned, a body redefined mid-run) its own measured-frame "
           "transform, so that its rows count again (the clusters are always reported)", CAL,
           False),
    # the pixels kind
    *_pixels(SIM, 0.5),
    *_pixels(CAL, None),
    Option("images", ("--images",), "path",
           "pixels: also render the camera's images of the target into DIR, with joints.csv "
           "(--repetitions shots per configuration, rows sharing its pose id)", SIM,
           metavar="DIR"),
    Option("margin_px", ("--margin-px",), "float",
           "pixels: only configurations whose whole board (white border included) is at "
           "least PX inside the image (default 20)", SIM, 20.0, "px", "PX"),
    Option("min_corner_angle", ("--min-corner-angle",), "float",
           "pixels: only configurations that see the board's squares with corners of at "
           "least DEG (not too obliquely for the detector; default 40)", SIM, 40.0, "deg",
           "DEG"),
    Option("all_views", ("--all-views",), "flag",
           "pixels: keep every configuration that sees the target, ignoring --margin-px and "
           "--min-corner-angle (the points in view are simulated; 'pinocal detect' fails on "
           "images of boards partly outside the image or seen too obliquely)", SIM, False),
    Option("estimate_intrinsics", ("--estimate-intrinsics",), "flag",
           "pixels: refine fx, fy, cx, cy and the distortion with the kinematics", CAL, False),
    # simulate: the truth
    Option("error_mm", ("--error-mm",), "float",
           "sigma of the injected length errors [mm] (default 1)", SIM, 1.0, "mm"),
    Option("error_deg", ("--error-deg",), "float",
           "sigma of the injected angle errors [deg] (default 0.2)", SIM, 0.2, "deg"),
    Option("plate", ("--plate", "--fixed-frame"), "vector6",
           "target (camera kinds) or tracker (tracker kinds) pose in the base "
           "(default: chosen automatically)", SIM, unit="m, rad", metavar="X,Y,Z,R,P,Y"),
    Option("plan", ("--plan",), "path",
           "simulate at the configurations of a 'pinocal plan' file (overrides --n-poses); "
           "use the --plate it was planned with", SIM, metavar="PLAN.csv"),
    Option("n_markers", ("--n-markers", "--markers"), "int",
           "point-in-tracker: number of markers on the measured frame (default 3); --markers "
           "is a deprecated alias", SIM, 3, metavar="N", deprecated=("--markers",)),
    Option("mount_error_deg", ("--mount-error-deg",), "float",
           "rotate the true mount of the measured frame by DEG about its x axis (a mount known "
           "only roughly)", SIM, None, "deg", "DEG"),
    Option("holdout", ("--holdout",), "int",
           "also write N held-out configurations of the same robot to <stem>.holdout.csv", SIM,
           0, metavar="N"),
    Option("compliance_scale", ("--compliance-scale",), "float",
           "inject joint compliance under gravity: each joint's of about K mrad RMS deflection "
           "over the joint range (drawn in [0.5 K, 1.5 K]; K = 1: the order of a geared arm "
           "under its own weight)", SIM, None, "mrad", "K", group="injected compliance"),
    Option("compliance", ("--compliance",), "path",
           'inject this joint compliance: JSON {"<joint>": c [rad/(N m) or m/N], ...} or a '
           "calibration.json's compliance block (joints not named are rigid)", SIM,
           metavar="FILE", group="injected compliance"),
    # calibrate: the robust loss, the errors' scale, joint compliance
    Option("robust", ("--robust",), "str",
           "robust loss against gross errors (flipped target poses, joints logged while "
           "moving): huber (default: no change on clean data), cauchy (rejects them outright), "
           "or off (plain least squares; the only choice with --method pso, which minimises "
           "the plain cost); down-weighted measurements are listed in calibration.json", CAL,
           "huber", choices=("off", "huber", "cauchy")),
    Option("robust_threshold", ("--robust-threshold",), "float",
           "residual beyond which a measurement is down-weighted, in noise units (RMS "
           "standard deviations of the assumed noise; default 3)", CAL, 3.0, "noise units",
           "U"),
    Option("scale_errors", ("--scale-errors",), "flag",
           "scale the standard errors and predicted errors by the fitted residual "
           "(residual_scale), for a noise assumption that is only roughly right", CAL, False),
    Option("compliance", ("--compliance",), "str",
           "joint compliance under gravity (q' = q + c * tau_g(q), from the URDF's inertias): "
           "auto (default: a rung of --error-model auto's ladder, taken only where the held-out "
           "error is lower by more than the 2% tie rule), on (on the chosen or given level), "
           "off, signed (on, a negative compliance allowed: an arm with a spring balancer). A "
           "joint's compliance is estimated only where its gravity torque varies enough over the "
           "data to be seen above the noise; it is >= 0 (but with signed) and held at 0 under 2 "
           "standard errors", CAL, "auto", choices=("auto", "on", "off", "signed")),
    *_payload(BOTH),
    _seed(SIM, "the injected errors, the configurations and the noise"),
    _seed(CAL, "PSO and the --cv folds"),
    Option("max_iterations", ("--max-iterations",), "int",
           "iteration budget of the solver (default: LM 100, PSO 500)", CAL),
    # compensate: the calibration and the targets
    Option("calibration", ("--calibration",), "path",
           "calibration.json with a compliance block (or a file with the block alone); "
           "with --geometry, the calibrate folder or its calibration.json", COMP, required=True),
    Option("geometry", ("--geometry",), "flag",
           "also compensate the geometry: the commands with which the calibrated arm (and its "
           "compliance, if calibrated) puts the measured frame where the nominal URDF puts it at "
           "each row (for targets from the nominal URDF's IK); appends residual_mm, residual_mrad "
           "and ok columns, and exits 1 if a row does not converge or leaves the joint limits",
           COMP, False),
    Option("position_only", ("--position-only",), "flag",
           "with --geometry: reach the nominal position alone, the orientation reported (an "
           "arm with fewer than 6 joints cannot reach every 6-D pose)", COMP, False),
    Option("input", ("--in",), "path", "joint targets (CSV)", COMP, required=True),
    # what the command writes
    Option("out", ("--out",), "path",
           "measurement CSV to write; the truth goes to <stem>.truth.json", SIM, required=True),
    Option("out", ("--out",), "path",
           "output folder (calibration.json, the corrected URDF, report.html)", CAL,
           required=True),
    Option("out", ("--out",), "path", "compensated commands (CSV, the input's columns)", COMP,
           required=True),
    Option("force", ("--force",), "flag", FORCE_HELP, ALL, False),
    Option("quiet", ("-q", "--quiet"), "flag", QUIET_HELP, ALL, False),
    Option("no_report", ("--no-report",), "flag",
           "write no report.html and no figures (calibration.json, URDF and timing.json only)",
           CAL, False),
)  # fmt: skip


def options_of(job: str) -> tuple[Option, ...]:
    """The options ``job`` takes, in its ``--help`` order."""
    return tuple(option for option in TABLE if job in option.jobs)


def defaults(job: str) -> dict[str, Any]:
    """Each option of ``job`` by name: its value when not given."""
    return {option.name: option.default for option in options_of(job)}
