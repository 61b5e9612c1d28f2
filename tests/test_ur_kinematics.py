"""ur_description's kinematics YAML of a (calibrated) UR arm: composed back into the arm, it gives
the calibrated model's joint axes and tool0 (<= 1e-9 m), and on the nominal ur5 it is
ur_description's own ur5 default."""

import numpy as np
import pinocchio as pin
import pytest
import yaml

from pinocal.model.error_models.generic import GenericErrorModel
from pinocal.model.robot import load_robot
from pinocal.model.ur_kinematics import ur_kinematics_yaml
from pinocal.workflows.pipeline import random_errors

NAMES = ("shoulder", "upper_arm", "forearm", "wrist_1", "wrist_2", "wrist_3")
KEYS = ("x", "y", "z", "roll", "pitch", "yaw")
# ur_description (urdf/ur_macro.xacro): base_link -> base_link_inertia, wrist_3_link -> tool0.
BASE_INERTIA = pin.SE3(pin.rpy.rpyToMatrix(0, 0, np.pi), np.zeros(3))
TOOL0 = pin.SE3(pin.rpy.rpyToMatrix(0, -np.pi / 2, -np.pi / 2), np.zeros(3)) * pin.SE3(
    pin.rpy.rpyToMatrix(np.pi / 2, 0, np.pi / 2), np.zeros(3)
)
# ur_description's config/ur5/default_kinematics.yaml (the UR5's D-H values).
UR5_DEFAULT = {
    "shoulder": (0, 0, 0.089159, 0, 0, 0),
    "upper_arm": (0, 0, 0, np.pi / 2, 0, 0),
    "forearm": (-0.425, 0, 0, 0, 0, 0),
    "wrist_1": (-0.39225, 0, 0.10915, 0, 0, 0),
    "wrist_2": (0, -0.09465, 0, np.pi / 2, 0, 0),
    "wrist_3": (0, 0.0823, 0, np.pi / 2, np.pi, np.pi),
}


def _placements(text: str) -> dict[str, pin.SE3]:
    kinematics = yaml.safe_load(text)["kinematics"]
    assert str(kinematics["hash"]).startswith("pinocal_")
    return {n: _se3([kinematics[n][k] for k in KEYS]) for n in NAMES}


def _se3(values) -> pin.SE3:
    return pin.SE3(pin.rpy.rpyToMatrix(*values[3:]), np.array(values[:3], dtype=float))


def _compose(placements: dict[str, pin.SE3], q: np.ndarray) -> list[pin.SE3]:
    """ur_description's frames F_1..F_6 at q in base_link: each placement, then Rz(q_i)."""
    frames, F = [], BASE_INERTIA
    for name, angle in zip(NAMES, q, strict=True):
        F = F * placements[name] * pin.SE3(pin.rpy.rpyToMatrix(0, 0, angle), np.zeros(3))
        frames.append(F)
    return frames


def _calibrated(name: str, seed: int):
    robot = load_robot(name)
    model = GenericErrorModel(robot)
    rng = np.random.default_rng(seed)
    return robot, model.apply(random_errors(model, rng, 5e-3, np.deg2rad(1.0))), rng


def test_the_nominal_ur5_gives_ur_descriptions_ur5_default():
    placements = _placements(ur_kinematics_yaml(load_robot("ur5")))
    for name, values in UR5_DEFAULT.items():
        expected = _se3(values)
        assert np.allclose(placements[name].translation, expected.translation, atol=1e-9), name
        assert np.allclose(placements[name].rotation, expected.rotation, atol=1e-9), name


@pytest.mark.parametrize(("name", "seed"), [("ur5", 0), ("ur5", 1), ("ur10", 2)])
def test_the_yaml_composes_back_into_the_calibrated_arm(name, seed):
    nominal, calibrated, rng = _calibrated(name, seed)
    placements = _placements(ur_kinematics_yaml(calibrated, nominal))
    model, data = calibrated.model, calibrated.model.createData()
    base = model.getFrameId("base_link")
    tool0 = nominal.model.getFrameId("tool0")  # the flange: tool0 of the URDF on wrist_3
    jMtool0 = nominal.model.frames[tool0].placement
    worst_position, worst_angle = 0.0, 0.0
    for _ in range(20):
        q = pin.randomConfiguration(model)
        pin.computeJointJacobians(model, data, q)  # and the forward kinematics
        pin.updateFramePlacements(model, data)
        oMbase = data.oMf[base]
        frames = _compose(placements, q)
        for j, F in enumerate(frames, start=1):  # each frame on the calibrated joint's axis
            J = pin.getJointJacobian(model, data, j, pin.LOCAL_WORLD_ALIGNED)
            axis = oMbase.rotation.T @ J[3:, model.joints[j].idx_v]  # in base_link
            offset = F.translation - oMbase.actInv(data.oMi[j]).translation
            worst_position = max(worst_position, np.linalg.norm(np.cross(offset, axis)))
            worst_angle = max(worst_angle, np.linalg.norm(np.cross(F.rotation[:, 2], axis)))
            assert F.rotation[:, 2] @ axis > 0  # the same sense: the controller's joint angles
        bMtool0 = oMbase.actInv(data.oMi[6] * jMtool0)
        error = pin.log6(bMtool0.actInv(frames[-1] * TOOL0)).vector
        worst_position = max(worst_position, np.linalg.norm(error[:3]))
        worst_angle = max(worst_angle, np.linalg.norm(error[3:]))
    assert worst_position <= 1e-9 and worst_angle <= 1e-9, (worst_position, worst_angle)


def test_a_calibrated_tool0_mount_does_not_move_the_flange():
    nominal, calibrated, _ = _calibrated("ur5", 3)
    with_nominal = _placements(ur_kinematics_yaml(calibrated, nominal))["wrist_3"]
    on_its_own = _placements(ur_kinematics_yaml(calibrated))["wrist_3"]
    # tool0 is the measured frame here: its fitted mount is the camera's, not the flange's
    assert not np.allclose(with_nominal.translation, on_its_own.translation, atol=1e-6)


@pytest.mark.parametrize("name", ["panda", "space_arm"])
def test_not_a_ur_arm_gives_none(name):
    assert ur_kinematics_yaml(load_robot(name)) is None
