"""The evaluations a problem keeps (pinocal.fit.memo): the same values as computed afresh, bit for
bit; shared with the problems made from it, never with another; safe from a caller's writes."""

from __future__ import annotations

import numpy as np
import pytest

from pinocal.fit.identifiability import consistent_problem
from pinocal.fit.memo import Memo, key
from pinocal.fit.prior import Prior
from pinocal.fit.problem import Problem
from pinocal.fit.uncertainty import noise_blocks
from pinocal.model.kinematics import Kinematics
from pinocal.model.robot import load_robot
from pinocal.workflows import pipeline
from pinocal.workflows.pipeline import make_error_model, place_plate, simulate_dataset


@pytest.fixture(scope="module")
def data():
    robot = load_robot("ur5")
    rng = np.random.default_rng(7)
    plate = place_plate(robot, rng)
    truth = rng.normal(0.0, 1e-3, 42)
    measured = simulate_dataset(
        make_error_model(robot, "generic"), truth, plate, 10, 2, pipeline.NoiseModel(), rng
    )
    return robot, measured.measurements()


def _problem(data, **changes):
    robot, measurements = data
    return Problem(make_error_model(robot, "generic"), measurements, "plate", **changes)


def _x(problem, seed=0):
    return np.random.default_rng(seed).normal(0.0, 1e-3, problem.size)


def test_repeated_and_reweighted_evaluations_equal_fresh_ones(data):
    problem = _problem(data)
    x = _x(problem)
    r, J = problem.residuals_and_jacobian(x)
    problem.residuals_and_jacobian(_x(problem, 1))  # another point between
    again = problem.residuals_and_jacobian(x)
    weights = np.linspace(0.5, 1.0, len(problem.kind.row_configurations()))
    weighted = problem.with_row_weights(weights).with_free(problem.free)
    fresh = _problem(data, row_weights=weights)
    for got, want in ((again, (r, J)), (weighted.residuals_and_jacobian(x),) * 2):
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
    assert np.array_equal(weighted.residuals_and_jacobian(x)[1], fresh.residuals_and_jacobian(x)[1])
    assert np.array_equal(weighted.errors(x), fresh.errors(x))
    assert np.array_equal(noise_blocks(weighted, x).blocks, noise_blocks(fresh, x).blocks)


def test_a_repeat_does_not_evaluate_the_kinematics_again(data, monkeypatch):
    problem = _problem(data)
    x = _x(problem)
    calls = []
    for name in ("poses", "poses_and_jacobians"):
        original = getattr(Kinematics, name)

        def counted(self, *args, _original=original, _name=name, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
            calls.append(_name)
            return _original(self, *args, **kwargs)

        monkeypatch.setattr(Kinematics, name, counted)
    for _ in range(3):
        problem.residuals_and_jacobian(x)
        problem.with_row_weights(None).errors(x)  # a re-weighted copy shares them
        noise_blocks(problem, x)
    assert calls == ["poses_and_jacobians", "poses"]
    _problem(data).errors(x)  # another problem of the same data keeps its own
    assert calls[2:] == ["poses", "poses"]  # its start (made by the constructor), then x


def test_what_a_caller_gets_cannot_change_what_the_next_one_gets(data):
    problem = _problem(data)
    x = _x(problem)
    e = problem.errors(x)
    want = e.copy()
    e[:] = 0.0  # the caller's own copy
    assert np.array_equal(problem.errors(x), want)
    poses = problem.poses(x)
    with pytest.raises(ValueError, match="read-only"):
        poses.homogeneous[0, 0, 0] = 2.0
    with pytest.raises(ValueError, match="read-only"):
        noise_blocks(problem, x).blocks[0] = 0.0


def test_the_consistent_problem_is_made_once_and_takes_the_prior(data):
    problem = _problem(data)
    sibling = problem.with_free(problem.free[:10])
    assert consistent_problem(problem) is consistent_problem(sibling)
    prior = Prior(np.full(problem.error_model.size, 1e-3), 2e-4)
    with_prior = _problem(data, prior=prior)
    found = consistent_problem(with_prior, prior=True)
    assert found.prior is prior
    x = found.x0() + 1e-4
    fresh = Problem(
        found.error_model, found.measurements, "plate", None, found.k_w, found.p0, prior=prior
    )
    for a, b in zip(found.residuals_and_jacobian(x), fresh.residuals_and_jacobian(x), strict=True):
        assert np.array_equal(a, b)


def test_the_memo_keeps_the_latest_few():
    memo = Memo(keep=2)
    made = []

    def make(v):  # noqa: ANN001, ANN202
        return lambda: made.append(v) or np.array([v])

    for v in (1.0, 2.0, 1.0, 3.0, 1.0, 2.0):
        memo.get(key("v", np.array([v])), make(v))
    assert made == [1.0, 2.0, 3.0, 2.0]  # 1 kept as the most used; 2 dropped by 3
    assert key("a", np.array([1.0])) != key("a", np.array([1.0, 0.0]))
    assert key("a", (1, 2)) != key("a", (12,))
