"""Solvers behind one front door: :func:`calibrate`."""

from __future__ import annotations

import dataclasses

import numpy as np

from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.fit.problem import Problem
from pinocal.fit.solvers.lm import LMOptions, solve_lm
from pinocal.fit.solvers.pso import PSOOptions, solve_pso
from pinocal.fit.solvers.result import CalibrationResult
from pinocal.progress import Progress

METHODS = ("lm", "pso", "pso+lm")
#: Methods that end with LM, which a robust loss's reweighting (IRLS by LM) continues.
ROBUST_METHODS = ("lm", "pso+lm")

__all__ = [
    "METHODS",
    "ROBUST_METHODS",
    "CalibrationResult",
    "LMOptions",
    "PSOOptions",
    "calibrate",
    "check_method",
]


def check_method(method: str, robust_loss: str = "off") -> str:
    """Return ``method`` if it is a solver that can carry the robust loss ``robust_loss``.

    The robust loss is applied by reweighted Levenberg-Marquardt fits
    (:func:`pinocal.fit.robust.robust_calibrate`); PSO minimises the plain least-squares cost.
    ``pso`` with a robust loss would hand the numbers to LM while still being called PSO, so it
    is refused.

    Raises:
        InvalidName: Not a method (the message lists them).
        InvalidInput: ``pso`` with a robust loss other than ``off`` (the message says what to
            give instead).
    """
    if method not in METHODS:
        raise InvalidName("method", method, METHODS)
    if robust_loss != "off" and method not in ROBUST_METHODS:
        raise InvalidInput(
            f"--method {method} minimises the plain least-squares cost and cannot apply the "
            f"robust {robust_loss} loss (its reweighting runs Levenberg-Marquardt): give "
            f"--robust off with --method {method}, or a robust loss with --method "
            + " or ".join(ROBUST_METHODS)
        )
    return method


def calibrate(
    problem: Problem,
    method: str = "lm",
    *,
    rng: np.random.Generator | None = None,
    lm: LMOptions = LMOptions(),
    pso: PSOOptions = PSOOptions(),
    show_progress: bool = False,
) -> CalibrationResult:
    """Identify the problem's free parameters.

    Args:
        problem: What to fit.
        method: ``lm`` (Levenberg-Marquardt, analytic Jacobian), ``pso`` (the paper's particle
            swarm) or ``pso+lm`` (PSO, then LM from its best particle).
        rng: Random generator, required by the PSO methods.
        lm, pso: Solver settings.
        show_progress: Show a progress bar.

    Returns:
        The result of the last solver run; for ``pso+lm`` its history and counts include PSO's.
    """
    if method not in METHODS:
        raise InvalidName("method", method, METHODS)
    if method == "lm":
        with Progress(lm.max_iterations, "LM", show_progress) as bar:
            return solve_lm(problem, options=lm, progress=bar)
    if rng is None:
        raise ValueError("method 'pso' needs rng=np.random.default_rng(seed)")
    with Progress(pso.max_iterations, "PSO", show_progress) as bar:
        first = solve_pso(problem, rng, pso, progress=bar)
    if method == "pso":
        return first
    second = solve_lm(problem, first.x, lm)
    return dataclasses.replace(
        second,
        method="pso+lm",
        initial_cost=first.initial_cost,
        nfev=first.nfev + second.nfev,
        nit=first.nit + second.nit,
        time_s=first.time_s + second.time_s,
        cost_history=np.concatenate([first.cost_history, second.cost_history[1:]]),
    )
