"""The grammar of pinocal's command line, read from the parsers themselves: one row per subcommand.

Columns: ``--out`` (what it writes), ``--force``, ``--quiet``, ``--seed``, ``--robot/--urdf``,
``--frame/--offset``, ``--error-model`` (its levels), which usage a wrong flag prints, and where
its options are declared ("fields": the fields of its options dataclass, from which its parser
is built, :mod:`pinocal.jobs.declare`; the cells then read those declarations; "parser": written
in its parser, the cells read its actions). "shared" means the option has the one spelling and
help text of ``pinocal.jobs.option_table`` (the helpers of ``pinocal.cli.arguments`` use them for
the other subcommands); "n/a" says why the option has no meaning there. The usage column runs
``pinocal <sub> <its required arguments> --no-such-flag`` and reports whose usage came out.

    python scripts/cli_grammar.py
"""

from __future__ import annotations

import argparse
import contextlib
import io

from pinocal.cli import build_parser, main
from pinocal.cli.arguments import subcommands
from pinocal.cli.table import CLASS
from pinocal.jobs import option_table as shared
from pinocal.jobs.declare import options_of
from pinocal.jobs.option_table import Option

#: Why an option is absent where it is (a missing option without a reason is a defect).
NOT_APPLICABLE = {
    ("demo", "--robot"): "n/a: the paper's space arm",
    ("demo", "--error-model"): "n/a: the paper's two cases",
    ("view", "--seed"): "n/a: nothing random",
    ("view", "--robot"): "n/a: read from the folder",
    ("view", "--error-model"): "n/a: read from the folder",
    ("detect", "--seed"): "n/a: nothing random",
    ("detect", "--robot"): "n/a: joints file or bag",
    ("detect", "--error-model"): "n/a: no model fitted",
    ("compensate", "--seed"): "n/a: nothing random",
    ("compensate", "--error-model"): "n/a: read from the calibration",
    ("example", "--robot"): "n/a: the example's robot",
    ("example", "--error-model"): "n/a: the default ladder",
    ("check", "--seed"): "n/a: nothing random",
    ("check", "--robot"): "n/a: read from the folder",
    ("check", "--error-model"): "n/a: read from the folder",
}
NOT_APPLICABLE.update({(name, "--frame"): why for (name, flag), why in NOT_APPLICABLE.items()
                       if flag == "--robot"})  # fmt: skip
#: Subcommands that are groups of actions (``pinocal ros capture``): not a row here; their
#: actions use the same helpers, checked in tests/test_ros_cli.py.
GROUPS = {"ros": "capture, compensate, description: tests/test_ros_cli.py"}
COLUMNS = ("--out", "--force", "--quiet", "--seed", "--robot", "--frame", "--error-model")
HEADERS = (
    "--out",
    "--force",
    "--quiet",
    "--seed",
    "--robot/--urdf",
    "--frame/--offset",
    "--error-model",
    "bad flag prints",
    "declared in",
)


def option(parser: argparse.ArgumentParser, flag: str) -> argparse.Action | None:
    """The action of ``flag`` in ``parser`` (None if absent)."""
    return parser._option_string_actions.get(flag)


def declarations(parser: argparse.ArgumentParser) -> dict[str, Option]:
    """Each flag of ``parser`` and its option: the fields of the options dataclass the parser was
    built from (:func:`pinocal.jobs.declare.options_of`), else read from its actions."""
    cls = parser.get_default(CLASS)
    if cls is not None:
        return {flag: o for o in options_of(cls) for flag in o.flags}
    return {flag: _from_action(a) for flag, a in parser._option_string_actions.items()}


def _from_action(action: argparse.Action) -> Option:
    """The option an argparse action defines (as much of it as the cells read)."""
    return Option(
        name=action.dest,
        flags=tuple(action.option_strings),
        kind="int" if action.type is int else "str",
        help=(action.help or "").replace("%%", "%"),
        default=action.default,
        choices=None if action.choices is None else tuple(action.choices),
        required=action.required,
    )


def _out(o: Option) -> str:
    kind = "folder" if "folder" in o.help.split(";")[0] else "file"
    flags = "/".join(o.flags)
    when = "required" if o.required else "optional"
    when += f", default {o.default}" if o.default is not None else ""
    return f"{kind} ({when}; {flags})" if flags != "--out" else f"{kind} ({when})"


def cell(name: str, parser: argparse.ArgumentParser, flag: str) -> str:
    """One table cell: how ``flag`` is declared in subcommand ``name``."""
    declared = declarations(parser)
    o = declared.get(flag)
    if o is None:
        return NOT_APPLICABLE.get((name, flag), "MISSING")
    if flag == "--out":
        return _out(o)
    if flag == "--force":
        return "shared" if o.help == shared.FORCE_HELP else "DIFFERENT"
    if flag == "--quiet":
        same = o.help == shared.QUIET_HELP and "-q" in o.flags
        return "shared (-q)" if same else "DIFFERENT"
    if flag == "--seed":
        same = o.help.startswith(shared.SEED_HELP) and o.default == 0
        return "shared (0)" if same else "DIFFERENT"
    if flag == "--robot":
        urdf = declared.get("--urdf")
        same = o.help == shared.ROBOT_HELP and urdf is not None
        return "shared" if same and urdf.help == shared.URDF_HELP else "DIFFERENT"
    if flag == "--frame":
        offset = declared.get("--offset")
        same = o.help == shared.FRAME_HELP and offset is not None
        return "shared" if same and offset.help == shared.OFFSET_HELP else "DIFFERENT"
    levels = [c for c in o.choices or () if c != "auto"]
    described = all(f"{c} ({shared.LEVEL_WORDS[c]}" in o.help for c in levels)
    extra = "+auto" if "auto" in (o.choices or ()) else ""
    return f"{len(levels)} levels{extra}" if described else "DIFFERENT"


def required_argv(parser: argparse.ArgumentParser) -> list[str]:
    """Placeholder values of ``parser``'s required arguments (enough to get past them)."""
    argv: list[str] = []
    grouped = {a for g in parser._mutually_exclusive_groups for a in g._group_actions}
    for group in parser._mutually_exclusive_groups:
        if group.required:
            argv += _placeholder(group._group_actions[0])
    for action in parser._actions:
        if action not in grouped and (action.required or not action.option_strings):
            argv += _placeholder(action)
    return argv


def _placeholder(action: argparse.Action) -> list[str]:
    value = "1" if action.type is int else "x"
    return [value] if not action.option_strings else [action.option_strings[0], value]


def bad_flag_usage(name: str, parser: argparse.ArgumentParser) -> str:
    """``usage: pinocal <name>`` if a wrong flag prints the subcommand's usage, else what came."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.suppress(SystemExit):
        main([name, *required_argv(parser), "--no-such-flag"])
    lines = err.getvalue().splitlines()
    usage = " ".join(lines[0].split()[:3]) if lines else "(nothing)"
    ok = "unrecognized arguments: --no-such-flag" in err.getvalue()
    return usage if ok else f"{usage} (other error)"


def commands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The subcommands of ``parser`` that are not groups (:data:`GROUPS`)."""
    return {k: v for k, v in subcommands(parser).items() if k not in GROUPS}


def rows() -> list[list[str]]:
    """The table: one row per subcommand, in the order ``pinocal --help`` lists them."""
    table = []
    for name, parser in commands(build_parser()).items():
        cells = [cell(name, parser, flag) for flag in COLUMNS]
        where = "parser" if parser.get_default(CLASS) is None else "fields"
        table.append([name, *cells, bad_flag_usage(name, parser), where])
    return table


def markdown(table: list[list[str]]) -> str:
    """The table as Markdown."""
    header = ["subcommand", *HEADERS]
    widths = [max(len(r[k]) for r in [header, *table]) for k in range(len(header))]

    def line(row: list[str]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) + " |"

    rule = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
    return "\n".join([line(header), rule, *(line(r) for r in table)])


if __name__ == "__main__":
    print(markdown(rows()))
