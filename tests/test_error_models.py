"""Error models perturb a copy of the model, exactly as the perturbed D-H table says."""

import numpy as np
import pinocchio as pin
import pytest

from pinocal.exceptions import InvalidName
from pinocal.model.dh import forward_kinematics
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.robot import camera_pose, load_robot


def test_dh_parameter_names(scenario):
    names = scenario.error_model.names
    assert names[:8] == ("theta1", "d1", "a1", "alpha1", "theta2", "a2", "alpha2", "beta2")
    assert "beta3" in names and "d2" not in names and "d3" not in names and "beta6" not in names
    assert len(names) == 24


def test_dh_model_moves_frames_as_perturbed_table(scenario):
    model = scenario.error_model
    rng = np.random.default_rng(3)
    for _ in range(5):
        p = rng.normal(0, 0.01, model.size)
        robot = model.apply(p)
        table = model.table_with(p)
        data = robot.model.createData()
        for _ in range(20):
            q = rng.uniform(table.lower, table.upper)
            diff = camera_pose(robot, data, q).homogeneous - forward_kinematics(table, q)
            assert np.abs(diff).max() < 1e-12


def test_apply_never_mutates_the_callers_model(scenario):
    model = scenario.error_model
    before = [M.copy() for M in model.robot.model.jointPlacements]
    model.apply(np.full(model.size, 0.01))
    after = list(model.robot.model.jointPlacements)
    assert all(a.isApprox(b, 0.0) for a, b in zip(before, after, strict=True))


def test_generic_model_is_exp6_per_placement():
    robot = load_robot("ur5")
    model = GenericErrorModel(robot)
    assert model.size == 6 * 7 and model.names[0] == "shoulder_pan_joint.tx"
    p = np.zeros(model.size)
    p[6 * 2 + 3] = 0.01  # elbow_joint.rx
    joints, _ = model.placements(p)
    expected = robot.model.jointPlacements[3] * pin.exp6(np.array([0, 0, 0, 0.01, 0, 0]))
    assert joints[2].isApprox(expected, 1e-14)


def test_vector_rejects_unknown_names(scenario):
    with pytest.raises(InvalidName, match="valid parameters: theta1, d1"):
        scenario.error_model.vector({"d2": 1.0})
