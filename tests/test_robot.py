"""Loading arms by name or path, with clear errors for bad names."""

import numpy as np
import pinocchio as pin
import pytest

import pinocal
from pinocal.exceptions import InvalidInput, InvalidName, PinocalError
from pinocal.model.robot import load_robot


def test_all_names_import():
    for name in pinocal.__all__:
        assert hasattr(pinocal, name), name


@pytest.mark.parametrize(
    ("name", "nq", "camera"),
    [("space_arm", 6, "camera"), ("ur5", 6, "tool0"), ("panda", 7, "panda_hand_tcp")],
)
def test_load_by_name(name, nq, camera):
    robot = load_robot(name)
    assert robot.model.nq == nq and robot.camera_frame == camera


def test_load_by_path_with_camera_frame():
    path = load_robot("space_arm").urdf
    robot = load_robot(path, camera_frame="link5")
    assert robot.model.nq == 5 and robot.camera_frame == "link5"


def test_unknown_frame_lists_valid_frames():
    with pytest.raises(InvalidName, match="unknown frame 'nope'; valid frames: .*tool0"):
        load_robot("ur5", camera_frame="nope")


def test_unknown_robot_lists_valid_robots():
    with pytest.raises(LookupError, match="valid robots: .*space_arm.*ur5"):
        load_robot("r2d2")


def test_missing_urdf(tmp_path):
    with pytest.raises(InvalidInput, match="URDF file not found"):
        load_robot(tmp_path / "missing.urdf")


def test_malformed_urdf(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(PinocalError, match="malformed URDF"):
        load_robot(bad)


def test_camera_offset_adds_a_frame():
    offset = [0.01, 0.02, 0.1, 0.1, -0.2, 0.3]
    robot = load_robot("ur5", camera_offset=offset)
    camera = robot.model.frames[robot.camera_frame_id].placement
    tool = robot.model.frames[robot.model.getFrameId("tool0")].placement
    expected = tool * pin.SE3(pin.rpy.rpyToMatrix(*offset[3:]), np.array(offset[:3]))
    assert robot.camera_frame == "camera" and camera.isApprox(expected, 1e-12)


@pytest.mark.parametrize(
    ("name", "frame", "locked"),
    [
        ("z1", "link06", ("jointGripper",)),
        ("so100", "gripper", ("gripper",)),
        ("so101", "gripper_frame_link", ("gripper",)),
        ("kinova", "j2s6s200_end_effector", ()),
        ("talos_arm", "wrist_left_ft_tool_link", ("gripper_left_joint",)),
        ("ur10", "tool0", ()),
    ],
)
def test_default_frame_is_before_the_gripper(name, frame, locked):
    robot = load_robot(name)
    assert robot.camera_frame == frame and robot.locked == locked
    assert not any("gripper" in joint or "finger" in joint for joint in robot.joint_names)


def test_camera_frame_overrides_the_default():
    robot = load_robot("z1", camera_frame="gripperMover")
    assert robot.joint_names[-1] == "jointGripper" and robot.locked == ()


def test_robots_list_is_arms_first_and_only_what_pinocal_calibrates():
    from pinocal.model.catalogue import calibratable_robots

    groups = calibratable_robots()
    assert list(groups) == ["embedded", "arms", "short chains"]
    assert {"ur5", "panda", "kinova", "z1", "so100", "so101", "xarm7"} <= set(groups["arms"])
    listed = {name for names in groups.values() for name in names}
    assert not listed & {"go1", "anymal", "talos", "romeo", "baxter", "tiago", "b1_z1", "icub"}
    with pytest.raises(InvalidName, match="valid robots: embedded: space_arm; arms: .*ur5") as info:
        load_robot("r2d2")
    assert "go1" not in str(info.value) and "short chains: " in str(info.value)


def test_branching_robot_asks_for_a_frame():
    with pytest.raises(InvalidInput, match="not a serial arm.*--camera-frame"):
        load_robot("go1")
    robot = load_robot("go1", camera_frame="FL_foot")
    assert robot.joint_names == ("FL_hip_joint", "FL_thigh_joint", "FL_calf_joint")
