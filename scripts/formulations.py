"""Compare the three residual formulations over many seeds, on the space arm and on the UR5.

Each seed draws new calibration configurations (40 x 10 measurements, the paper's noise), new
reference configurations (20) and, for the UR5, new true errors (1 mm / 0.2 deg sigma, generic
model); the space arm uses the paper's D-H truth. LM identifies each formulation from the same
measurements. Printed: median [10th, 90th percentile] over seeds of the RMS and max aligned
reference errors, and of the relative-pose RMS error (gauge-free).

Usage: python scripts/formulations.py [--seeds 20] [--robots space_arm,ur5]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from tqdm import tqdm

from pinocal.fit.identifiability import analyse
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.solvers import calibrate
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.kinematics import Kinematics
from pinocal.model.robot import load_robot
from pinocal.observations.target_in_camera import FORMULATIONS
from pinocal.report.validation import equivalent_truth, model_errors, pose_errors, relative_poses
from pinocal.simulation.camera import (
    NoiseModel,
    sample_calibration_configurations,
    sample_reference_configurations,
    simulate_measurements,
)
from pinocal.simulation.scenario import paper_scenario
from pinocal.workflows.pipeline import place_plate, random_errors


def setup(robot: str, rng: np.random.Generator):
    """Error model, truth and plate of one seed."""
    if robot == "space_arm":
        s = paper_scenario()
        return s.error_model, s.p_true, s.plate
    model = GenericErrorModel(load_robot(robot))
    return model, random_errors(model, rng, 1e-3, np.deg2rad(0.2)), place_plate(model.robot, rng)


def one_seed(robot: str, seed: int, noise: NoiseModel) -> dict[str, tuple[float, float, float]]:
    """{formulation: (aligned RMS [mm], aligned max [mm], relative RMS [mm])} for one seed."""
    rng = np.random.default_rng(seed)
    model, p_true, plate = setup(robot, rng)
    qs = sample_calibration_configurations(model.robot, plate, 40, rng)
    reference = sample_reference_configurations(model.robot, 20, rng)
    data = simulate_measurements(model.apply(p_true), plate, qs, rng, noise, 10)
    kin = Kinematics(model)
    true_rel = relative_poses(kin.poses(p_true, reference))
    out = {}
    for formulation in FORMULATIONS:
        problem = Problem(model, data, formulation, k_w=default_kw(noise))
        problem = problem.with_free(analyse(problem).free)
        p = calibrate(problem, "lm").parameters
        p_star = equivalent_truth(model, p_true, problem.free, qs)
        position, _ = model_errors(model, p_star, p, reference)
        rel, _ = pose_errors(true_rel, relative_poses(kin.poses(p, reference)))
        out[formulation] = (_rms(position), position.max() * 1e3, _rms(rel))
    return out


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values**2)) * 1e3)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--robots", default="space_arm,ur5")
    args = parser.parse_args(argv)
    noise = NoiseModel()
    print(
        f"40 configurations x 10 repetitions, sigma 0.8 mm / 0.1 deg, 20 reference "
        f"configurations, LM, seeds 0..{args.seeds - 1}; median [p10, p90] over seeds"
    )
    print(
        f"{'robot':10} {'formulation':11} {'aligned RMS [mm]':>24} {'aligned max [mm]':>24} "
        f"{'relative RMS [mm]':>24}"
    )
    for robot in args.robots.split(","):
        runs = [one_seed(robot, seed, noise) for seed in tqdm(range(args.seeds), desc=robot)]
        for formulation in FORMULATIONS:
            values = np.array([run[formulation] for run in runs])
            cells = [_summary(values[:, i]) for i in range(3)]
            print(f"{robot:10} {formulation:11} {cells[0]:>24} {cells[1]:>24} {cells[2]:>24}")
    return 0


def _summary(values: np.ndarray) -> str:
    p10, p50, p90 = np.percentile(values, [10, 50, 90])
    return f"{p50:.3f} [{p10:.3f}, {p90:.3f}]"


if __name__ == "__main__":
    sys.exit(main())
