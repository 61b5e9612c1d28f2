"""Robust fitting: gross errors down-weighted by iteratively reweighted least squares (IRLS).

Each error row's residual is measured in noise units ``u``
(:func:`pinocal.fit.goodness.noise_units`: the RMS of its components in noise standard deviations,
about 1 for clean data). With the
threshold ``c`` (in the same units), a row gets the weight

    huber:   w = 1 if u <= c, else c / u          (convex: bounded influence)
    cauchy:  w = 1 / (1 + (u / c)^2)              (redescending: gross errors lose all influence)

and the weighted problem is solved again by Levenberg-Marquardt from the previous solution until
the weights settle. With Huber, rows below the threshold keep weight exactly 1, so clean data
(no row beyond ``c`` noise units) give exactly the unweighted fit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.fit.goodness import configuration_ids, noise_units
from pinocal.fit.problem import Problem
from pinocal.fit.solvers import CalibrationResult, LMOptions, PSOOptions, calibrate, check_method
from pinocal.fit.solvers.lm import solve_lm
from pinocal.observations.noise import NoiseModel

LOSSES = ("off", "huber", "cauchy")
KEEP = 0.5  # configurations whose rows all weigh at least this place a relative fit's frame


@dataclass(frozen=True)
class RobustOptions:
    """Settings of :func:`robust_calibrate`.

    Attributes:
        loss: ``off`` (plain least squares), ``huber`` or ``cauchy``.
        threshold: Residual beyond which a row is down-weighted [noise units] (> 0).
        max_iterations: Reweighting rounds at most.
        tol: Stop when no weight changes by more than this.
    """

    loss: str = "off"
    threshold: float = 3.0
    max_iterations: int = 20
    tol: float = 1e-3

    def __post_init__(self) -> None:
        if self.loss not in LOSSES:
            raise InvalidName("robust loss", self.loss, LOSSES)
        if not (np.isfinite(self.threshold) and self.threshold > 0):
            raise InvalidInput(
                f"the robust threshold must be a positive number of noise units, got "
                f"{self.threshold}"
            )


def loss_weights(loss: str, units: np.ndarray, threshold: float) -> np.ndarray:
    """IRLS weight of each row for residuals ``units`` [noise units] (see the module docstring)."""
    u = np.asarray(units, dtype=float)
    if loss == "off":
        return np.ones_like(u)
    if loss == "huber":
        return np.where(u <= threshold, 1.0, threshold / np.maximum(u, threshold))
    if loss == "cauchy":
        return 1.0 / (1.0 + (u / threshold) ** 2)
    raise InvalidName("robust loss", loss, LOSSES)


@dataclass(frozen=True)
class Downweighted:
    """A measurement row the robust loss down-weighted.

    Attributes:
        configurations: Pose ids of the configurations of the row (two for a relative pair).
        noise_units: The row's residual at the solution [noise units].
        weight: Its final weight (1 = full, 0 = rejected).
        reason: What the residual looks like.
    """

    configurations: tuple[int, ...]
    noise_units: float
    weight: float
    reason: str

    def as_dict(self) -> dict:
        """The record of calibration.json."""
        return {
            "configuration": self.configurations[0],
            "configurations": list(self.configurations),
            "noise_units": self.noise_units,
            "weight": self.weight,
            "reason": self.reason,
        }

    def line(self) -> str:
        """One line for the summary."""
        which = " & ".join(str(c) for c in self.configurations)
        return (
            f"pose {which}: {self.noise_units:.3g} noise units, weight {self.weight:.3g}: "
            f"{self.reason}"
        )


@dataclass(frozen=True)
class RobustFit:
    """Outcome of :func:`robust_calibrate`.

    Attributes:
        problem: The problem solved last (with its row weights; the input problem if none).
        result: The solver's result on it.
        options: The robust settings.
        units: Residual of each row at the solution [noise units].
        downweighted: The rows beyond the threshold (down-weighted), worst first.
        iterations: Reweighting rounds run.
    """

    problem: Problem
    result: CalibrationResult
    options: RobustOptions
    units: np.ndarray
    downweighted: tuple[Downweighted, ...]
    iterations: int

    def as_dict(self) -> dict:
        """The record of calibration.json."""
        return {
            "loss": self.options.loss,
            "threshold_noise_units": self.options.threshold,
            "iterations": self.iterations,
            "downweighted": [d.as_dict() for d in self.downweighted],
        }


def robust_calibrate(
    problem: Problem,
    noise: NoiseModel,
    options: RobustOptions = RobustOptions(),
    method: str = "lm",
    *,
    rng: np.random.Generator | None = None,
    lm: LMOptions = LMOptions(),
    pso: PSOOptions = PSOOptions(),
    show_progress: bool = False,
) -> RobustFit:
    """Fit ``problem`` with ``method``, then reweight its rows by the robust loss (IRLS, LM).

    Args:
        problem: What to fit (without row weights).
        noise: The assumed noise that defines the noise units.
        options: The loss and its threshold.
        method, rng, lm, pso, show_progress: As :func:`pinocal.fit.solvers.calibrate` (the first
            fit); the reweighted fits use LM with ``lm``.

    Raises:
        InvalidInput: ``pso`` with a robust loss (:func:`pinocal.fit.solvers.check_method`).
    """
    check_method(method, options.loss)
    result = calibrate(problem, method, rng=rng, lm=lm, pso=pso, show_progress=show_progress)
    units = noise_units(problem, result.x, noise)
    weights = loss_weights(options.loss, units, options.threshold)
    if options.loss == "off" or np.all(weights == 1.0):
        return RobustFit(problem, result, options, units, (), 0)
    weighted, iterations = problem, 0
    for iterations in range(1, options.max_iterations + 1):  # noqa: B007 (used after the loop)
        weighted = problem.with_row_weights(weights)
        result = _merge(result, solve_lm(weighted, result.x, lm))
        units = noise_units(problem, result.x, noise)
        new = loss_weights(options.loss, units, options.threshold)
        settled = np.max(np.abs(new - weights)) <= options.tol
        weights = new
        if settled:
            break
    weighted = problem.with_row_weights(weights)
    return RobustFit(
        weighted,
        result,
        options,
        units,
        downweighted_rows(problem, result.x, units, weights, options.threshold),
        iterations,
    )


def _merge(first: CalibrationResult, second: CalibrationResult) -> CalibrationResult:
    """``second`` with the counts and history of both runs."""
    from dataclasses import replace

    return replace(
        second,
        method=first.method,
        initial_cost=first.initial_cost,
        nfev=first.nfev + second.nfev,
        njev=first.njev + second.njev,
        nit=first.nit + second.nit,
        time_s=first.time_s + second.time_s,
        cost_history=np.concatenate([first.cost_history, second.cost_history[1:]]),
    )


def downweighted_rows(
    problem: Problem, x: np.ndarray, units: np.ndarray, weights: np.ndarray, threshold: float
) -> tuple[Downweighted, ...]:
    """The rows beyond the threshold (those the loss down-weights), worst first, with why."""
    ids = configuration_ids(problem)
    pairs = _row_pairs(problem)
    errors = problem.errors(x)
    out = []
    for r in np.argsort(-units, kind="stable"):
        if units[r] <= threshold:
            break
        configurations = tuple(int(ids[k]) for k in pairs[r])
        sensor = getattr(getattr(problem.kind, "words", None), "sensor", "camera")
        why = _why(errors[r], problem.kind.length_unit, sensor == "camera")
        out.append(Downweighted(configurations, float(units[r]), float(weights[r]), why))
    return tuple(out)


def configuration_weights(problem: Problem) -> np.ndarray:
    """Each configuration's smallest row weight, shape (N,) (1 without row weights)."""
    out = np.ones(len(problem.measurements))
    if problem.row_weights is None:
        return out
    for r, configurations in enumerate(_row_pairs(problem)):
        for k in configurations:
            out[k] = min(out[k], problem.row_weights[r])
    return out


def _row_pairs(problem: Problem) -> list[tuple[int, ...]]:
    """The configurations of each error row: one, or the pair of a relative formulation."""
    pairs = getattr(problem.kind, "_pairs", None)
    if pairs:
        return [tuple(p) for p in pairs]
    return [(int(k),) for k in problem.kind.row_configurations()]


def _why(error: np.ndarray, unit: str = "m", camera: bool = True) -> str:
    """What a gross residual row looks like: a flip, or a position and angle off.

    ``unit`` is the kind's length unit: ``m``, or ``px`` for an image point (u, v); ``camera``:
    the pose is a camera's view of a target (a flip is then the planar-target ambiguity; for a
    tracker, a relabelled marker body).
    """
    if unit == "px":
        return (
            f"{float(np.linalg.norm(error)):.3g} px from the model (a wrong detection or point id?)"
        )
    position_mm = 1e3 * float(np.linalg.norm(error[:3]))
    if len(error) != 6:
        return f"{position_mm:.3g} mm from the model (a wrong or swapped marker id?)"
    angle_deg = float(np.rad2deg(np.linalg.norm(error[3:])))
    if angle_deg > 90.0:
        axis = np.round(error[3:] / np.linalg.norm(error[3:]), 2).tolist()
        cause = "planar-target ambiguity" if camera else "a relabelled or symmetric marker body"
        return f"turned {angle_deg:.0f} deg about {axis} from the model: a flipped pose ({cause})?"
    return (
        f"{position_mm:.3g} mm and {angle_deg:.3g} deg from the model: a gross error "
        "(joints logged while the arm moved, a wrong detection)?"
    )


__all__ = [
    "LOSSES",
    "Downweighted",
    "RobustFit",
    "RobustOptions",
    "configuration_weights",
    "loss_weights",
    "robust_calibrate",
]
