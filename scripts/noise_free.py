"""Noise-free check of the paper's case 2: LM recovers the truth, PSO lowers the cost.

Usage: python scripts/noise_free.py [--seed 0]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from pinocal.fit.identifiability import analyse
from pinocal.fit.problem import Problem
from pinocal.fit.solvers import calibrate
from pinocal.report.validation import view_stats
from pinocal.simulation.camera import (
    sample_calibration_configurations,
    sample_reference_configurations,
    simulate_measurements,
)
from pinocal.simulation.scenario import paper_scenario


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    scenario = paper_scenario()
    model, rng = scenario.error_model, np.random.default_rng(args.seed)
    qs = sample_calibration_configurations(model.robot, scenario.plate, 40, rng)
    reference = sample_reference_configurations(model.robot, 20, rng)
    true_robot = model.apply(scenario.p_true)
    data = simulate_measurements(true_robot, scenario.plate, qs, rng, scenario.noise.scaled(0), 10)
    problem = Problem(model, data, "adjacent")
    ident = analyse(problem)
    problem = problem.with_free(ident.free)
    print(ident.summary())
    for method in ("lm", "pso"):
        result = calibrate(problem, method, rng=np.random.default_rng(args.seed))
        error = np.abs(result.parameters - scenario.p_true)[list(ident.free)].max()
        aligned = view_stats(model, scenario.p_true, result.parameters, reference, ident.free)
        print(f"{method:4} max |p - p_true| over the 22: {error:.3e}   aligned max position error: "
              f"{aligned['aligned'].position_max_mm:.3e} mm   cost {result.initial_cost:.3e} -> "
              f"{result.cost:.3e} (x{result.initial_cost / max(result.cost, 1e-300):.3g})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
