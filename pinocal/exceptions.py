"""The one exception family of pinocal.

Every error that a user can cause derives from :class:`PinocalError` and from the builtin that
matches it, so ``except LookupError`` and ``except PinocalError`` both work.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping


class PinocalError(Exception):
    """Base class of every error pinocal raises on purpose."""


class InvalidInput(PinocalError, ValueError):
    """A value passed by the user is malformed or out of range."""


class InvalidName(PinocalError, LookupError):
    """A frame, joint, robot or parameter name does not exist; the message names the closest valid
    one (``did you mean 'tool0'?``) and lists them all."""

    def __init__(
        self,
        kind: str,
        name: str,
        valid: Iterable[str],
        groups: Mapping[str, Iterable[str]] | None = None,
    ):
        """``groups`` ({heading: names}) lists the valid names by kind (e.g. arms first)."""
        self.kind, self.name = kind, name
        if groups:
            groups = {heading: tuple(names) for heading, names in groups.items()}
            self.valid = tuple(n for names in groups.values() for n in names)
            listed = "; ".join(f"{head}: {', '.join(names)}" for head, names in groups.items())
        else:
            self.valid = tuple(valid)
            listed = ", ".join(self.valid)
        close = difflib.get_close_matches(str(name), self.valid, n=1, cutoff=0.6)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        super().__init__(f"unknown {kind} {name!r}{hint}; valid {kind}s: {listed}")

    def __str__(self) -> str:  # LookupError would otherwise repr() the message
        return str(self.args[0])


class NotIdentifiable(PinocalError, ValueError):
    """The calibration configurations cannot identify the requested parameters."""


class NotConverged(PinocalError, RuntimeError):
    """A solver stopped without meeting its convergence criterion."""
