"""The parsers of the jobs, built from :data:`pinocal.jobs.option_table.TABLE` (one
``add_argument`` per row, in the table's order) and the options dataclass from parsed arguments."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pinocal.cli.arguments import DeprecatedAlias, numbers, vector6
from pinocal.jobs.option_table import GROUPS, Option, options_of

#: The argparse type of each kind of option (``str`` and ``flag``: none).
TYPES: dict[str, Callable[[str], Any]] = {
    "int": int,
    "float": float,
    "path": Path,
    "paths": Path,
    "vector6": vector6,
    "vector3": numbers(3, "x,y,z"),
}


def add_options(parser: argparse.ArgumentParser, job: str) -> None:
    """Every option of ``job`` on ``parser``, with its flags, type, default, help and group."""
    groups: dict[str, argparse._MutuallyExclusiveGroup] = {}
    for option in options_of(job):
        where: argparse.ArgumentParser | argparse._MutuallyExclusiveGroup = parser
        if option.group is not None:
            if option.group not in groups:
                groups[option.group] = parser.add_mutually_exclusive_group(
                    required=GROUPS[option.group]
                )
            where = groups[option.group]
        where.add_argument(*option.flags, **_keywords(option))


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
    if option.required:
        kwargs["required"] = True
    if option.deprecated:
        kwargs.update(action=DeprecatedAlias, old=option.deprecated)
    return kwargs


def values(args: argparse.Namespace, job: str) -> dict[str, Any]:
    """The parsed value of each option of ``job``, by name (what its options dataclass takes)."""
    return {option.name: getattr(args, option.name) for option in options_of(job)}
