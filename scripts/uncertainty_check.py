"""Check the predicted reference error (parameter covariance) against a Monte Carlo.

Calibration and reference configurations and the truth are fixed; only the camera noise changes
with the seed (paper noise, 40 x 10). For each robot and formulation it prints the predicted RMS
position / orientation error at the reference configurations (aligned view, from the sandwich
covariance at seed 0), the observed RMS over all seeds, their ratio, and the Cramér-Rao bound.

Usage: python scripts/uncertainty_check.py [--seeds 50] [--robots space_arm,ur5]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from tqdm import tqdm

from pinocal.fit.identifiability import analyse
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.solvers import calibrate
from pinocal.fit.uncertainty import covariance, cramer_rao, predicted_pose_rms
from pinocal.observations.target_in_camera import FORMULATIONS
from pinocal.report.validation import equivalent_truth, model_errors
from pinocal.simulation.camera import (
    NoiseModel,
    sample_calibration_configurations,
    sample_reference_configurations,
    simulate_measurements,
)

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from formulations import setup  # noqa: E402


def check(robot: str, seeds: int, noise: NoiseModel) -> list[str]:
    rng = np.random.default_rng(1000)
    model, p_true, plate = setup(robot, rng)
    qs = sample_calibration_configurations(model.robot, plate, 40, rng)
    reference = sample_reference_configurations(model.robot, 20, rng)
    true_robot = model.apply(p_true)
    lines, crb = [], None
    for formulation in ("plate", *[f for f in FORMULATIONS if f != "plate"]):
        squared_p, squared_o, predicted, p_star = [], [], None, None
        for seed in tqdm(range(seeds), desc=f"{robot} {formulation}", leave=False):
            data = simulate_measurements(
                true_robot, plate, qs, np.random.default_rng(seed), noise, 10
            )
            problem = Problem(model, data, formulation, k_w=default_kw(noise))
            if p_star is None:
                problem = problem.with_free(analyse(problem).free)
                free = problem.free
                p_star = equivalent_truth(model, p_true, free, qs)
            else:
                problem = problem.with_free(free)
            result = calibrate(problem, "lm")
            if predicted is None:
                unc = covariance(problem, result.x, noise)
                predicted = predicted_pose_rms(problem, result.x, unc.covariance, reference)
                if formulation == "plate":
                    crb = predicted_pose_rms(
                        problem, result.x, cramer_rao(problem, result.x, noise), reference
                    )
            position, orientation = model_errors(model, p_star, result.parameters, reference)
            squared_p.append(position**2)
            squared_o.append(orientation**2)
        observed = (np.sqrt(np.mean(squared_p)), np.sqrt(np.mean(squared_o)))
        lines.append(
            f"{robot:10} {formulation:10} {predicted[0] * 1e3:9.3f} {observed[0] * 1e3:9.3f} "
            f"{predicted[0] / observed[0]:6.3f} | "
            f"{predicted[1] * 1e3:9.3f} {observed[1] * 1e3:9.3f} "
            f"{predicted[1] / observed[1]:6.3f} | {crb[0] * 1e3:7.3f} {crb[1] * 1e3:7.3f}"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--robots", default="space_arm,ur5")
    args = parser.parse_args(argv)
    print(f"reference RMS error, aligned view, {args.seeds} noise seeds, 40 x 10, paper noise")
    print(
        f"{'robot':10} {'form.':10} {'pred mm':>9} {'obs mm':>9} {'ratio':>6} | {'pred mrad':>9} "
        f"{'obs mrad':>9} {'ratio':>6} | {'CRB mm':>7} {'mrad':>7}"
    )
    for robot in args.robots.split(","):
        for line in check(robot, args.seeds, NoiseModel()):
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
