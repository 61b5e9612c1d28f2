"""Options declared once: the typed field of a job's frozen options dataclass is the option.

A field made with :func:`option` carries its command-line flags, help, unit, metavar, choices,
mutually exclusive group and deprecated spellings in its metadata; its name is the keyword and the
parser's ``dest``, its annotation the kind of its value, its default the value when not given.
:func:`options_of` reads a class's fields back as :class:`~pinocal.jobs.option_table.Option`
records, from which ``pinocal.cli.table`` builds the parser, :mod:`pinocal.jobs.keywords` converts
Python keywords, and ``scripts/cli_grammar.py`` prints the grammar table. Which jobs take an
option is which options classes have the field: options shared by jobs live once in the frozen
bases of :mod:`pinocal.jobs.base_options`, which the jobs' options inherit.

The API (stable; the other jobs declare their options so)::

    from dataclasses import dataclass
    from typing import ClassVar

    from pinocal.jobs.base_options import OutputOptions, RobotOptions
    from pinocal.jobs.declare import option

    @dataclass(frozen=True, kw_only=True)
    class PlanOptions(RobotOptions, OutputOptions):
        job: ClassVar[str] = "plan"  # the subcommand, for messages
        out: Path = option("--out", help="plan CSV to write")  # no default: required
        n_poses: int = option("--n-poses", default=40, help="configurations (default 40)")
        plate: tuple[float, ...] | None = option(
            "--plate", kind="vector6", unit="m, rad", metavar="X,Y,Z,R,P,Y", help="..."
        )
        #: the --help order's head, where it is not the field order (the bases' fields come
        #: first): these names first, then the other fields in field order
        help_order: ClassVar[tuple[str, ...]] = (
            "robot", "urdf", "camera_frame", "camera_offset", "n_poses", "plate", "out"
        )  # then force, quiet

        def __post_init__(self) -> None:
            normalise(self)  # pinocal.jobs.keywords: convert as the command line would

- ``option(*flags, default=REQUIRED, help, kind=None, unit="", metavar=None, choices=None,
  required=False, group=None, deprecated=())`` returns a ``dataclasses.field``. ``kind`` is
  inferred from the annotation (``bool`` flag, ``int``, ``float``, ``str``, ``Path`` path,
  ``tuple[Path, ...]`` paths; ``None`` allowed); give it where the annotation is ambiguous
  (``vector6``, ``vector3`` for ``tuple[float, ...]``). ``required=True`` makes a flag the command
  line needs while Python has a default (``calibrate``'s ``out``); a field without default is
  required in both. ``group`` is a key of :data:`~pinocal.jobs.option_table.GROUPS`.
- ``options_of(cls)`` the :class:`Option` records of ``cls``'s options, in its ``--help`` order:
  the fields ``cls.help_order`` names (if the class sets it), then the others in field order
  (dataclasses' order: the bases' fields, the last-listed base's first, then the class's own).
  A new option is one field; ``help_order`` only places it in ``--help``.
- ``defaults(cls)`` each option's value when not given, by name.
- ``pinocal.cli.table.add_options(parser, cls)`` / ``values(args, cls)`` on the CLI side.

Plain Python (dataclasses, typing, pathlib): ``pinocal --help`` imports it.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from pathlib import Path
from typing import Any, Union

from pinocal.jobs.option_table import GROUPS, KINDS, Option

#: The metadata key of a declared option's attributes.
KEY = "pinocal.option"
#: ``option``'s default for a field without default (required in Python and on the command line).
REQUIRED: Any = dataclasses.MISSING
#: The kind of each unambiguous annotation (``X | None`` is read as ``X``).
_KIND_OF: dict[object, str] = {
    bool: "flag",
    int: "int",
    float: "float",
    str: "str",
    Path: "path",
    tuple[Path, ...]: "paths",
}
_KIND_OF_TEXT = {"bool": "flag", "int": "int", "float": "float", "str": "str", "Path": "path",
                 "tuple[Path, ...]": "paths"}  # fmt: skip


def option(  # noqa: PLR0913 - one keyword per attribute of an option
    *flags: str,
    default: Any = REQUIRED,  # noqa: ANN401 - a value of the option's kind
    help: str,  # noqa: A002 - argparse's word
    kind: str | None = None,
    unit: str = "",
    metavar: str | None = None,
    choices: tuple[str, ...] | None = None,
    required: bool = False,
    group: str | None = None,
    deprecated: tuple[str, ...] = (),
) -> Any:  # noqa: ANN401 - a dataclasses.field, typed as its value for the annotation
    """A dataclass field that declares an option (see the module's docstring).

    Args:
        flags: Its spellings on the command line, the first the canonical one.
        default: Its value when not given (none: required).
        help: The ``--help`` text (plain: a ``%`` is a percent sign).
        kind: One of :data:`~pinocal.jobs.option_table.KINDS`; None: from the annotation.
        unit: The unit of its value (``mm``, ``deg``, ``m, rad``; empty for none).
        metavar: The placeholder in ``--help`` (None: argparse's, the name in capitals).
        choices: The valid values, if a closed set.
        required: Whether the command line needs it though it has a default.
        group: A mutually exclusive group of :data:`~pinocal.jobs.option_table.GROUPS`.
        deprecated: Old spellings among ``flags`` (they still work, with a warning).
    """
    if not flags or kind is not None and kind not in KINDS or group not in (None, *GROUPS):
        raise TypeError(f"option {flags}: flags, a kind of {KINDS}, a group of {tuple(GROUPS)}")
    declared = {
        "flags": flags,
        "help": help,
        "kind": kind,
        "unit": unit,
        "metavar": metavar,
        "choices": choices,
        "required": required or default is REQUIRED,
        "group": group,
        "deprecated": deprecated,
    }
    return dataclasses.field(default=default, metadata={KEY: declared})


def options_of(cls: type) -> tuple[Option, ...]:
    """The options of the options dataclass ``cls``, in its ``--help`` order.

    Raises:
        TypeError: For a field not declared with :func:`option`, a kind the annotation does not
            give, or a ``help_order`` that does not name each field once.
    """
    if cls not in _READ:
        _READ[cls] = _read(cls)
    return _READ[cls]


_READ: dict[type, tuple[Option, ...]] = {}  # each class's options, read once


def _read(cls: type) -> tuple[Option, ...]:
    """The options of ``cls`` (:func:`options_of`), read from its fields."""
    records = {f.name: _record(f) for f in dataclasses.fields(cls)}
    order = getattr(cls, "help_order", None) or ()
    unknown = [name for name in order if name not in records]
    if unknown or len(set(order)) != len(order):
        raise TypeError(
            f"{cls.__name__}.help_order must name fields, each once: {list(order)} "
            f"(not fields: {unknown})"
        )
    rest = [name for name in records if name not in order]
    return tuple(records[name] for name in (*order, *rest))


def defaults(cls: type) -> dict[str, Any]:
    """Each option of ``cls`` by name: its value when not given (None for a required one)."""
    return {o.name: o.default for o in options_of(cls)}


def _record(f: dataclasses.Field) -> Option:
    """The option a field declares."""
    declared = f.metadata.get(KEY)
    if declared is None:
        raise TypeError(f"field {f.name}: not declared with pinocal.jobs.declare.option")
    kind = declared["kind"] or _kind(f.type)
    if kind is None:
        raise TypeError(f"field {f.name}: give kind= (its annotation {f.type} is ambiguous)")
    default = None if f.default is dataclasses.MISSING else f.default
    attributes = {k: v for k, v in declared.items() if k != "kind"}
    return Option(name=f.name, kind=kind, default=default, **attributes)


def _kind(annotation: object) -> str | None:
    """The kind of an annotation (``X`` or ``X | None``), None if it does not say.

    Under ``from __future__ import annotations`` the annotation is its text, read as written
    (not evaluated: ``pinocal --help`` stays quick); else the type itself."""
    if isinstance(annotation, str):
        named = [part.strip() for part in annotation.split("|")]
        named = [part for part in named if part != "None"]
        return _KIND_OF_TEXT.get(named[0]) if len(named) == 1 else None
    if typing.get_origin(annotation) in (Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if len(args) != 1:
            return None
        annotation = args[0]
    return _KIND_OF.get(annotation)
