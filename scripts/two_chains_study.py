"""Two chains (issue 21): a head camera seeing a board in the hand, with noise, over seeds.

One design (robot, board in the hand, 30 training configurations, 50 held-out ones, true errors of
the generic model at 1 mm / 0.2 deg) and ``--seeds`` noise draws (0.8 mm, 0.1 deg per pose). Each
draw is fitted (plate formulation, LM, the identifiable set, no robust loss), and the held-out
target poses in the camera frame are predicted with the fitted parameters and the fitted board
pose, against the noise-free truth. Monte Carlo: the RMS of those errors over draws and held-out
configurations; covariance: the same RMS that the fit's parameter covariance (board included)
predicts, ``mean_k trace(J_k C J_k^T)`` with J_k the held-out prediction's Jacobian (central
differences). Also the noise-free floor (the generic truth's dropped errors, absorbed to first
order) and, per kept parameter, the Monte Carlo spread against the standard errors.

    PYTHONPATH=$PWD python scripts/two_chains_study.py [--robot tiago|talos] [--seeds 20]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from pinocal.fit.identifiability import analyse, consistent_problem
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.solvers import calibrate
from pinocal.fit.uncertainty import covariance
from pinocal.model.robot import load_robot
from pinocal.simulation.camera import NoiseModel
from pinocal.workflows.pipeline import (
    make_error_model,
    place_plate,
    random_errors,
    simulate_dataset,
)

ROBOTS = {
    "tiago": ("xtion_rgb_optical_frame", "arm_tool_link"),
    "talos": ("rgbd_rgb_optical_frame", "gripper_left_base_link"),
}


def held_out_errors(problem: Problem, x: np.ndarray, qs: np.ndarray, true: list) -> np.ndarray:
    """log6(true^-1 predicted) of the held-out target poses in the camera, shape (K, 6)."""
    poses = problem.kinematics.poses(problem.parameters(x), qs)
    board = problem.nuisance(x).frame
    return np.array([pin.log6(T.actInv(poses[k].actInv(board))).vector for k, T in enumerate(true)])


def predicted_ms(problem: Problem, x: np.ndarray, C: np.ndarray, qs, true, h=1e-7) -> np.ndarray:
    """Mean over held-out configurations of E|position|^2, E|orientation|^2 from covariance C."""
    columns = []
    for e in np.eye(len(x)):
        plus = held_out_errors(problem, x + h * e, qs, true)
        minus = held_out_errors(problem, x - h * e, qs, true)
        columns.append((plus - minus) / (2 * h))
    J = np.stack(columns, axis=-1)  # (K, 6, n)
    S = np.einsum("kin,nm,kjm->kij", J, C, J)
    diag = np.diagonal(S, axis1=1, axis2=2)
    return np.array([diag[:, :3].sum(axis=1).mean(), diag[:, 3:].sum(axis=1).mean()])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="tiago", choices=tuple(ROBOTS))
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--level", default="generic")
    args = parser.parse_args()
    camera, target = ROBOTS[args.robot]
    robot = load_robot(args.robot, camera, target_frame=target)
    model = make_error_model(robot, args.level)
    rng = np.random.default_rng(0)
    board = place_plate(robot, rng)
    p_true = random_errors(model, rng, 1e-3, np.deg2rad(0.2))
    exact, noise = NoiseModel(0.0, 0.0), NoiseModel()
    train = simulate_dataset(model, p_true, board, 30, 1, exact, rng)
    held = simulate_dataset(model, p_true, board, 50, 1, exact, rng).measurements()
    true_poses = [held.pose(k) for k in range(len(held))]
    ident = analyse(consistent_problem(Problem(model, train.measurements(), "plate")))
    free = ident.free
    print(f"{args.robot}: {model.size} {args.level} parameters, {len(free)} kept, dropped:")
    print("  " + ", ".join(ident.dropped))

    def fit(data):  # noqa: ANN001, ANN202
        problem = Problem(model, data.measurements(), "plate", free, default_kw(noise))
        return problem, calibrate(problem, "lm")

    problem, result = fit(train)
    floor = held_out_errors(problem, result.x, held.qs, true_poses)
    print(
        "noise-free floor: held-out position RMS "
        f"{1e3 * np.sqrt(np.mean(np.sum(floor[:, :3] ** 2, 1))):.2e} mm, orientation "
        f"{1e3 * np.sqrt(np.mean(np.sum(floor[:, 3:] ** 2, 1))):.2e} mrad"
    )
    ms_mc, ms_cov, estimates, errors = [], [], [], []
    start = time.perf_counter()
    for seed in range(args.seeds):
        draw = np.random.default_rng(1000 + seed)
        data = simulate_dataset(model, p_true, board, 30, 1, noise, draw, qs=train.qs)
        problem, result = fit(data)
        e = held_out_errors(problem, result.x, held.qs, true_poses)
        ms_mc.append([np.mean(np.sum(e[:, :3] ** 2, 1)), np.mean(np.sum(e[:, 3:] ** 2, 1))])
        C = covariance(problem, result.x, noise).covariance
        ms_cov.append(predicted_ms(problem, result.x, C, held.qs, true_poses))
        estimates.append(result.parameters[list(free)])
        errors.append(np.sqrt(np.diag(C))[: len(free)])
    mc = np.sqrt(np.mean(ms_mc, axis=0)) * 1e3
    cov = np.sqrt(np.mean(ms_cov, axis=0)) * 1e3
    print(f"{args.seeds} seeds, noise 0.8 mm / 0.1 deg, 30 training and 50 held-out configurations")
    print(f"  held-out error in the camera frame, Monte Carlo: {mc[0]:.4f} mm, {mc[1]:.4f} mrad")
    print(f"  the same predicted by the covariance:          {cov[0]:.4f} mm, {cov[1]:.4f} mrad")
    print(
        f"  ratio MC / covariance: position {mc[0] / cov[0]:.3f}, orientation {mc[1] / cov[1]:.3f}"
    )
    spread = np.std(np.array(estimates), axis=0, ddof=1) / np.mean(np.array(errors), axis=0)
    print(
        f"  per kept parameter, MC std / standard error: median {np.median(spread):.3f}, "
        f"range {spread.min():.3f} .. {spread.max():.3f} ({len(free)} parameters)"
    )
    print(f"  ({time.perf_counter() - start:.1f} s)")


if __name__ == "__main__":
    main()
