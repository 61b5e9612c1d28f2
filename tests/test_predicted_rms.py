"""The predicted pose RMS from the diagonal of J C J^T equals the full covariances' traces."""

from __future__ import annotations

import numpy as np

from pinocal.fit.problem import Problem
from pinocal.fit.uncertainty import predicted_pose_rms
from pinocal.model.kinematics import Kinematics
from pinocal.model.robot import load_robot
from pinocal.model.sampling import random_configurations
from pinocal.simulation.camera import NoiseModel
from pinocal.workflows.pipeline import make_error_model, place_plate, simulate_dataset


def test_predicted_pose_rms_equals_the_traces_of_the_pose_covariances():
    robot = load_robot("ur5")
    rng = np.random.default_rng(5)
    model = make_error_model(robot, "generic")
    noise = NoiseModel()
    data = simulate_dataset(model, np.zeros(model.size), place_plate(robot, rng), 8, 1, noise, rng)
    problem = Problem(model, data.measurements(), "plate", free=range(0, model.size, 2))
    A = rng.normal(size=(problem.size, problem.size))
    C = 1e-6 * A @ A.T  # any covariance [m, rad]^2
    qs = random_configurations(robot, rng, 25)
    x = problem.x0() + 1e-3 * rng.normal(size=problem.size)
    position, orientation = predicted_pose_rms(problem, x, C, qs)
    _, J = Kinematics(model).poses_and_jacobians(problem.parameters(x), qs)
    J = J[:, :, list(problem.free)]
    n = len(problem.free)
    cov = np.einsum("kij,jl,kml->kim", J, C[:n, :n], J)  # each pose's 6 x 6 covariance
    expected_position = np.sqrt(np.mean(np.trace(cov[:, :3, :3], axis1=1, axis2=2)))
    expected_orientation = np.sqrt(np.mean(np.trace(cov[:, 3:, 3:], axis1=1, axis2=2)))
    assert abs(position - expected_position) <= 1e-12 * expected_position
    assert abs(orientation - expected_orientation) <= 1e-12 * expected_orientation
