"""The space arm URDF is generated from its D-H table and reproduces the D-H product."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import yourdfpy

from pinocal.model.dh import forward_kinematics, load_dh_table
from pinocal.model.robot import camera_pose, embedded_path, load_robot

ROOT = Path(__file__).resolve().parents[1]


def test_urdf_is_generated_from_table():
    script = ROOT / "scripts" / "make_space_arm_urdf.py"
    done = subprocess.run([sys.executable, str(script), "--check"], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr


def test_pinocchio_matches_dh_product():
    robot = load_robot("space_arm")
    table = load_dh_table(embedded_path("space_arm") / "dh.json")
    data = robot.model.createData()
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(200):
        q = rng.uniform(table.lower, table.upper)
        diff = camera_pose(robot, data, q).homogeneous - forward_kinematics(table, q)
        worst = max(worst, np.abs(diff).max())
    assert worst < 1e-12


def test_yourdfpy_matches_pinocchio():
    robot = load_robot("space_arm")
    urdf = yourdfpy.URDF.load(str(robot.urdf), load_meshes=False)
    data = robot.model.createData()
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform(robot.model.lowerPositionLimit, robot.model.upperPositionLimit)
        urdf.update_cfg(dict(zip(robot.joint_names, q, strict=True)))
        T = urdf.get_transform("camera", "link0")
        assert np.abs(T - camera_pose(robot, data, q).homogeneous).max() < 1e-12


def test_urdf_has_limits_and_visuals():
    robot = load_robot("space_arm")
    limits = np.rad2deg(robot.model.upperPositionLimit)
    np.testing.assert_allclose(limits, [170, 120, 150, 170, 120, 180])
    geometry = pin.buildGeomFromUrdf(robot.model, str(robot.urdf), pin.GeometryType.VISUAL)
    assert geometry.ngeoms >= 13
