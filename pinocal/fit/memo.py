"""The last few evaluations of a calibration problem, by the bytes of their inputs.

A fit evaluates the same point more than once: the covariance linearises where the solver
stopped, a reweighting round of the robust loss starts where the previous one ended, the noise
units read the errors and then the noise blocks at the same poses. A :class:`Memo` keeps the last
few results of one computation, keyed by the exact bytes of what it depends on, so that a repeat
costs a lookup and returns the same arrays, bit for bit. It is shared by a problem and the
problems made from it by re-weighting or choosing other unknowns (:meth:`Problem.with_free`,
:meth:`Problem.with_row_weights`, a prior): they have the same kinematics, observation kind and
reference frame, so the same unweighted errors at the same parameters.

What it returns is read-only (an in-place change by a caller would reach the next caller): a
caller that needs to write copies first.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np

T = TypeVar("T")

#: Results kept per computation: a Levenberg-Marquardt step evaluates a trial point after the
#: accepted one, and the accepted one is the one asked for again.
KEEP = 2


class Memo:
    """A bounded, least-recently-used store of results by key (bytes)."""

    def __init__(self, keep: int = KEEP) -> None:
        self._keep = keep
        self._found: dict[bytes, object] = {}

    def get(self, key: bytes, compute: Callable[[], T]) -> T:
        """The result stored under ``key``, or ``compute()`` (stored, its arrays made
        read-only)."""
        found = self._found.pop(key, None)
        if found is None:
            found = compute()
            _freeze(found)
        self._found[key] = found  # the most recent last
        while len(self._found) > self._keep:
            del self._found[next(iter(self._found))]
        return found  # type: ignore[return-value]


def key(tag: str, *arrays: np.ndarray | tuple[int, ...]) -> bytes:
    """The bytes of ``tag`` and of each array's float64 values (tuples as int64), with their
    lengths: equal keys mean equal inputs."""
    parts = [tag.encode()]
    for a in arrays:
        values = np.asarray(a, dtype=np.int64 if isinstance(a, tuple) else float)
        parts += [len(values).to_bytes(8, "little"), np.ascontiguousarray(values).tobytes()]
    return b"|".join(parts)


def _freeze(found: object) -> None:
    for a in found if isinstance(found, tuple) else (found,):
        if isinstance(a, np.ndarray):
            a.flags.writeable = False
        elif hasattr(a, "homogeneous"):  # a PoseStack
            a.homogeneous.flags.writeable = False
        elif hasattr(a, "blocks"):  # NoiseBlocks
            a.blocks.flags.writeable = a.columns.flags.writeable = False


@dataclass(frozen=True)
class Evaluations:
    """The memos of one problem's evaluations: its poses, its errors, its linearisation, its
    noise blocks (:func:`pinocal.fit.uncertainty.noise_blocks`), and the problem its model
    reproduces exactly (:func:`pinocal.fit.identifiability.consistent_problem`)."""

    poses: Memo = field(default_factory=Memo)
    errors: Memo = field(default_factory=Memo)
    linearised: Memo = field(default_factory=Memo)
    noise_blocks: Memo = field(default_factory=Memo)
    consistent: Memo = field(default_factory=Memo)
