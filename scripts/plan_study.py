"""Planned against random calibration sets: Monte-Carlo held-out error (issue 14).

For each case (UR5, Panda and the space arm with a camera on the hand, and a UR5 with one marker
seen by a tracker) one plan of each size N and criterion (D and pose) is made from one pool of
5000 candidates (uniform on the safe visible set, as ``pinocal plan`` draws it); every
Monte-Carlo seed then draws new parameter errors (1 mm, 0.2 deg) and a new
held-out set, simulates noisy measurements in
the sensor's frame (the camera's or tracker's (x, y, z, roll, pitch, yaw) noise on each pose:
0.8 mm, 0.1 deg; Gaussian 0.8 mm per coordinate on each marker) at the planned configurations and
at a fresh uniformly random visible set, fits the identifiable parameters with LM (``plate``
formulation), and measures the error of the fitted model at 50 held-out configurations, drawn
uniformly from the safe visible set (as a user's later use of the arm in view), noise-free, in
the sensor's frame with the fixed frame from the fit (position RMS [mm]).

Also printed: the plan's own prediction of that error (``Assessment.held_out_rms``, against the
Monte-Carlo mean), the floor no plan of N from the pool can beat (the optimal approximate design,
:func:`pinocal.plan.design.optimal_design`), and the time of a whole plan of N = 30 from 5000
candidates (pool included) for each criterion.

Run: ``.venv/bin/python scripts/plan_study.py [--seeds 20]``; prints markdown tables.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from pinocal.fit.identifiability import analyse
from pinocal.fit.problem import Problem, default_kw, make_kind
from pinocal.fit.solvers import calibrate
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.kinematics import Kinematics
from pinocal.model.robot import load_robot
from pinocal.observations.measurements import Measurements, PointMeasurements
from pinocal.plan import criteria
from pinocal.plan.candidates import CollisionChecker, Setup, View, candidate_pool, tracker_view
from pinocal.plan.design import optimal_design
from pinocal.plan.information import exact_measurements, fixed_frame, information_blocks
from pinocal.plan.plan import (
    REFERENCE_SIZE,
    SEED_SHARE,
    default_fixed_frame,
    identifiable,
    plan_calibration,
)
from pinocal.simulation.camera import NoiseModel, noisy
from pinocal.workflows.pipeline import random_errors

PLANNED = (10, 15, 20, 30)
CRITERIA = ("D", "pose")
TIMED = ("D", "E", "A", "pose")
RANDOM = (10, 15, 20, 30, 40, 60)
HELD_OUT = 50
NOISE = NoiseModel()
MARKER = np.array([[0.05, 0.0, 0.1]])  # one tracker marker on the flange [m]


def case_setup(name: str, observation: str, rng: np.random.Generator):
    robot = load_robot(name)
    frame, far = default_fixed_frame(robot, observation, rng)
    if observation == "target-in-camera":
        return robot, Setup(observation, frame, View())
    v = tracker_view()
    view = View(v.fov, v.min_range, far, v.max_tilt)
    return robot, Setup(observation, frame, view, markers=MARKER)


def simulate(model, setup, p_true, qs, rng):
    """Noisy measurements of the arm with errors p_true at qs, noise in the sensor's frame."""
    nuisance = fixed_frame(setup.oMt, setup.markers if _points(setup) else None)
    exact = exact_measurements(model, setup.observation, qs, nuisance, p_true)
    if isinstance(exact, PointMeasurements):
        xyz = exact.xyz + rng.normal(0.0, NOISE.sigma_position, exact.xyz.shape)
        return PointMeasurements(
            exact.qs, exact.config, exact.point, xyz, exact.repetitions, exact.joint_names,
            exact.point_ids,
        )  # fmt: skip
    poses = np.array([noisy(pin.SE3(T), NOISE, rng).homogeneous for T in exact.tMc])
    return Measurements(exact.qs, poses, exact.repetitions, exact.joint_names)


def _points(setup: Setup) -> bool:
    return setup.observation == "point-in-tracker"


def held_out_rms(model, setup, p_true, measurements, held_out):
    """Fit, then the position RMS [mm] at the held-out configurations (noise-free)."""
    full = Problem(model, measurements, "plate", None, default_kw(NOISE), None, setup.observation)
    problem = full.with_free(analyse(full).free)
    result = calibrate(problem, "lm")
    nuisance = fixed_frame(setup.oMt, setup.markers if _points(setup) else None)
    truth = exact_measurements(model, setup.observation, held_out, nuisance, p_true)
    kind = make_kind(setup.observation, truth, "plate")
    poses = Kinematics(model).poses(result.parameters, held_out)
    errors = kind.errors(poses, problem.nuisance(result.x))
    return float(np.sqrt(np.mean(np.sum(errors[:, :3] ** 2, axis=1)))) * 1e3


def run_case(name: str, observation: str, seeds: int, n_candidates: int) -> dict:
    rng = np.random.default_rng(0)
    robot, setup = case_setup(name, observation, rng)
    model = GenericErrorModel(robot)
    times, stages = {}, {}
    for criterion in TIMED:  # the whole plan, pool included, as `pinocal plan` runs it
        clock = time.perf_counter()
        p = plan_calibration(
            model, setup, 30, np.random.default_rng(1), criterion, n_candidates=n_candidates
        )
        times[criterion], stages[criterion] = time.perf_counter() - clock, p.times
    seeds_pool = n_candidates // SEED_SHARE
    checker = CollisionChecker(robot, setup)
    pool = candidate_pool(
        robot, setup, n_candidates, np.random.default_rng(1), checker, seeds=seeds_pool
    )
    made = {
        (c, n): plan_calibration(model, setup, n, np.random.default_rng(1), c, candidates=pool)
        for c in CRITERIA
        for n in PLANNED
    }
    plans = {key: plan.qs for key, plan in made.items()}
    predicted = {key: plan.planned.held_out_rms * 1e3 for key, plan in made.items()}
    floor = _floor(model, setup, pool)
    planned = {key: [] for key in plans}
    random = {n: [] for n in RANDOM}
    for seed in range(seeds):
        print(f"  {name} ({observation}) seed {seed + 1}/{seeds}", flush=True)
        rng = np.random.default_rng(1000 + seed)
        p_true = random_errors(model, rng, 1e-3, np.deg2rad(0.2))
        held_out = candidate_pool(robot, setup, HELD_OUT, rng, checker).qs  # uniform, new
        for key, qs in plans.items():
            m = simulate(model, setup, p_true, qs, rng)
            planned[key].append(held_out_rms(model, setup, p_true, m, held_out))
        visible = candidate_pool(robot, setup, max(RANDOM), rng, checker).qs  # uniform
        for n in RANDOM:
            m = simulate(model, setup, p_true, visible[:n], rng)
            random[n].append(held_out_rms(model, setup, p_true, m, held_out))
    return {
        "name": f"{name} ({observation})",
        "planned": planned,
        "random": random,
        "plan_time": times,
        "times": stages,
        "predicted": predicted,
        "floor": floor,
        "identified": len(p.identified),
        "size": model.size,
    }


def _floor(model, setup, pool) -> dict[int, float]:
    """The floor [mm] on the predicted held-out RMS of any plan of N from the pool, per N."""
    nuisance = fixed_frame(setup.oMt, setup.markers if _points(setup) else None)
    noise = NoiseModel()
    sample = pool.qs[np.random.default_rng(len(pool)).choice(len(pool), 300, replace=False)]
    free = identifiable(model, setup.observation, sample, nuisance, noise).free
    blocks = information_blocks(model, setup.observation, pool.qs, nuisance, noise, free)
    W = criteria.reference_weight(blocks.E[: min(pool.uniform, REFERENCE_SIZE)])
    design = optimal_design(blocks.G, W)
    return {n: float(np.sqrt(design.floor(n))) * 1e3 for n in (*PLANNED, 40)}


def _cell(values: list[float]) -> str:
    return f"{np.mean(values):.3f} ± {np.std(values):.3f}"


def table(results: list[dict], seeds: int) -> str:
    keys = [(c, n) for c in CRITERIA for n in PLANNED]
    head = ["case", *[f"{c} {n}" for c, n in keys], *[f"random {n}" for n in RANDOM]]
    lines = [
        f"Held-out position RMS [mm], mean ± sd over {seeds} seeds",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for r in results:
        cells = [_cell(r["planned"][k]) for k in keys] + [_cell(r["random"][n]) for n in RANDOM]
        lines.append(f"| {r['name']} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Predicted held-out RMS of each plan / Monte-Carlo mean [mm]; floor: no plan of N from "
        "the pool predicts less (optimal approximate design)",
        "",
        "| case | "
        + " | ".join(f"{c} {n}" for c, n in keys)
        + " | "
        + " | ".join(f"floor {n}" for n in (*PLANNED, 40))
        + " |",
        "|" + "---|" * (1 + len(keys) + len(PLANNED) + 1),
    ]
    for r in results:
        cells = [f"{r['predicted'][k]:.3f} / {np.mean(r['planned'][k]):.3f}" for k in keys]
        cells += [f"{r['floor'][n]:.3f}" for n in (*PLANNED, 40)]
        lines.append(f"| {r['name']} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "| case | criterion | identified | smallest planned N <= random 40 |",
        "|---|---|---|---|",
    ]
    for r in results:
        target = np.mean(r["random"][40])
        for c in CRITERIA:
            match = [n for n in PLANNED if np.mean(r["planned"][c, n]) <= target]
            lines.append(
                f"| {r['name']} | {c} | {r['identified']} of {r['size']} | "
                f"{match[0] if match else 'none <= 30'} |"
            )
    lines += [
        "",
        "| case | criterion | plan N=30 from 5000 [s] | pool / information / selection [s] |",
        "|---|---|---|---|",
    ]
    for r in results:
        for c in TIMED:
            t = r["times"][c]
            stages = f"{t['candidates_s']:.2f} / {t['information_s']:.2f} / {t['selection_s']:.2f}"
            lines.append(f"| {r['name']} | {c} | {r['plan_time'][c]:.2f} | {stages} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--candidates", type=int, default=5000)
    parser.add_argument("--cases", default="ur5,panda,space_arm,ur5-points")
    args = parser.parse_args()
    cases = {
        "ur5": ("ur5", "target-in-camera"),
        "panda": ("panda", "target-in-camera"),
        "space_arm": ("space_arm", "target-in-camera"),
        "ur5-points": ("ur5", "point-in-tracker"),
    }
    results = []
    for key in args.cases.split(","):
        clock = time.perf_counter()
        results.append(run_case(*cases[key], args.seeds, args.candidates))
        print(f"{key}: {time.perf_counter() - clock:.0f} s", flush=True)
    print(table(results, args.seeds))


if __name__ == "__main__":
    main()
