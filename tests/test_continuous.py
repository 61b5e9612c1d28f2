"""Continuous joints (unbounded revolute, q = (cos, sin)) are calibrated like revolute ones.

On example-robot-data's ``kinova`` (three continuous joints) and on a small hand-made URDF with
continuous joints about an aligned and an unaligned axis, and a gripper finger to lock.
"""

import json

import numpy as np
import pinocchio as pin
import pytest

from pinocal.cli import main
from pinocal.fit.batch_cost import BatchCost
from pinocal.fit.problem import Problem
from pinocal.model import batch
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.robot import (
    angles_from_configuration,
    camera_pose,
    configuration_from_angles,
    joint_limits,
    load_robot,
)
from pinocal.observations.datafile import format_measurements, parse_measurements
from pinocal.report.validation import base_aligned_errors
from pinocal.simulation.camera import Plate, random_configuration, simulate_raw

ENGINES = [
    pytest.param(
        "numba", marks=pytest.mark.skipif(batch.numba_kernels() is None, reason="no numba")
    ),
    "numpy",
]

URDF = """<?xml version="1.0"?>
<robot name="spinner">
  <link name="base_link"/>
  <link name="link1"/>
  <link name="link2"/>
  <link name="link3"/>
  <link name="link4"/>
  <link name="camera_link"/>
  <link name="finger"/>
  <joint name="j1" type="continuous">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0.05 0.3" rpy="0 1.5707963267949 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="j3" type="continuous">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.3 0 0" rpy="0.1 0 0"/>
    <axis xyz="0 0.6 0.8"/>
  </joint>
  <joint name="j4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.25 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.5" upper="2.5" effort="1" velocity="1"/>
  </joint>
  <joint name="camera_mount" type="fixed">
    <parent link="link4"/>
    <child link="camera_link"/>
    <origin xyz="0.05 0 0.02" rpy="0 -1.2 0"/>
  </joint>
  <joint name="finger_joint" type="prismatic">
    <parent link="link4"/>
    <child link="finger"/>
    <origin xyz="0.03 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="1" velocity="1"/>
  </joint>
</robot>
"""


@pytest.fixture(scope="module")
def spinner(tmp_path_factory):
    path = tmp_path_factory.mktemp("spinner") / "spinner.urdf"
    path.write_text(URDF)
    return path


def _robots(spinner):
    return {"kinova": load_robot("kinova"), "spinner": load_robot(spinner)}


def test_spinner_chain_locks_the_finger_and_keeps_continuous_joints(spinner):
    robot = load_robot(spinner)
    assert robot.camera_frame == "camera_link" and robot.locked == ("finger_joint",)
    assert robot.joint_names == ("j1", "j2", "j3", "j4")
    assert (robot.model.nq, robot.model.nv) == (6, 4)


@pytest.mark.parametrize("name", ["kinova", "spinner"])
def test_fk_agrees_with_yourdfpy(spinner, name):
    import yourdfpy

    robot = _robots(spinner)[name]
    urdf = yourdfpy.URDF.load(
        str(robot.urdf), load_meshes=False, build_scene_graph=True, load_collision_meshes=False
    )
    rng = np.random.default_rng(0)
    data = robot.model.createData()
    for _ in range(20):
        q = random_configuration(robot, rng)
        angles = angles_from_configuration(robot, q)
        cfg = dict.fromkeys(urdf.actuated_joint_names, 0.0)
        cfg.update(zip(robot.joint_names, angles, strict=True))
        urdf.update_cfg(cfg)
        want = urdf.get_transform(robot.camera_frame, urdf.base_link)
        np.testing.assert_allclose(camera_pose(robot, data, q).homogeneous, want, atol=1e-12)


def test_angles_round_trip_and_limits(spinner):
    robot = load_robot(spinner)
    angles = np.random.default_rng(1).uniform(-np.pi, np.pi, (7, 4))
    qs = configuration_from_angles(robot, angles)
    np.testing.assert_allclose(
        qs[:, :2], np.column_stack([np.cos(angles[:, 0]), np.sin(angles[:, 0])])
    )
    np.testing.assert_allclose(angles_from_configuration(robot, qs), angles, atol=1e-15)
    lower, upper = joint_limits(robot)
    np.testing.assert_array_equal(lower, [-np.inf, -2, -np.inf, -2.5])
    np.testing.assert_array_equal(upper, [np.inf, 2, np.inf, 2.5])


def test_random_configurations_turn_continuous_joints_all_round(spinner):
    robot = load_robot(spinner)
    rng = np.random.default_rng(2)
    angles = angles_from_configuration(
        robot, np.array([random_configuration(robot, rng) for _ in range(400)])
    )
    assert np.all(np.abs(angles[:, [0, 2]]) <= np.pi)
    assert angles[:, 0].min() < -3 and angles[:, 0].max() > 3


def test_measurement_file_has_one_angle_column_per_continuous_joint(spinner):
    robot = load_robot(spinner)
    rng = np.random.default_rng(3)
    qs = np.array([random_configuration(robot, rng) for _ in range(5)])
    raw = simulate_raw(robot, Plate(), qs, rng)
    text = format_measurements(qs, raw, robot)
    assert text.splitlines()[0] == "pose,j1,j2,j3,j4,x,y,z,qx,qy,qz,qw"
    np.testing.assert_allclose(parse_measurements(text, robot).qs, qs, atol=1e-15)
    bad = text.replace(text.splitlines()[1].split(",")[2], "7.5", 1)  # j2 beyond its limit
    with pytest.raises(ValueError, match=r"column 'j2': 7.5 is outside the URDF limits \[-2, 2\]"):
        parse_measurements(bad, robot)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("formulation", ["adjacent", "plate"])
@pytest.mark.parametrize("name", ["kinova", "spinner"])
def test_batched_cost_matches_reference(spinner, name, formulation, engine):
    from pinocal.simulation.camera import simulate_measurements

    model = GenericErrorModel(_robots(spinner)[name])
    rng = np.random.default_rng(4)
    qs = np.array([random_configuration(model.robot, rng) for _ in range(12)])
    true_robot = model.apply(rng.normal(0, 1e-3, model.size))
    data = simulate_measurements(true_robot, Plate(), qs, rng)
    problem = Problem(model, data, formulation)
    xs = problem.x0() + rng.uniform(-10e-3, 10e-3, (17, problem.size))
    want = problem.costs(xs, batched=False)
    np.testing.assert_allclose(BatchCost(problem, engine)(xs), want, rtol=1e-12)


@pytest.mark.parametrize("name", ["kinova", "spinner"])
def test_noise_free_simulate_calibrate_recovers_the_camera_pose(tmp_path, spinner, name):
    which = ["--robot", "kinova"] if name == "kinova" else ["--urdf", str(spinner)]
    data = tmp_path / "data.csv"
    noise = ["--noise-mm", "0", "--noise-deg", "0"]
    simulate = ["simulate", *which, "--n-poses", "30", "--repetitions", "1", *noise]
    assert main([*simulate, "--seed", "5", "--out", str(data)]) == 0
    out = tmp_path / "out"
    assert main(["calibrate", *which, "--data", str(data), "--out", str(out), "--quiet"]) == 0
    record = json.loads((out / "calibration.json").read_text())
    nominal = load_robot("kinova" if name == "kinova" else spinner)
    stem = "kinova" if name == "kinova" else "spinner"
    corrected = load_robot(out / f"{stem}_calibrated.urdf", record["corrected_camera_frame"])
    model = GenericErrorModel(nominal)
    truth = json.loads((tmp_path / "data.truth.json").read_text())["true_parameters"]
    true_robot = model.apply(model.vector(truth))
    rng = np.random.default_rng(11)  # configurations never used in the fit
    qs = [random_configuration(nominal, rng) for _ in range(100)]
    d_true, d_cal = true_robot.model.createData(), corrected.model.createData()
    true = [camera_pose(true_robot, d_true, q) for q in qs]
    cal = [camera_pose(corrected, d_cal, q) for q in qs]
    position, orientation, _ = base_aligned_errors(true, cal)
    assert position.max() * 1e3 < 1e-6 and orientation.max() < 1e-9
    text = (out / f"{stem}_calibrated.urdf").read_text()
    assert text.count('type="continuous"') == (3 if name == "kinova" else 2)


def test_unsupported_joint_kind_message(tmp_path):
    path = tmp_path / "floating.urdf"
    path.write_text(
        URDF.replace('name="j2" type="revolute"', 'name="j2" type="floating"').replace(
            "spinner", "floating"
        )
    )
    with pytest.raises(ValueError, match="revolute \\(bounded or continuous\\) and prismatic"):
        load_robot(path)


def test_pinocchio_continuous_joint_uses_cos_sin_as_given():
    """What the batched engine relies on: the joint motion is (cos, sin) read from q as is."""
    model = pin.Model()
    model.addJoint(0, pin.JointModelRUBZ(), pin.SE3.Identity(), "j")
    data = model.createData()
    pin.forwardKinematics(model, data, np.array([0.6, 0.8]))
    np.testing.assert_allclose(data.oMi[1].rotation[:2, 0], [0.6, 0.8], atol=1e-16)
