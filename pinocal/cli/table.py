"""The parsers of the jobs, built from the fields of their options dataclasses
(:func:`pinocal.jobs.declare.options_of`: one ``add_argument`` per field, in the ``--help``
order), and the options dataclass from parsed arguments.

    add_options(parser, CalibrateOptions)             # the flags of every field
    options = CalibrateOptions(**values(args, CalibrateOptions))

The parser remembers the class it was built from (``parser.get_default("options_class")``), so
that ``scripts/cli_grammar.py`` reads the same declarations.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pinocal.cli.arguments import DeprecatedAlias, floor, markers, numbers, vector6
from pinocal.jobs.declare import options_of
from pinocal.jobs.option_table import GROUPS, Option

#: The argparse type of each kind of option (``str`` and ``flag``: none).
TYPES: dict[str, Callable[[str], Any]] = {
    "int": int,
    "float": float,
    "path": Path,
    "paths": Path,
    "vector6": vector6,
    "vector3": numbers(3, "x,y,z"),
    "numbers2": numbers(2),
    "numbers6": numbers(6),
    "markers": markers,
    "floor": floor,
}
#: The parser default that names the options class a parser was built from.
CLASS = "options_class"


def add_options(parser: argparse.ArgumentParser, cls: type) -> None:
    """Every option of the options dataclass ``cls`` on ``parser``, with its flags, type,
    default, help and group."""
    groups: dict[str, argparse._MutuallyExclusiveGroup] = {}
    for option in options_of(cls):
        where: argparse.ArgumentParser | argparse._MutuallyExclusiveGroup = parser
        if option.group is not None:
            if option.group not in groups:
                groups[option.group] = parser.add_mutually_exclusive_group(
                    required=GROUPS[option.group]
                )
            where = groups[option.group]
        where.add_argument(*option.flags, **_keywords(option))
    parser.set_defaults(**{CLASS: cls})


def _keywords(option: Option) -> dict[str, Any]:
    """``add_argument``'s keywords for ``option``."""
    kwargs: dict[str, Any] = {"dest": option.name, "help": option.help.replace("%", "%%")}
    if option.kind == "flag":
        return {**kwargs, "action": "store_true"}
    if option.kind in TYPES:
        kwargs["type"] = TYPES[option.kind]
    if option.kind == "paths":
        kwargs["nargs"] = "+"
    for name in ("default", "metavar", "choices"):
        if getattr(option, name) is not None:
            kwargs[name] = getattr(option, name)
    if not option.flags[0].startswith("-"):  # a positional argument: its name is its dest
        del kwargs["dest"]
    elif option.required:
        kwargs["required"] = True
    if option.deprecated:
        kwargs.update(action=DeprecatedAlias, old=option.deprecated)
    return kwargs


def values(args: argparse.Namespace, cls: type) -> dict[str, Any]:
    """The parsed value of each option of ``cls``, by name (what ``cls`` takes)."""
    return {option.name: getattr(args, option.name) for option in options_of(cls)}
