"""The one result type every solver returns."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CalibrationResult:
    """Outcome of one identification.

    Attributes:
        method: Solver name (``lm``, ``pso``, ``pso+lm``).
        x: Final unknowns (identified errors, then plate correction if any), shape (size,).
        parameters: Full error-model vector with fixed parameters at p0, shape (n,) [m, rad].
        names: Names of the error-model parameters.
        cost: Final cost H [m^2]; initial_cost the cost at the start.
        success: Whether the solver met its convergence criterion.
        message: Why it stopped.
        nfev: Number of cost (or residual) evaluations; njev of Jacobian evaluations.
        nit: Iterations.
        cost_history: Best cost after each iteration, starting with the initial one.
        time_s: Wall time [s].
    """

    method: str
    x: np.ndarray
    parameters: np.ndarray
    names: tuple[str, ...]
    cost: float
    initial_cost: float
    success: bool
    message: str
    nfev: int
    njev: int
    nit: int
    cost_history: np.ndarray
    time_s: float

    @property
    def time_per_iteration_s(self) -> float:
        """Mean wall time of one iteration [s] (time_s / nit)."""
        return self.time_s / max(self.nit, 1)

    def as_dict(self) -> dict[str, float]:
        """{name: value} of the full parameter vector."""
        return {n: float(v) for n, v in zip(self.names, self.parameters, strict=True)}
