"""Analytic Jacobians against central finite differences (tolerance 1e-7 relative)."""

import numpy as np
import pytest
from conftest import assert_jacobian_matches_central_differences, pose_central_differences

from pinocal.fit.problem import Problem
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.kinematics import Kinematics
from pinocal.model.robot import load_robot
from pinocal.observations.target_in_camera import FORMULATIONS
from pinocal.simulation.camera import NoiseModel, simulate_measurements


def _models(scenario):
    return {"dh": scenario.error_model, "generic": GenericErrorModel(load_robot("space_arm"))}


@pytest.mark.parametrize("kind", ["dh", "generic"])
def test_camera_pose_jacobian(scenario, space_qs, kind):
    model = _models(scenario)[kind]
    kin = Kinematics(model)
    rng = np.random.default_rng(0)
    p = rng.normal(0, 0.01, model.size)
    qs = space_qs[:4]
    _, J = kin.poses_and_jacobians(p, qs)
    np.testing.assert_allclose(J, pose_central_differences(kin, p, qs), atol=1e-7)


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("kind", ["dh", "generic"])
def test_residual_jacobian(scenario, space_qs, formulation, kind):
    model = _models(scenario)[kind]
    rng = np.random.default_rng(1)
    true_robot = model.apply(rng.normal(0, 2e-3, model.size))
    data = simulate_measurements(true_robot, scenario.plate, space_qs[:8], rng, NoiseModel(), 2)
    problem = Problem(model, data, formulation)
    x = rng.normal(0, 1e-3, problem.size)
    assert_jacobian_matches_central_differences(problem, x)
