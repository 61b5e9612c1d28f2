"""Option values given from Python, converted as the command line's parser gives them: paths from
strings, fixed-length vectors from numbers or their comma-separated text, choices checked
against their set. For the options dataclasses of ``plan``, ``demo``, ``view``, ``detect`` and
``example`` (their ``__post_init__``); the messages name the keyword and what is valid."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pinocal.exceptions import InvalidInput


def set_field(options: object, name: str, value: Any) -> None:  # noqa: ANN401
    """Set the field ``name`` of the frozen dataclass ``options`` (only while it is made)."""
    object.__setattr__(options, name, value)


def path(value: Any) -> Path | None:  # noqa: ANN401
    """A path from a string or a path; None stays None."""
    return None if value is None else Path(value)


def vector(name: str, value: Any, count: int, what: str) -> tuple[float, ...] | None:  # noqa: ANN401
    """``count`` finite numbers from a sequence or their comma-separated text; None stays None.

    Args:
        name: The keyword, for the message.
        value: The numbers, their text (``"0.1,0,0.3"``) or None.
        count: How many numbers.
        what: What they are, for the message (``"x, y, z, roll, pitch, yaw"``).
    """
    if value is None:
        return None
    items = value.split(",") if isinstance(value, str) else value
    try:
        numbers = tuple(float(v) for v in items)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{name}: {count} numbers {what} expected") from exc
    if len(numbers) != count or not all(math.isfinite(v) for v in numbers):
        raise InvalidInput(f"{name}: {count} numbers {what} expected")
    return numbers


def number(name: str, value: Any, kind: type = float) -> Any:  # noqa: ANN401
    """``value`` as an ``int`` or ``float`` (``kind``); None stays None."""
    if value is None:
        return None
    try:
        return kind(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{name}={value!r}: not a number") from exc


def choice(name: str, value: str, choices: Sequence[str]) -> str:
    """``value`` if it is one of ``choices``, else :class:`InvalidInput` listing them."""
    if value not in choices:
        raise InvalidInput(f"{name}={value!r} is not valid; choose from {', '.join(choices)}")
    return value


def one_of(options: object, first: str, second: str, what: str) -> None:
    """Exactly one of the fields ``first`` and ``second`` is given (``what`` says what each is,
    as ``"robot= (a name) or urdf= (a path)"``)."""
    if (getattr(options, first) is None) == (getattr(options, second) is None):
        raise InvalidInput(f"give one of {what}")
