"""Each measurement matched in time to the joint state it belongs to, or refused with a reason.

A tracker or camera stamps its message with the time the pose was true (``header.stamp``); it
arrives ``latency`` later. The joint values at that stamp are interpolated linearly between the two
``/joint_states`` readings around it. A measurement is refused (:class:`Refusal`, naming its topic
and age) when it is stale (received more than ``max_age`` after its stamp), when no readings lie
within ``max_gap`` on both sides of its stamp (the joint states stopped, or the clocks disagree),
or when the joints at its stamp are outside the tolerance of the command (the arm moved).
"""

from __future__ import annotations

import bisect
from collections import deque
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pinocal.exceptions import InvalidInput


@dataclass(frozen=True)
class MatchOptions:
    """Attributes:
    max_age: Largest delay from a measurement's stamp to its arrival [s].
    max_gap: Largest time from its stamp to the joint readings around it [s].
    timeout: Longest wait for an accepted measurement (or a joint state) before the sensor is
        said to have stopped [s].
    """

    max_age: float = 0.5
    max_gap: float = 0.05
    timeout: float = 2.0

    def __post_init__(self) -> None:
        for name in ("max_age", "max_gap", "timeout"):
            if not getattr(self, name) > 0:
                raise InvalidInput(f"{name} must be > 0 s, got {getattr(self, name)}")


@dataclass(frozen=True)
class Refusal:
    """Why a measurement was not used: its topic, its age [s] and the reason."""

    topic: str
    age: float
    reason: str

    def __str__(self) -> str:
        return f"{self.topic}: measurement {self.age * 1e3:.0f} ms old refused: {self.reason}"


class JointHistory:
    """The recent ``/joint_states`` readings: (stamp [s], one value per joint), in time order."""

    def __init__(self, horizon: float = 5.0):
        self.horizon = horizon
        self.times: deque[float] = deque()
        self.values: deque[np.ndarray] = deque()
        self.last_received: float | None = None

    def add(self, stamp: float, values: npt.ArrayLike, received: float | None = None) -> None:
        """Add a reading (an out-of-order one is dropped); forget those past the horizon."""
        if self.times and stamp <= self.times[-1]:
            return
        self.times.append(float(stamp))
        self.values.append(np.asarray(values, dtype=float).copy())
        self.last_received = stamp if received is None else received
        while self.times and self.times[0] < stamp - self.horizon:
            self.times.popleft()
            self.values.popleft()

    def latest(self) -> tuple[float, np.ndarray] | None:
        """The newest reading, or None."""
        return (self.times[-1], self.values[-1]) if self.times else None

    def at(self, stamp: float, max_gap: float) -> np.ndarray | None:
        """The joint values at ``stamp``, interpolated; None without readings within ``max_gap``
        on both sides (an exact hit needs only itself)."""
        times = list(self.times)
        k = bisect.bisect_left(times, stamp)
        if k < len(times) and times[k] == stamp:
            return self.values[k].copy()
        if k == 0 or k == len(times):
            return None
        t0, t1 = times[k - 1], times[k]
        if stamp - t0 > max_gap or t1 - stamp > max_gap:
            return None
        w = (stamp - t0) / (t1 - t0)
        return (1 - w) * self.values[k - 1] + w * self.values[k]


def match(
    history: JointHistory,
    topic: str,
    stamp: float,
    received: float,
    error_of: object,
    tolerance: float,
    options: MatchOptions,
) -> np.ndarray | Refusal | None:
    """The joint values of a measurement, a :class:`Refusal`, or None (not decidable yet: the
    reading after its stamp has not arrived).

    Args:
        history: The joint readings.
        topic: The measurement's topic, for the refusal.
        stamp: Its stamp [s].
        received: When it arrived [s].
        error_of: ``error_of(values) -> |values - command|`` per joint (the settle detector's).
        tolerance: Largest accepted error [rad or m].
        options: Ages and gaps.
    """
    age = received - stamp
    if age > options.max_age:
        return Refusal(topic, age, f"stale (older than {options.max_age:g} s)")
    values = history.at(stamp, options.max_gap)
    if values is None:
        newest = history.latest()
        if newest is not None and newest[0] < stamp and received - newest[0] <= options.max_gap:
            return None  # the next joint state will come
        return Refusal(
            topic,
            age,
            f"no /joint_states within {options.max_gap * 1e3:.0f} ms of its stamp (the joint "
            "states stopped, or the two clocks are not synchronised)",
        )
    error = float(np.max(error_of(values), initial=0.0))  # type: ignore[operator]
    if error > tolerance:
        return Refusal(
            topic, age, f"the joints were {error:.4g} from the command (tolerance {tolerance:g})"
        )
    return values
