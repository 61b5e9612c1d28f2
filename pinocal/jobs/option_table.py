"""The record of an option and the help texts the jobs share (plain data: no argparse, no numpy;
``pinocal --help`` imports it).

Each option is declared once, as a typed field of a job's options dataclass
(:func:`pinocal.jobs.declare.option`); :func:`pinocal.jobs.declare.options_of` reads the fields
back as :class:`Option` records, from which ``pinocal.cli.table`` builds the parsers,
:mod:`pinocal.jobs.keywords` converts Python keywords and ``scripts/cli_grammar.py`` prints the
grammar. The texts here are those more than one declaration, or more than one subcommand
(``pinocal.cli.arguments``), spells the same way.

Why not tyro, jsonargparse, cyclopts or simple-parsing, which build a parser from a typed
dataclass: each formats its own help (tyro and cyclopts draw rich panels and append defaults,
jsonargparse and simple-parsing append types, defaults and group headings) and words its own
errors, while pinocal's help texts, usage lines, mutually exclusive groups, deprecated
spellings and messages are pinned by its tests (``tests/test_cli_grammar.py``,
``tests/test_calibrate_cli.py``, ``tests/test_api.py``). A small builder over the fields
(``pinocal.cli.table``) keeps them exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

#: The kinds of value an option takes. ``vector6`` is x,y,z,roll,pitch,yaw [m, rad, URDF rpy],
#: ``vector3`` x,y,z [m]; ``paths`` one or more files; ``flag`` on or off. ``numbers2`` and
#: ``numbers6`` are two or six numbers (a range, a pose); ``markers`` points ``x,y,z;x,y,z``
#: [m]; ``floor`` a height [m] or ``none`` (``plan``).
KINDS = ("str", "int", "float", "path", "paths", "flag", "vector6", "vector3", "numbers2",
         "numbers6", "markers", "floor")  # fmt: skip
#: The mutually exclusive groups, and whether one of each must be given.
GROUPS = {"robot": True, "injected compliance": False, "images or bag": True}


@dataclass(frozen=True, kw_only=True)
class Option:
    """One option of a job: a field of its options dataclass, read by
    :func:`pinocal.jobs.declare.options_of`.

    Attributes:
        name: The keyword and the options field (``noise_mm``); the parser's ``dest``.
        flags: Its spellings on the command line, the first the canonical one.
        kind: One of :data:`KINDS`.
        help: The ``--help`` text (plain: a ``%`` is a percent sign).
        default: Its value when not given.
        unit: The unit of its value (``mm``, ``deg``, ``m, rad``; empty for none).
        metavar: The placeholder in ``--help`` (None: argparse's, the name in capitals).
        choices: The valid values, if a closed set.
        required: Whether the command line needs it.
        group: A mutually exclusive group of :data:`GROUPS`.
        deprecated: Old spellings among ``flags`` (they still work, with a warning).
    """

    name: str
    flags: tuple[str, ...]
    kind: str
    help: str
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


def error_model_help(choices: tuple[str, ...], default: str) -> str:
    """The ``--error-model`` help over ``choices``, each level in :data:`LEVEL_WORDS`."""
    levels = ", ".join(
        f"{c} ({LEVEL_WORDS[c]}{', default' if c == default else ''})" for c in choices
    )
    return f"how much to calibrate: {levels}"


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
ESTIMATED = (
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


def noise_mm_help(how: str) -> str:
    return (
        "sensor position noise sigma per axis [mm]: of the measured pose (camera or tracker) "
        f"or of each marker position; pixels: --sigma-px ({how.format(DEFAULT_NOISE_MM)})"
    )


def noise_deg_help(how: str) -> str:
    return (
        "sensor angle noise sigma per rpy angle [deg] of a measured pose (target-in-camera, "
        "tool-in-tracker; the point and pixel kinds measure no angle) "
        f"({how.format(DEFAULT_NOISE_DEG)})"
    )


SIGMA_PX_HELP = "pixels: detection noise per image coordinate [px] (default 0.5)"
