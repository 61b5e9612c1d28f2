"""Levenberg-Marquardt with the analytic Jacobian (Marquardt's diagonal scaling)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pinocal.fit.lapack import cholesky_solve
from pinocal.fit.problem import Problem
from pinocal.fit.solvers.result import CalibrationResult
from pinocal.progress import Progress

#: The smallest damping: small enough that an ill-conditioned but identifiable problem (singular
#: values down to ~1e-7 of the largest, e.g. a 5-joint arm) takes Gauss-Newton steps near the
#: solution instead of converging linearly under lambda diag(A).
LAMBDA_MIN = 1e-20


@dataclass(frozen=True)
class LMOptions:
    """Settings of :func:`solve_lm`.

    Attributes:
        max_iterations: Iteration budget.
        xtol: Stop when |dx| <= xtol (|x| + xtol).
        ftol: Stop when the relative cost decrease of an accepted step, or the decrease the
            linearised model predicts for the next step, is below ftol.
        gtol: Stop when the largest gradient component |J^T r| is below gtol times the cost.
        damping: Initial damping lambda.
    """

    max_iterations: int = 100
    xtol: float = 1e-12
    ftol: float = 1e-14
    gtol: float = 1e-14
    damping: float = 1e-3


def solve_lm(
    problem: Problem,
    x0: npt.ArrayLike | None = None,
    options: LMOptions = LMOptions(),
    progress: Progress | None = None,
) -> CalibrationResult:
    """Minimise the problem's cost H = |r|^2 by Levenberg-Marquardt."""
    start = time.perf_counter()
    x = problem.x0() if x0 is None else np.asarray(x0, dtype=float).copy()
    r, J = problem.residuals_and_jacobian(x)
    A, g = J.T @ J, J.T @ r  # the normal equations, redone only when J changes
    cost = initial = float(r @ r)
    history, lam, nfev, njev = [cost], options.damping, 1, 1
    success, message, it = False, "maximum number of iterations reached", 0
    eager = True
    for it in range(1, options.max_iterations + 1):  # noqa: B007 (used after the loop)
        if np.max(np.abs(g)) <= options.gtol * max(cost, 1e-300) or cost == 0.0:
            success, message = True, "gradient below gtol"
            break
        dx = _damped_step(A, g, lam)
        # The Gauss-Newton model's decrease for dx: H - |r + J dx|^2 = -(2 g.dx + dx.A dx).
        predicted = -(2 * (g @ dx) + dx @ (A @ dx))
        if predicted <= options.ftol * cost:  # no step can do better than rounding: converged
            success, message = True, "predicted cost decrease below ftol"
            break
        x_new = x + dx
        # After an accepted step the next is likely accepted too: evaluate the Jacobian with
        # the residuals at once (one kinematics pass); after a rejection, the cost alone.
        linearised = problem.residuals_and_jacobian(x_new) if eager else None
        if linearised is not None:
            cost_new, njev = float(linearised[0] @ linearised[0]), njev + 1
        else:
            cost_new = problem.cost(x_new)
        nfev += 1
        eager = cost_new < cost
        if cost_new < cost:
            decrease = (cost - cost_new) / cost
            x, cost, lam = x_new, cost_new, max(lam / 10, LAMBDA_MIN)
            if linearised is None:
                linearised, njev = problem.residuals_and_jacobian(x), njev + 1
            r, J = linearised
            A, g = J.T @ J, J.T @ r
            if decrease < options.ftol:
                success, message = True, "relative cost decrease below ftol"
                break
        else:
            lam *= 10
            if lam > 1e16:
                success, message = False, "damping diverged: no step lowers the cost"
                break
        history.append(cost)
        if progress:
            progress.update(1, cost=cost)
        if math.sqrt(dx @ dx) <= options.xtol * (math.sqrt(x @ x) + options.xtol):
            success, message = True, "step below xtol"
            break
    history.append(cost)
    return CalibrationResult(
        method="lm",
        x=x,
        parameters=problem.parameters(x),
        names=problem.error_model.names,
        cost=cost,
        initial_cost=initial,
        success=success,
        message=message,
        nfev=nfev,
        njev=njev,
        nit=it,
        cost_history=np.array(history),
        time_s=time.perf_counter() - start,
    )


def _damped_step(A: np.ndarray, g: np.ndarray, lam: float) -> np.ndarray:
    """The step dx solving ``(A + lam diag(A)) dx = -g`` (Marquardt's scaling).

    By Cholesky (LAPACK ``dposv``: the damped matrix is positive definite when the problem is
    identifiable, and it costs a few microseconds where ``numpy.linalg.solve`` costs ~20); by LU
    when it is not (then singular matrices raise as numpy does).
    """
    damped = A.copy()
    damped.flat[:: len(A) + 1] += lam * np.maximum(np.diag(A), 1e-300)
    dx, info = cholesky_solve(damped, g)  # damped is kept for the LU fallback
    if info != 0:
        dx = np.linalg.solve(damped, g)
    return -dx
