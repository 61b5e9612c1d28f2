"""Option values given as Python keywords, converted and checked as the command line would:
numbers from numbers or their text, paths from strings, choices against their set, poses and
points as their six or three numbers. The messages name the keyword and what is valid."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from pinocal.exceptions import InvalidInput
from pinocal.jobs.declare import options_of
from pinocal.jobs.option_table import Option

T = TypeVar("T")
_VECTORS = {
    "vector6": (6, "six numbers x, y, z, roll, pitch, yaw"),
    "vector3": (3, "three numbers x, y, z"),
    "numbers6": (6, "six numbers"),
    "numbers2": (2, "two numbers"),
}


def options_from_keywords(cls: type[T], values: Mapping[str, Any]) -> T:
    """The options dataclass ``cls`` (of the job ``cls.job``) from keyword ``values`` (the
    defaults for the rest).

    Raises:
        InvalidInput: For a keyword the job does not take (listing those it takes), a value not
            of the option's kind, or not one of its choices (:func:`normalise`).
    """
    valid = {option.name for option in options_of(cls)}
    unknown = sorted(set(values) - valid)
    if unknown:
        job = getattr(cls, "job", cls.__name__)
        raise InvalidInput(
            f"unknown option(s) {', '.join(unknown)} of {job}; valid: {', '.join(sorted(valid))}"
        )
    return cls(**values)


def normalise(options: object) -> None:
    """Convert each option on the frozen options dataclass ``options`` in place (its
    ``__post_init__``): as the command line's parser would give it (:func:`converted_value`)."""
    for option in options_of(type(options)):
        value = converted_value(option, getattr(options, option.name))
        object.__setattr__(options, option.name, value)  # frozen: only while it is made


def robot_values(
    robot: str | Path | None,
    urdf: str | Path | None,
    frame: str | None,
    offset: tuple[float, float, float, float, float, float] | None,
    observation: str,
) -> dict[str, Any]:
    """The robot and kind options of the jobs (``--robot | --urdf``, ``--frame``, ``--offset``,
    ``--observation``) by their names, from the keywords of the Python API."""
    return {
        "robot": robot,
        "urdf": urdf,
        "camera_frame": frame,
        "camera_offset": offset,
        "observation": observation,
    }


def converted_value(option: Option, value: Any) -> Any:  # noqa: ANN401
    """``value`` as the command line's parser would give it for ``option``."""
    if value is None or isinstance(value, bool):
        return value
    if option.kind == "paths":
        items = [value] if isinstance(value, (str, Path)) else list(value)
        return tuple(_item(option, item) for item in items)
    if option.kind in _VECTORS:
        return _vector(option, value)
    return _item(option, value)


def _item(option: Option, value: Any) -> Any:  # noqa: ANN401
    """One value of ``option``, converted by its kind and checked against its choices."""
    name, kind = option.name, option.kind
    if kind in ("path", "paths"):
        value = Path(value)
    elif kind in ("int", "float"):
        try:
            value = (int if kind == "int" else float)(value)
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"{name}={value!r}: not a number") from exc
    if option.choices is not None and value not in option.choices:
        raise InvalidInput(
            f"{name}={value!r} is not valid; choose from {', '.join(map(str, option.choices))}"
        )
    return value


def _vector(option: Option, value: Any) -> tuple[float, ...]:  # noqa: ANN401
    """A pose (x, y, z, roll, pitch, yaw) or a point (x, y, z) from its numbers or their text."""
    count, what = _VECTORS[option.kind]
    items = value.split(",") if isinstance(value, str) else value
    try:
        vector = tuple(float(v) for v in items)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{option.name}: {what} expected") from exc
    if len(vector) != count or not all(math.isfinite(v) for v in vector):
        raise InvalidInput(f"{option.name}: {what} expected")
    return vector
