"""Shared fixtures: the space arm scenario and small simulated data sets."""

from __future__ import annotations

import numpy as np
import pytest

from pinocal.simulation.camera import sample_calibration_configurations, simulate_measurements
from pinocal.simulation.scenario import paper_scenario


@pytest.fixture(scope="session")
def scenario():
    return paper_scenario()


@pytest.fixture(scope="session")
def space_qs(scenario):
    rng = np.random.default_rng(7)
    return sample_calibration_configurations(scenario.error_model.robot, scenario.plate, 40, rng)


@pytest.fixture(scope="session")
def noise_free(scenario, space_qs):
    """Noise-free measurements of the true space arm at 40 visible configurations."""
    true_robot = scenario.error_model.apply(scenario.p_true)
    rng = np.random.default_rng(8)
    return simulate_measurements(
        true_robot, scenario.plate, space_qs, rng, scenario.noise.scaled(0.0), 1
    )


@pytest.fixture
def check_example_counts(record_property):
    """Check and record that every hypothesis test of a module that ran reached max_examples.

    Returns a function ``check(examples, max_examples, what)`` of two {test name: count} dicts.
    """

    def check(examples: dict, max_examples: dict, what: str) -> None:
        ran = {name: examples[name] for name in max_examples if examples[name]}
        if not ran:
            pytest.skip(f"no {what} test ran in this session")
        for name, count in ran.items():
            record_property(f"examples.{name}", count)
            print(f"{name}: {count} examples (max_examples={max_examples[name]})")
        short = {name: n for name, n in ran.items() if n < max_examples[name]}
        assert not short, f"too few examples ran: {short}; expected {max_examples}"

    return check


def assert_jacobian_matches_central_differences(problem, x, h: float = 1e-6, tol: float = 1e-7):
    """The analytic residual Jacobian of ``problem`` at x against central differences.

    The tolerance is relative to the largest entry (or absolute below 1).
    """
    _, J = problem.residuals_and_jacobian(x)
    fd = np.array(
        [
            (problem.residuals(x + h * e) - problem.residuals(x - h * e)) / (2 * h)
            for e in np.eye(problem.size)
        ]
    ).T
    assert np.abs(J - fd).max() < tol * max(1.0, np.abs(fd).max())
