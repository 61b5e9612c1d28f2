"""The subcommands of ``pinocal``, light: each one's name, one-line help and the function of its
module that registers it in full (flags, description, job).

``pinocal <command>`` builds only that command's parser in full and the others from this table
(name and help, which is all ``pinocal --help`` and argparse's "invalid choice" show), so that a
command imports its own options and job modules and no one else's (:func:`pinocal.cli.main`).
Importing this module imports nothing.
"""

from __future__ import annotations

#: name -> (the module under ``pinocal.cli`` and its function that registers the command in full,
#: the help line of ``pinocal --help``), in the order of ``pinocal --help``.
COMMANDS: dict[str, tuple[str, str, str]] = {
    "demo": ("demo", "add_parser", "reproduce the paper on the embedded space arm"),
    "view": ("view", "add_parser", "Meshcat view of a demo or calibrate output folder"),
    "simulate": (
        "calibrate",
        "add_simulate_parser",
        "write a simulated measurement file (and its truth)",
    ),
    "calibrate": (
        "calibrate",
        "add_calibrate_parser",
        "identify the geometric errors from a measurement file",
    ),
    "plan": ("plan", "add_parser", "plan the calibration configurations: safe and informative"),
    "detect": (
        "detect",
        "add_parser",
        "detect the target in images and write a pixels measurement file",
    ),
    "compensate": (
        "compensate",
        "add_parser",
        "compensate joint commands for the calibrated joint compliance under gravity",
    ),
    "ros": (
        "ros",
        "add_parser",
        "ROS 2 on a live arm: capture a plan, compensate commands, publish the URDF",
    ),
    "example": (
        "example",
        "add_parser",
        "run an example on real data shipped with pinocal (talos)",
    ),
    "check": (
        "check",
        "add_parser",
        "check a calibration against new measurements: still valid, or drifted (and where)",
    ),
}


def help_of(name: str) -> str:
    """The help line of subcommand ``name`` (what its full registration passes to argparse)."""
    return COMMANDS[name][2]


def command_in(argv: list[str]) -> str | None:
    """The subcommand argparse will run for the arguments ``argv`` (after ``pinocal``), or None.

    The top level takes no option values, so argparse's subcommand is the first argument that
    does not start with ``-`` (``--`` included). An argument that starts with ``-`` and that
    argparse still takes as positional (``-``, ``-1``) is no command's name: argparse refuses it
    whatever is built, so a wrong guess here only costs time.
    """
    return next((a for a in argv if not a.startswith("-")), None)
