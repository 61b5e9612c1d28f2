"""Inject -> simulate -> identify -> recover, for every solver."""

import numpy as np
import pytest

from pinocal.fit.identifiability import analyse
from pinocal.fit.problem import Problem
from pinocal.fit.solvers import METHODS, PSOOptions, calibrate
from pinocal.report.validation import view_stats
from pinocal.simulation.camera import simulate_measurements


@pytest.fixture(scope="module")
def problem(scenario, noise_free):
    full = Problem(scenario.error_model, noise_free, "adjacent")
    return full.with_free(analyse(full).free)


def test_lm_recovers_noise_free_truth(scenario, problem, space_qs):
    result = calibrate(problem, "lm")
    free = list(problem.free)
    assert result.success, result.message
    assert np.abs(result.parameters[free] - scenario.p_true[free]).max() < 1e-9
    stats = view_stats(
        scenario.error_model, scenario.p_true, result.parameters, space_qs, problem.free
    )
    assert stats["aligned"].position_max_mm < 1e-6
    assert stats["relative"].orientation_max_mrad < 1e-6


def test_pso_lowers_the_cost_a_hundredfold(problem):
    result = calibrate(problem, "pso", rng=np.random.default_rng(0))
    assert result.nfev == 23 * 501 and len(result.cost_history) == 501
    assert result.cost < result.initial_cost / 100
    assert np.all(np.diff(result.cost_history) <= 0)


@pytest.mark.parametrize("method", METHODS)
def test_every_method_improves_noisy_calibration(scenario, problem, space_qs, method):
    rng = np.random.default_rng(5)
    true_robot = scenario.error_model.apply(scenario.p_true)
    data = simulate_measurements(true_robot, scenario.plate, space_qs, rng, scenario.noise, 10)
    noisy = Problem(scenario.error_model, data, "adjacent", problem.free)
    result = calibrate(noisy, method, rng=rng, pso=PSOOptions(max_iterations=200))
    before = view_stats(
        scenario.error_model, scenario.p_true, noisy.parameters(noisy.x0()), space_qs, problem.free
    )["aligned"]
    after = view_stats(
        scenario.error_model, scenario.p_true, result.parameters, space_qs, problem.free
    )["aligned"]
    assert after.position_rms_mm < before.position_rms_mm / 2
    assert result.cost < result.initial_cost


def test_unknown_method_lists_valid(problem):
    with pytest.raises(LookupError, match="valid methods: lm, pso, pso\\+lm"):
        calibrate(problem, "gauss")
