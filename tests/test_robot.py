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
    branched = "branched (the longest chain, the rest locked)"
    assert list(groups) == ["embedded", "arms", "short chains", branched]
    assert {"ur5", "panda", "kinova", "z1", "so100", "so101", "xarm7"} <= set(groups["arms"])
    assert {"go1", "talos", "tiago", "tiago_no_hand"} <= set(groups[branched])
    assert not set(groups["arms"]) & set(groups[branched])
    with pytest.raises(InvalidName, match="valid robots: embedded: space_arm; arms: .*ur5") as info:
        load_robot("r2d2")
    assert "short chains: " in str(info.value) and "tiago" in str(info.value)


def test_a_branching_robot_gets_the_end_of_its_longest_chain_said_in_one_line(caplog):
    """TIAGo (head and wheels off the arm): the arm's end, the rest locked, one warning line."""
    with caplog.at_level("WARNING", logger="pinocal"):
        robot = load_robot("tiago")
    assert robot.joint_names == ("torso_lift_joint", *(f"arm_{i}_joint" for i in range(1, 8)))
    assert {"head_1_joint", "head_2_joint", "wheel_left_joint"} <= set(robot.locked)
    assert robot.camera_frame == "wrist_ft_tool_link"
    (line,) = [r.getMessage() for r in caplog.records]
    assert "\n" not in line
    assert "wrist_ft_tool_link, at the end of its longest chain (8 joints" in line
    assert "head_1_joint, head_2_joint, wheel_left_joint, wheel_right_joint locked" in line
    robot = load_robot("go1", camera_frame="FL_foot")
    assert robot.joint_names == ("FL_hip_joint", "FL_thigh_joint", "FL_calf_joint")


@pytest.mark.parametrize(
    ("name", "frame", "expected"),
    [
        ("ur55", None, "unknown robot 'ur55' (did you mean 'ur5'?)"),
        ("ur5", "tool00", "unknown frame 'tool00' (did you mean 'tool0'?)"),
        ("tiagoo", None, "(did you mean 'tiago'?)"),
    ],
)
def test_unknown_names_suggest_the_closest(name, frame, expected):
    with pytest.raises(InvalidName) as info:
        load_robot(name, frame)
    assert expected in str(info.value)
