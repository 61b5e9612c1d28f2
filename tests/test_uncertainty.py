"""The predicted reference error from the parameter covariance matches a Monte Carlo."""

import numpy as np
import pytest

from pinocal.fit.identifiability import analyse
from pinocal.fit.problem import Problem
from pinocal.fit.solvers import calibrate
from pinocal.fit.uncertainty import covariance, cramer_rao, predicted_pose_rms
from pinocal.report.validation import view_errors
from pinocal.simulation.camera import sample_reference_configurations, simulate_measurements


@pytest.mark.parametrize("formulation", ["adjacent", "plate"])
def test_covariance_predicts_monte_carlo(scenario, space_qs, formulation):
    model, qs = scenario.error_model, space_qs[:20]
    true_robot = model.apply(scenario.p_true)
    reference = sample_reference_configurations(model.robot, 20, np.random.default_rng(4))
    squared = []
    for seed in range(30):
        data = simulate_measurements(
            true_robot, scenario.plate, qs, np.random.default_rng(seed), scenario.noise, 3
        )
        problem = Problem(model, data, formulation)
        problem = problem.with_free(analyse(problem).free)
        result = calibrate(problem, "lm")
        if seed == 0:
            unc = covariance(problem, result.x, scenario.noise)
            predicted = predicted_pose_rms(problem, result.x, unc.covariance, reference)
        position, _ = view_errors(
            model, scenario.p_true, result.parameters, reference, problem.free
        )["aligned"]
        squared.append(position**2)
    observed = np.sqrt(np.mean(squared))
    assert abs(predicted[0] / observed - 1) < 0.25
    assert 0.6 < unc.residual_scale < 1.4


def test_plate_formulation_is_near_the_cramer_rao_bound(scenario, space_qs):
    model = scenario.error_model
    data = simulate_measurements(
        model.apply(scenario.p_true),
        scenario.plate,
        space_qs,
        np.random.default_rng(0),
        scenario.noise,
        10,
    )
    problem = Problem(model, data, "plate")
    problem = problem.with_free(analyse(problem).free)
    x = calibrate(problem, "lm").x
    sandwich = covariance(problem, x, scenario.noise).covariance
    bound = cramer_rao(problem, x, scenario.noise)
    ratio = np.sqrt(np.diag(sandwich) / np.diag(bound))
    assert np.all(ratio > 1 - 1e-6) and np.median(ratio) < 1.2
