"""Argument types and options of the command line shared by the subcommands (no numpy until one
is parsed): one spelling, one meaning and one help text of each common option."""

from __future__ import annotations

import argparse
import difflib
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

if TYPE_CHECKING:
    import numpy as np


def numbers(count: int | None, labels: str = "") -> Callable[[str], np.ndarray]:
    """An argparse type: ``count`` comma-separated finite numbers (any count if None).

    Args:
        count: How many numbers, or None for any.
        labels: What they are, for the messages (e.g. ``"x,y,z,roll,pitch,yaw"``).
    """
    named = f" {labels}" if labels else ""

    def parse(text: str) -> np.ndarray:
        import numpy as np

        try:
            values = np.array([float(v) for v in text.split(",")])
        except ValueError:
            what = f"{count} numbers{named}" if labels else "comma-separated numbers"
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if (count is not None and values.shape != (count,)) or not np.all(np.isfinite(values)):
            raise argparse.ArgumentTypeError(
                f"expected {count} finite numbers{named}, got {text!r}"
            )
        return values

    return parse


#: ``x,y,z,roll,pitch,yaw`` [m, rad].
vector6 = numbers(6, "x,y,z,roll,pitch,yaw")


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


# The options every subcommand spells and explains the same way (tests/test_cli_grammar.py,
# scripts/cli_grammar.py), declared in the one option table. Each add_* helper below is the only
# place its option is defined for the subcommands not built from that table.
from pinocal.io import check_outputs  # noqa: E402 - the one refusal to replace a file
from pinocal.jobs.option_table import (  # noqa: E402
    FORCE_HELP,
    FRAME_HELP,
    LEVEL_WORDS,
    OFFSET_HELP,
    QUIET_HELP,
    ROBOT_HELP,
    SEED_HELP,
    TARGET_FRAME_HELP,
    TARGET_OFFSET_HELP,
    URDF_HELP,
    error_model_help,
)

__all__ = [
    "check_outputs",
    "FORCE_HELP",
    "FRAME_HELP",
    "LEVEL_WORDS",
    "OFFSET_HELP",
    "QUIET_HELP",
    "ROBOT_HELP",
    "SEED_HELP",
    "TARGET_FRAME_HELP",
    "TARGET_OFFSET_HELP",
    "URDF_HELP",
    "error_model_help",
]


def add_out(parser: argparse.ArgumentParser, what: str, **kwargs: object) -> None:
    """``--out``: what the subcommand writes (a file or a folder, said in ``what``)."""
    kwargs.setdefault("required", True)
    parser.add_argument("--out", type=Path, help=what, **kwargs)  # type: ignore[arg-type]


def add_force(parser: argparse.ArgumentParser) -> None:
    """``--force``: the only way a writer replaces what exists."""
    parser.add_argument("--force", action="store_true", help=FORCE_HELP)


def add_quiet(parser: argparse.ArgumentParser) -> None:
    """``-q/--quiet``: errors only (the log level is set from it in :func:`pinocal.cli.main`)."""
    parser.add_argument("-q", "--quiet", action="store_true", help=QUIET_HELP)


def add_seed(parser: argparse.ArgumentParser, uses: str = "") -> None:
    """``--seed``: the one integer all randomness of the subcommand derives from."""
    parser.add_argument(
        "--seed", type=int, default=0, help=SEED_HELP + (f"; seeds {uses}" if uses else "")
    )


def add_robot_arguments(parser: argparse.ArgumentParser) -> None:
    """``--robot | --urdf`` (one required), ``--frame`` and ``--offset`` (dest ``camera_frame``,
    ``camera_offset``), as :func:`pinocal.model.robot.load_robot` takes them."""
    which = parser.add_mutually_exclusive_group(required=True)
    which.add_argument("--robot", help=ROBOT_HELP)
    which.add_argument("--urdf", type=Path, help=URDF_HELP)
    parser.add_argument(
        "--frame", "--camera-frame", dest="camera_frame", metavar="FRAME", help=FRAME_HELP
    )
    parser.add_argument(
        "--offset",
        "--camera-offset",
        dest="camera_offset",
        type=vector6,
        metavar="X,Y,Z,R,P,Y",
        help=OFFSET_HELP,
    )


class DeprecatedAlias(argparse.Action):
    """A stored option whose old spellings still work but are noted (``args._deprecated``, logged
    as a warning by :func:`pinocal.cli.main` once logging is set up, so ``--quiet`` hides it)."""

    def __init__(
        self, option_strings: Sequence[str], dest: str, old: Sequence[str] = (), **kwargs: Any
    ) -> None:
        super().__init__(option_strings, dest, **kwargs)
        self.old = tuple(old)

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: Any,
        option_string: str | None = None,
    ) -> None:
        setattr(namespace, self.dest, values)
        if option_string in self.old:
            note = f"{option_string} is deprecated; use {self.option_strings[0]} (same meaning)"
            namespace._deprecated = [*getattr(namespace, "_deprecated", []), note]


class Parser(argparse.ArgumentParser):
    """argparse, but an error is two short lines, not the whole usage: what is wrong, with the
    closest valid spelling of a mistyped option or choice, and where the usage is::

        pinocal calibrate: error: unrecognized arguments: --noise-m (did you mean --noise-mm?)
        see 'pinocal calibrate --help'

    (the exit code stays argparse's 2). The subcommand parsers are of this class too.
    """

    def error(self, message: str) -> NoReturn:
        self.exit(
            2,
            f"{self.prog}: error: {message}{self.suggestion(message)}\nsee '{self.prog} --help'\n",
        )

    def suggestion(self, message: str) -> str:
        """`` (did you mean --noise-mm?)`` for the words of ``message`` that are close to an
        option or a choice of this parser; empty if none is."""
        if message.startswith("unrecognized arguments: "):
            words = [w.split("=")[0] for w in message.split(": ", 1)[1].split() if w[:1] == "-"]
            valid: list[str] = list(self._option_string_actions)
        else:
            invalid = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
            if invalid is None:
                return ""
            words, valid = [invalid.group(1)], re.findall(r"'?([^', ]+)'?", invalid.group(2))
        close = [m[0] for w in words if (m := difflib.get_close_matches(w, valid, 1, 0.6))]
        return f" (did you mean {' or '.join(close)}?)" if close else ""


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The subcommand parsers of ``parser`` by name (empty without subcommands)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}
