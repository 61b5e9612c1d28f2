"""Particle swarm optimisation, as in the paper (Eqs. 13-18 of Liu et al. 2011).

Each particle i has a position x_i and velocity v_i in *scaled* units: lengths in millimetres and
angles in milliradians (``length_unit`` = ``angle_unit`` = 1e-3), so that the paper's unitless
velocity clamp Vmax = 2.1 means 2.1 mm or 2.1 mrad per iteration. Per iteration,

    v_i <- w v_i + c1 rand() (P_i - x_i) + c2 Rand() (P_g - x_i),  |v_i| <= Vmax per component,
    x_i <- x_i + v_i,

with P_i the particle's best position and P_g the swarm's. Positions start uniform in
[-search_range, search_range] and velocities uniform in [-Vmax, Vmax].
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pinocal.fit.problem import Problem
from pinocal.fit.solvers.result import CalibrationResult
from pinocal.progress import Progress


@dataclass(frozen=True)
class PSOOptions:
    """Settings of :func:`solve_pso`; the defaults are the paper's.

    Attributes:
        n_particles: Swarm size np.
        max_iterations: Nmax.
        c1, c2: Cognitive and social constants.
        inertia: Inertia weight w (constant, or the start of a linear decrease to inertia_end).
        inertia_end: If set, w decreases linearly from ``inertia`` to this over the iterations.
        v_max: Velocity clamp per component [scaled units per iteration].
        length_unit, angle_unit: Scale of lengths [m] and angles [rad] (1e-3: mm and mrad).
        compliance_unit: Scale of a joint compliance [rad/(N m) or m/N] (1e-6: 1 mrad of
            deflection at 1000 N m).
        search_range: Half-width of the initial positions [scaled units].
        batched: Evaluate the whole swarm at once with the vectorised cost
            (:class:`pinocal.fit.batch_cost.BatchCost`); False evaluates one particle at a time with
            Pinocchio (the reference: same costs to ~1e-13, about 10x slower).
    """

    n_particles: int = 23
    max_iterations: int = 500
    c1: float = 2.0
    c2: float = 2.0
    inertia: float = 0.72
    inertia_end: float | None = None
    v_max: float = 2.1
    length_unit: float = 1e-3
    angle_unit: float = 1e-3
    compliance_unit: float = 1e-6
    search_range: float = 10.0
    batched: bool = True


def unit_scale(problem: Problem, options: PSOOptions) -> np.ndarray:
    """SI value of one scaled unit for each unknown, shape (size,)."""
    units = [problem.error_model.units[i] for i in problem.free] + ["m"] * 3 + ["rad"] * 3
    units = units[: problem.size]
    by_unit = {"m": options.length_unit, "rad": options.angle_unit}
    return np.array([by_unit.get(u, options.compliance_unit) for u in units])


def solve_pso(
    problem: Problem,
    rng: np.random.Generator,
    options: PSOOptions = PSOOptions(),
    x0: npt.ArrayLike | None = None,
    progress: Progress | None = None,
) -> CalibrationResult:
    """Minimise the problem's cost H with the paper's PSO; the swarm is centred on x0."""
    start = time.perf_counter()
    scale = unit_scale(problem, options)
    centre = problem.x0() if x0 is None else np.asarray(x0, dtype=float)
    shape = (options.n_particles, problem.size)
    X = rng.uniform(-options.search_range, options.search_range, shape)
    V = rng.uniform(-options.v_max, options.v_max, shape)

    def costs(X: np.ndarray) -> np.ndarray:
        return problem.costs(centre + X * scale, batched=options.batched)

    initial = problem.cost(centre)
    H = costs(X)
    best_X, best_H = X.copy(), H.copy()
    g = int(np.argmin(best_H))
    history = [best_H[g]]
    for k in range(options.max_iterations):
        w = _inertia(options, k)
        r1, r2 = rng.random(shape), rng.random(shape)
        V = w * V + options.c1 * r1 * (best_X - X) + options.c2 * r2 * (best_X[g] - X)
        V = np.clip(V, -options.v_max, options.v_max)
        X = X + V
        H = costs(X)
        better = H < best_H
        best_X[better], best_H[better] = X[better], H[better]
        g = int(np.argmin(best_H))
        history.append(best_H[g])
        if progress:
            progress.update(1, cost=best_H[g])
    x = centre + best_X[g] * scale
    return CalibrationResult(
        method="pso",
        x=x,
        parameters=problem.parameters(x),
        names=problem.error_model.names,
        cost=float(best_H[g]),
        initial_cost=initial,
        success=True,
        message=f"completed {options.max_iterations} iterations (the paper's stopping rule)",
        nfev=options.n_particles * (options.max_iterations + 1),
        njev=0,
        nit=options.max_iterations,
        cost_history=np.array(history),
        time_s=time.perf_counter() - start,
    )


def _inertia(options: PSOOptions, k: int) -> float:
    if options.inertia_end is None:
        return options.inertia
    fraction = k / max(options.max_iterations - 1, 1)
    return options.inertia + (options.inertia_end - options.inertia) * fraction
