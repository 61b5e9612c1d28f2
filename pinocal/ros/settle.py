"""When the arm has arrived: every joint within a tolerance of the command for a dwell time.

Fed with the ``/joint_states`` readings as they come ((t, values) with t the message stamp [s]),
:class:`SettleDetector` says settled once the readings have stayed within ``tolerance`` of the
commanded values, on every joint, for ``dwell`` seconds without a break; a reading outside
restarts the dwell. A continuous joint's difference is wrapped to [-pi, pi].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pinocal.exceptions import InvalidInput


@dataclass(frozen=True)
class SettleOptions:
    """Attributes:
    tolerance: Largest |reading - command| of any joint [rad or m].
    dwell: How long the readings must stay within it [s].
    timeout: Longest wait after the motion's duration before the arm is said not to arrive [s].
    """

    tolerance: float = 1e-3
    dwell: float = 0.5
    timeout: float = 10.0

    def __post_init__(self) -> None:
        for name in ("tolerance", "timeout"):
            if not getattr(self, name) > 0:
                raise InvalidInput(f"settle {name} must be > 0, got {getattr(self, name)}")
        if not self.dwell >= 0:
            raise InvalidInput(f"settle dwell must be >= 0 s, got {self.dwell}")


class SettleDetector:
    """Whether the readings have settled at ``target`` (see the module docstring).

    Args:
        target: The command, one value per joint [rad or m].
        options: Tolerance and dwell.
        wrap: Which joints are continuous (their difference wrapped), (n,) bool.
    """

    def __init__(self, target: npt.ArrayLike, options: SettleOptions, wrap: npt.ArrayLike):
        self.target = np.asarray(target, dtype=float)
        self.options = options
        self.wrap = np.asarray(wrap, dtype=bool)
        self.since: float | None = None
        self.last_error = np.inf

    def error(self, values: npt.ArrayLike) -> np.ndarray:
        """|reading - command| per joint [rad or m]."""
        d = np.asarray(values, dtype=float) - self.target
        d[self.wrap] = (d[self.wrap] + np.pi) % (2 * np.pi) - np.pi
        return np.abs(d)

    def update(self, t: float, values: npt.ArrayLike) -> bool:
        """Add a reading at time t [s]; True once settled."""
        error = self.error(values)
        self.last_error = float(error.max(initial=0.0))
        if self.last_error > self.options.tolerance:
            self.since = None
            return False
        if self.since is None:
            self.since = t
        return t - self.since >= self.options.dwell

    def worst(self, values: npt.ArrayLike, names: tuple[str, ...]) -> str:
        """The joint farthest from the command, for a message: ``name X rad from the command``."""
        error = self.error(values)
        j = int(np.argmax(error))
        return (
            f"{names[j]} is {error[j]:.4g} from the command (tolerance {self.options.tolerance:g})"
        )
