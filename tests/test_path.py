"""Subsets chosen by the data (pinocal.fit.path): the PRESS of every prefix against brute-force
refits, and a determined parameter kept whatever its standard error (issue 26)."""

from __future__ import annotations

import numpy as np
import pytest

from pinocal.fit.identifiability import analyse, consistent_problem
from pinocal.fit.path import _order, _press, data_subset
from pinocal.fit.precision import Tolerance, precise_set
from pinocal.fit.problem import Problem, default_kw
from pinocal.model.robot import load_robot
from pinocal.observations.datafile import format_measurements, parse_measurements
from pinocal.simulation.camera import NoiseModel, Plate
from pinocal.simulation.sensors import default_tracker
from pinocal.workflows.pipeline import make_error_model, simulate_dataset, start_parameters

KIND = "tool-in-tracker"


def _problem(level: str, p_true: dict, n: int, noise: NoiseModel, seed: int = 0) -> Problem:
    robot = load_robot("ur5")
    model = make_error_model(robot, level)
    p = np.zeros(model.size)
    for name, value in p_true.items():
        p[model.names.index(name)] = value
    rng = np.random.default_rng(seed)
    frame = Plate(default_tracker(robot, rng))
    data = simulate_dataset(model, p, frame, n, 1, noise, rng, KIND, None, None)
    m = parse_measurements(format_measurements(data.qs, data.raw, robot), robot, observation=KIND)
    p0 = start_parameters(model, m, KIND, "hand-eye")
    return Problem(model, m, "plate", None, default_kw(noise), p0, KIND, None, None)


def test_press_of_every_prefix_is_the_brute_force_leave_one_out_of_the_linear_fit():
    """One QR for all prefixes and configurations against N least-squares refits per prefix."""
    problem = _problem("dh", {"elbow_joint.offset": 0.01}, 12, NoiseModel())
    free = list(analyse(consistent_problem(problem)).free)
    sub = problem.with_free(free)
    r, J = sub.residuals_and_jacobian(sub.x0())
    order = _order(sub, J, free, Tolerance())
    press, _ = _press(sub, r, J, free, order)
    n = len(free)
    rows = np.repeat(np.arange(len(problem.measurements)), 6)
    for k in (0, 3, n // 2, n):
        M = np.hstack([J[:, n:], J[:, [free.index(i) for i in order[:k]]]])
        total = []
        for c in range(len(problem.measurements)):
            out = rows == c
            z = np.linalg.lstsq(M[~out], -r[~out], rcond=None)[0]
            total.append(np.sum((r[out] + M[out] @ z) ** 2))
        assert press[k] == pytest.approx(np.mean(total), rel=1e-8)


def test_a_determined_parameter_is_kept_whatever_its_standard_error():
    """An 8 deg elbow offset at 30 mm, 3 deg noise, 12 poses: its standard error (1.7 deg) is
    beyond the 0.5 deg tolerance, so the fixed cap drops it; it is 5 SE from zero, and the
    data's subset keeps it."""
    noise = NoiseModel(30e-3, np.deg2rad(3))
    problem = _problem("offsets", {"elbow_joint.offset": np.deg2rad(8)}, 12, noise)
    free = analyse(consistent_problem(problem)).free
    elbow = problem.error_model.names.index("elbow_joint.offset")
    cap = precise_set(problem, free, noise)
    assert elbow not in cap.free and "beyond the tolerance" in cap.reasons["elbow_joint.offset"]
    assert elbow in data_subset(problem, free, noise).free


def test_a_near_gauge_pick_is_replaced_by_a_column_that_gives_its_direction_back(tmp_path):
    """so101, 40 postures x 3: the algebraic analysis keeps the generic level's shoulder tx (a
    near-gauge column, 100 m standard error with the fixed frame); the guard drops it, and
    without a stand-in the generic level estimates one direction fewer than ``dh`` (19 of the
    20 the configurations identify). With the level's columns as the pool, another column of
    the same combination gives the direction back, well determined. (Shoulder tx and ty are the
    same column up to sign: which of them the pivoting keeps is a tie decided by rounding, so
    the test puts tx in ty's place.)"""
    from pinocal.cli import main
    from pinocal.fit.uncertainty import covariance
    from pinocal.observations.datafile import read_measurements

    data = tmp_path / "so101.csv"
    argv = ["simulate", "--robot", "so101", "--n-poses", "40", "--repetitions", "3"]
    assert main([*argv, "--seed", "0", "--out", str(data), "-q"]) == 0
    robot = load_robot("so101")
    kind, noise = "target-in-camera", NoiseModel()
    m = read_measurements(data, robot, kind)
    model = make_error_model(robot, "generic")
    p0 = start_parameters(model, m, kind, "hand-eye")
    problem = Problem(model, m, "plate", None, default_kw(noise), p0, kind, None, None)
    free = _represented_by(consistent_problem(problem), "shoulder_lift.tx", "shoulder_lift.ty")
    alone = data_subset(problem, free, noise)
    reason = alone.reasons.get("shoulder_lift.tx", "")
    assert "near-gauge" in reason and "standard error" in reason and "fixed frame" in reason, reason
    assert len(alone.free) == len(free) - 1
    pooled = data_subset(problem, free, noise, pool=range(model.size))
    assert len(pooled.free) == len(free)
    assert model.names.index("shoulder_lift.tx") not in pooled.free
    (extra,) = set(pooled.free) - set(free)
    sub = consistent_problem(problem).with_free(sorted(pooled.free))
    se = np.sqrt(np.diag(covariance(sub, sub.x0(), noise).covariance))
    tolerance = 5e-3 if model.units[extra] == "m" else np.deg2rad(0.5)
    assert se[sorted(pooled.free).index(extra)] < tolerance


def _represented_by(problem: Problem, name: str, partner: str) -> tuple[int, ...]:
    """The identified set with ``name`` representing the redundant group it shares with
    ``partner`` (in the partner's place, if the pivoting kept the partner)."""
    free = analyse(problem).free
    names = problem.error_model.names
    i, j = names.index(name), names.index(partner)
    return free if i in free else tuple(sorted(i if k == j else k for k in free))
