"""How close an LM iteration is to Pinocchio's floor: FK + kinematic regressor per configuration.

For N configurations of the UR5 (generic error model, identifiable subset) and three observation
kinds (target-in-camera with the plate estimated, tool-in-tracker, point-in-tracker with three
markers seen at every configuration; its errors are vectorised numpy on both engines), measured
in one process:

- the floor: ``pin.forwardKinematics; pin.updateFramePlacement; pin.computeFrameKinematicRegressor``
  in a plain Python loop over the N configurations (the least any Jacobian evaluation from Python
  must pay), best over ``--repeats`` rounds (or as many as fit in 0.25 s) of three loops in a
  row (the third runs warm), each round right after an LM run (interleaved: both see the same
  machine);
- an LM iteration: ``result.time_s / (result.nfev - 1)`` of ``calibrate(problem, "lm")`` from
  the nominal start on noisy data, best of the same runs: the whole solve over its evaluated
  steps (a step is one residual + Jacobian evaluation at the trial point, the normal equations
  and an n x n solve; the first evaluation and the final convergence check are spread over them)
- their ratio (issue 15's target: at most 3), and where an iteration goes
  (``residuals_and_jacobian``, ``cost``);

for each engine (:mod:`pinocal.model.engine`): ``numba`` (compiled, all configurations in one call)
and ``pinocchio`` (Pinocchio per configuration, numpy per kind; what ``auto`` takes below
``COMPILED_FROM`` configurations, where numba's start-up would cost more than it saves).

Usage: python scripts/lm_floor.py [--n 40 400 4000] [--engines numba pinocchio] [--repeats 5]
    [--markdown]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from pinocal.fit.identifiability import analyse, consistent_problem
from pinocal.fit.problem import Problem
from pinocal.fit.solvers import calibrate
from pinocal.model.robot import load_robot
from pinocal.observations.measurements import Measurements, PointMeasurements
from pinocal.simulation.camera import (
    NoiseModel,
    average_poses,
    sample_calibration_configurations,
    simulate_raw,
)
from pinocal.simulation.sensors import default_tracker, simulate_sensor
from pinocal.workflows.pipeline import make_error_model, place_plate, random_errors

KINDS = ("target-in-camera", "tool-in-tracker", "point-in-tracker")
#: Each timing is the best of ``--repeats`` runs, or of as many as fit in this budget [s] (the
#: minimum over many runs is the intrinsic cost, as timeit takes it; a shared VM adds noise).
BUDGET_S = 0.25
MARKERS = np.array([[0.05, 0.0, 0.1], [-0.04, 0.06, 0.08], [0.0, -0.05, 0.12]])  # [m]


def configurations(robot, plate, n: int, rng: np.random.Generator) -> np.ndarray:  # noqa: ANN001
    """n configurations: up to 200 visible ones, repeated with a ±2 deg jitter (as scale.py)."""
    base = sample_calibration_configurations(robot, plate, min(n, 200), rng)
    qs = base[rng.integers(len(base), size=n)] if n > len(base) else base[:n]
    if n > len(base):
        qs = qs + rng.uniform(-1, 1, qs.shape) * np.deg2rad(2)
    low, high = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    return np.clip(qs, low, high)


def problem_for(kind: str, n: int, seed: int = 0, engine: str = "numba") -> Problem:
    """The identifiable UR5 problem of ``kind`` on n noisy simulated measurements."""
    robot = load_robot("ur5")
    model = make_error_model(robot, "generic")
    rng = np.random.default_rng(seed)
    p_true = random_errors(model, rng, 1e-3, np.deg2rad(0.2))
    plate = place_plate(robot, rng)
    qs = configurations(robot, plate, n, rng)
    true = model.apply(p_true)
    measurements: Measurements | PointMeasurements
    if kind == "target-in-camera":
        raw = simulate_raw(true, plate, qs, rng, NoiseModel(), 1)
    else:
        tracker = default_tracker(robot, rng)
        raw = simulate_sensor(kind, true, qs, tracker, rng, NoiseModel(), 1, MARKERS)
    if kind == "point-in-tracker":  # every marker seen once at every configuration
        K = len(MARKERS)
        xyz = np.array([x for group in raw for _, x in group])
        config, point = np.repeat(np.arange(n), K), np.tile(np.arange(K), n)
        ones = np.ones(len(xyz), dtype=int)
        measurements = PointMeasurements(qs, config, point, xyz, ones, point_ids=tuple(range(K)))
    else:
        T = np.array([average_poses(group).homogeneous for group in raw])
        measurements = Measurements(qs, T, np.ones(n, dtype=int))
    full = Problem(model, measurements, "plate", observation=kind, engine=engine)
    return full.with_free(analyse(consistent_problem(full)).free)


def floor_s(problem: Problem, repeats: int = 1) -> float:
    """Best wall time [s] of FK + frame placement + LOCAL regressor over all configurations."""
    model = problem.error_model.robot.model
    data, fid = model.createData(), problem.error_model.robot.camera_frame_id
    qs = problem.measurements.qs
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        for q in qs:
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacement(model, data, fid)
            pin.computeFrameKinematicRegressor(model, data, fid, pin.LOCAL)
        best = min(best, time.perf_counter() - start)
    return best


def best_of(f, repeats: int) -> float:  # noqa: ANN001
    """Best wall time [s] of f()."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return min(times)


def measure(kind: str, n: int, engine: str, repeats: int) -> dict:
    """One row: floor, LM per iteration, ratio, and the parts of an iteration."""
    problem = problem_for(kind, n, engine=engine)
    x0 = problem.x0()
    calibrate(problem, "lm")  # warm-up (first-call caches)
    first = calibrate(problem, "lm")
    repeats = max(repeats, int(BUDGET_S / max(first.time_s, 1e-6)))  # best of many when quick
    # Interleaved, so that the floor and the LM see the same machine (a shared VM drifts).
    results, floors = [], []
    for _ in range(repeats):
        results.append(calibrate(problem, "lm"))
        floors.append(floor_s(problem, 3))  # warm: best of three in a row
    per_it = min(r.time_s / max(r.nfev - 1, 1) for r in results)
    floor = min(floors)
    return {
        "kind": kind,
        "engine": engine,
        "N": n,
        "steps": results[0].nfev - 1,
        "floor_ms": 1e3 * floor,
        "lm_it_ms": 1e3 * per_it,
        "ratio": per_it / floor,
        "rj_ms": 1e3 * best_of(lambda: problem.residuals_and_jacobian(x0), repeats),
        "cost_ms": 1e3 * best_of(lambda: problem.cost(x0), repeats),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[40, 400, 4000])
    parser.add_argument("--engines", nargs="+", default=["numba", "pinocchio"])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--markdown", action="store_true")
    args = parser.parse_args(argv)
    rows = [
        measure(kind, n, engine, args.repeats)
        for engine in args.engines
        for kind in KINDS
        for n in args.n
    ]
    head = ("kind", "engine", "N", "LM steps", "floor [ms]", "LM/step [ms]", "ratio", "r+J [ms]")
    head += ("cost [ms]",)
    table = [
        [r["kind"], r["engine"], r["N"], r["steps"]]
        + [f"{r[k]:.3f}" for k in ("floor_ms", "lm_it_ms")]
        + [f"{r['ratio']:.2f}", f"{r['rj_ms']:.3f}", f"{r['cost_ms']:.3f}"]
        for r in rows
    ]
    if args.markdown:
        print("| " + " | ".join(head) + " |\n|" + "---|" * len(head))
        for cells in table:
            print("| " + " | ".join(str(c) for c in cells) + " |")
    else:
        for cells in [list(head), *table]:
            print(f"{cells[0]:<18}" + "".join(f"{str(c):>12}" for c in cells[1:]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
