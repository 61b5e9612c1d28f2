"""Two chains (issue 21): a head camera seeing a board in the hand of TIAGo or TALOS.

The measured pose is the camera's in the hand link, ``lMc = oMl^-1 oMc``; the board's pose in the
link is the nuisance. Oracles: the Jacobians against central differences, noise-free recovery of
the kept parameters, the dropped set by name and reason, and a corrected URDF that reproduces
held-out measurements.
"""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
from conftest import assert_jacobian_matches_central_differences, pose_central_differences

from pinocal.cli import main
from pinocal.exceptions import InvalidInput
from pinocal.fit.identifiability import analyse, consistent_problem
from pinocal.fit.problem import Problem
from pinocal.fit.solvers import calibrate
from pinocal.io import pose_from_record
from pinocal.model.kinematics import Kinematics
from pinocal.model.robot import camera_pose, load_robot
from pinocal.observations.datafile import read_measurements
from pinocal.simulation.camera import NoiseModel, Plate
from pinocal.workflows.pipeline import make_error_model, random_errors, simulate_dataset

TIAGO = ("tiago", "xtion_rgb_optical_frame", "arm_tool_link")
TALOS = ("talos", "rgbd_rgb_optical_frame", "gripper_left_base_link")
#: A board pose in TIAGo's arm_tool_link that the head camera sees (found by place_target).
TIAGO_BOARD = "0,0,0,1.619,0,-1.716"
ROBOTS: dict = {}


def _robot(spec=TIAGO):  # noqa: ANN001, ANN202
    if spec not in ROBOTS:
        name, camera, target = spec
        ROBOTS[spec] = load_robot(name, camera, target_frame=target)
    return ROBOTS[spec]


def _board() -> Plate:
    xyzrpy = np.array([float(v) for v in TIAGO_BOARD.split(",")])
    return Plate(pin.SE3(pin.rpy.rpyToMatrix(*xyzrpy[3:]), xyzrpy[:3]))


def test_both_branches_are_kept_and_the_rest_locked():
    robot = _robot()
    assert robot.joint_names == (
        "torso_lift_joint",
        *(f"arm_{i}_joint" for i in range(1, 8)),
        "head_1_joint",
        "head_2_joint",
    )
    assert "wheel_left_joint" in robot.locked and "hand_thumb_joint" in robot.locked


def test_the_measured_pose_is_the_camera_in_the_target_link():
    robot = _robot()
    q = pin.randomConfiguration(robot.model)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    oMc = data.oMf[robot.camera_frame_id]
    oMl = data.oMf[robot.target_frame_id]
    lMc = camera_pose(robot, robot.model.createData(), q)
    assert np.allclose(lMc.homogeneous, (oMl.inverse() * oMc).homogeneous, atol=1e-12)


def test_a_target_on_the_camera_chain_is_refused():
    with pytest.raises(InvalidInput, match="on the camera's chain"):
        load_robot("tiago", "xtion_rgb_optical_frame", target_frame="head_2_link")
    with pytest.raises(InvalidInput, match="needs the frame that carries the target"):
        load_robot("tiago", "xtion_rgb_optical_frame", target_offset=np.zeros(6))


@pytest.mark.parametrize("spec", [TIAGO, TALOS])
def test_camera_in_link_jacobian_matches_central_differences(spec):
    model = make_error_model(_robot(spec), "generic")
    kin = Kinematics(model)
    assert kin.engine == "pinocchio"
    rng = np.random.default_rng(5)
    p = rng.normal(0, 0.01, model.size)
    qs = np.array([pin.randomConfiguration(model.robot.model) for _ in range(3)])
    _, J = kin.poses_and_jacobians(p, qs)
    worst = float(np.abs(J - pose_central_differences(kin, p, qs)).max())
    assert worst < 1e-7


@pytest.mark.parametrize("formulation", ["plate", "adjacent"])
def test_residual_jacobian_of_a_two_chain_problem(formulation):
    robot = _robot()
    model = make_error_model(robot, "generic")
    rng = np.random.default_rng(2)
    p_true = random_errors(model, rng, 1e-3, np.deg2rad(0.2))
    data = simulate_dataset(model, p_true, _board(), 8, 1, NoiseModel(), rng)
    problem = Problem(model, data.measurements(), formulation)
    assert_jacobian_matches_central_differences(problem, rng.normal(0, 1e-3, problem.size))


def _dropped(level: str, n: int = 30, seed: int = 0):  # noqa: ANN202
    model = make_error_model(_robot(), level)
    rng = np.random.default_rng(seed)
    data = simulate_dataset(model, model.zeros(), _board(), n, 1, NoiseModel(0.0, 0.0), rng)
    return (
        model,
        rng,
        data,
        analyse(consistent_problem(Problem(model, data.measurements(), "plate"))),
    )


def test_the_dropped_offsets_are_named_by_their_branch():
    """Offsets of TIAGo's head camera and hand: the torso lift is shared and cancels, the board
    absorbs the wrist's last roll, the camera correction absorbs the head's tilt."""
    _, _, _, ident = _dropped("offsets")
    assert ident.dropped == ("torso_lift_joint.offset", "arm_7_joint.offset", "head_2_joint.offset")
    assert "cancels exactly" in ident.reasons["torso_lift_joint.offset"]
    assert "absorbed by the target's pose in arm_tool_link" in ident.reasons["arm_7_joint.offset"]
    assert "xtion_rgb_optical_frame_mount" in ident.reasons["head_2_joint.offset"]


@pytest.mark.parametrize("level", ["frames", "offsets", "dh", "generic"])
def test_noise_free_recovery_of_the_kept_parameters(level):
    """Truth in the identifiable set, 30 configurations: recovered to 1e-9."""
    model, rng, first, ident = _dropped(level)
    shared = [n for n in model.names if n.startswith("torso_lift_joint.")]
    assert set(shared) <= set(ident.dropped)  # the shared joint cancels, whatever the level
    assert all("cancels exactly" in ident.reasons[n] for n in shared)
    p_true = np.zeros(model.size)
    free = list(ident.free)
    p_true[free] = random_errors(model, rng, 1e-3, np.deg2rad(0.2))[free]
    exact = NoiseModel(0.0, 0.0)
    data = simulate_dataset(model, p_true, _board(), 30, 1, exact, rng, qs=first.qs)
    problem = Problem(model, data.measurements(), "plate", free)
    result = calibrate(problem, "lm")
    assert np.abs(result.parameters - p_true).max() <= 1e-9


ROBOT_ARGS = ["--robot", "tiago", "--frame", TIAGO[1], "--target-frame", TIAGO[2]]


def _calibrate_args(data) -> list[str]:  # noqa: ANN001
    cal = ["calibrate", *ROBOT_ARGS, "--data", str(data), "--error-model", "offsets"]
    return [*cal, "--noise-mm", "0.8", "--noise-deg", "0.1", "--robust", "off", "--no-report"]


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):  # noqa: ANN001, ANN201
    """simulate (noise-free, offsets, 30 + 10 held out) and calibrate TIAGo: the folder."""
    tmp_path = tmp_path_factory.mktemp("two_chains")
    data = tmp_path / "data.csv"
    sim = ["simulate", *ROBOT_ARGS, "--target-offset", TIAGO_BOARD, "--n-poses", "30"]
    sim += ["--repetitions", "1", "--noise-mm", "0", "--noise-deg", "0", "--holdout", "10"]
    sim += ["--error-model", "offsets", "--seed", "3", "--out", str(data), "--quiet"]
    assert main(sim) == 0
    assert main([*_calibrate_args(data), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    return tmp_path


def test_cli_corrected_urdf_reproduces_held_out_measurements(cli_run):
    """simulate (noise-free, offsets) -> calibrate -> reload the corrected URDF with its
    <link>_target: the held-out target poses in the camera are reproduced to 1e-9."""
    tmp_path, out = cli_run, cli_run / "out"
    cal = _calibrate_args(tmp_path / "data.csv")
    record = json.loads((out / "calibration.json").read_text())
    assert record["target_frame"] == "arm_tool_link"
    assert record["corrected_target_frame"] == "arm_tool_link_target"
    assert set(record["plate_pose"]) == {"xyz", "quat_xyzw"}
    corrected = load_robot(
        out / record["corrected_urdf"],
        record["corrected_frame"],
        target_frame=record["corrected_target_frame"],
    )
    truth = json.loads((tmp_path / "data.truth.json").read_text())
    board = truth["fixed_frame_pose"]  # the true board in the link: identity after the offset
    assert np.allclose(board["xyz"], 0.0, atol=1e-12)
    held = read_measurements(tmp_path / "data.holdout.csv", corrected, "target-in-camera")
    data_ = corrected.model.createData()
    worst = 0.0
    for k, q in enumerate(held.qs):
        # The fitted board is the corrected frame: the prediction is its pose in the camera.
        predicted = camera_pose(corrected, data_, q).inverse()
        worst = max(worst, float(np.abs(predicted.homogeneous - held.tMc[k]).max()))
    assert worst <= 1e-9
    # A nominal board pose (--target-offset) only renames the frame: plate_pose, in the link,
    # is the same fit.
    offset = tmp_path / "offset"
    moved = ["--target-offset", "0.01,-0.02,0.03,1.5,0.1,-1.6"]
    assert main([*cal, *moved, "--out", str(offset), "--quiet"]) == 0
    again = json.loads((offset / "calibration.json").read_text())
    assert again["target_frame"] == "arm_tool_link"
    a, b = (pose_from_record(r["plate_pose"]) for r in (record, again))
    assert np.abs(pin.log6(a.actInv(b)).vector).max() < 1e-9


def test_the_batched_cost_of_particles_is_the_two_chain_cost():
    """PSO's batched cost is of one serial chain: a two-chain problem costs row by row."""
    model = make_error_model(_robot(), "offsets")
    rng = np.random.default_rng(7)
    p_true = random_errors(model, rng, 1e-3, np.deg2rad(0.2))
    data = simulate_dataset(model, p_true, _board(), 6, 1, NoiseModel(), rng)
    problem = Problem(model, data.measurements(), "plate")
    xs = rng.normal(0, 1e-3, (3, problem.size))
    assert np.allclose(problem.costs(xs), [problem.cost(x) for x in xs], rtol=1e-12)


def _independent_collisions(robot, qs):  # noqa: ANN001, ANN202
    """Per configuration, whether the URDF's collision meshes (SRDF pairs removed) collide."""
    from pinocal.plan.candidates import find_srdf, package_dirs

    geom = pin.buildGeomFromUrdf(
        robot.model,
        str(robot.urdf),
        pin.GeometryType.COLLISION,
        package_dirs=package_dirs(robot.urdf),
    )
    geom.addAllCollisionPairs()
    pin.removeCollisionPairs(robot.model, geom, str(find_srdf(robot)))
    data, geom_data = robot.model.createData(), geom.createData()
    return [pin.computeCollisions(robot.model, data, geom, geom_data, q, True) for q in qs]


def test_simulated_hand_views_are_free_of_self_collision():
    """TALOS (with an SRDF): views of the board sampled without the check collide, with it none."""
    from pinocal.plan.self_collision import SelfCollision
    from pinocal.simulation.camera import sample_calibration_configurations
    from pinocal.simulation.hand_target import facing

    robot = _robot(TALOS)
    board = Plate(facing(np.array([0.124, -0.194, 0.973]), np.zeros(3)))
    rng = np.random.default_rng(3)
    unchecked = sample_calibration_configurations(robot, board, 30, rng)
    assert any(_independent_collisions(robot, unchecked))
    free = SelfCollision(robot, rng).free
    checked = sample_calibration_configurations(robot, board, 30, rng, free=free)
    assert not any(_independent_collisions(robot, checked))


def test_pixels_of_a_board_in_the_hand_jacobian_and_recovery():
    """The pixels kind on two chains: Jacobian against central differences, and noise-free
    corner detections recover the kept parameters to 1e-9."""
    pytest.importorskip("cv2")
    from pinocal.simulation.camera import sample_calibration_configurations
    from pinocal.simulation.pixels import centred, simulate_pixels
    from pinocal.vision.intrinsics import Intrinsics
    from pinocal.vision.targets import chessboard

    robot = _robot()
    model = make_error_model(robot, "offsets")
    rng = np.random.default_rng(11)
    qs = sample_calibration_configurations(robot, _board(), 12, rng)
    board = chessboard((9, 6), 0.03)
    lMt = centred(board, _board().oMc)
    camera = Intrinsics(960, 720, 800.0, 800.0, 480.0, 360.0)
    nominal = simulate_pixels(robot, lMt, board, camera, qs[:4], rng).with_intrinsics(camera)
    problem = Problem(model, nominal, "plate", observation="pixels")
    assert_jacobian_matches_central_differences(problem, rng.normal(0, 1e-3, problem.size))
    ident = analyse(consistent_problem(Problem(model, nominal, "plate", observation="pixels")))
    p_true = np.zeros(model.size)
    free = list(ident.free)
    p_true[free] = random_errors(model, rng, 1e-3, np.deg2rad(0.2))[free]
    true = simulate_pixels(model.apply(p_true), lMt, board, camera, qs, rng)
    fit = calibrate(
        Problem(model, true.with_intrinsics(camera), "plate", free, None, None, "pixels")
    )
    assert np.abs(fit.parameters - p_true).max() <= 1e-9


def test_the_scene_draws_the_board_in_the_hand(cli_run):
    """The viewer: the camera in the base (not in the link), the board animated with the hand at
    oMl(q) · lMt, no board fixed in the world."""
    from pinocal.report import viewer

    record = json.loads((cli_run / "out" / "calibration.json").read_text())
    scene = viewer.scene_from_calibration(record)
    robot, q = scene.arm, scene.calibration_qs[0]
    vis, recorder = viewer.recording_visualizer()
    viewer.build_scene(vis, scene)
    root = recorder.tree["meshcat"]
    assert "plate" not in root and "board" in root["arm"]["board"]
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    oMc = data.oMf[robot.camera_frame_id]
    assert np.allclose(viewer.tool_poses(robot, [q])[0], oMc.homogeneous, atol=1e-12)
    oMl = data.oMf[robot.model.getFrameId("arm_tool_link")]
    board = viewer.board_poses(robot, scene.plate, [q])
    assert board is not None
    lMt = pose_from_record(record["plate_pose"])
    assert np.allclose(board[0], (oMl * lMt).homogeneous, atol=1e-12)


def test_batched_frame_kinematics_of_two_chains_is_the_camera_in_the_link():
    from pinocal.plan.candidates import FrameKinematics

    robot = _robot(TALOS)
    qs = np.array([pin.randomConfiguration(robot.model) for _ in range(5)])
    data = robot.model.createData()
    expected = np.array([camera_pose(robot, data, q).homogeneous for q in qs])
    assert np.allclose(FrameKinematics(robot).poses(qs), expected, atol=1e-12)


@pytest.mark.slow
def test_plan_of_both_branches(tmp_path):
    """pinocal plan --target-frame: configurations of the arm and the head that see the board in
    the hand, free of self-collision, and better than random by the plan's own prediction."""
    from pinocal.plan.candidates import FrameKinematics, Setup, sees
    from pinocal.plan.planfile import read_plan
    from pinocal.plan.self_collision import SelfCollision

    plan = tmp_path / "plan.csv"
    args = ["plan", *ROBOT_ARGS, "--target-offset", TIAGO_BOARD, "--n-poses", "12"]
    assert main([*args, "--candidates", "150", "--seed", "1", "--out", str(plan), "--quiet"]) == 0
    record = json.loads((tmp_path / "plan.json").read_text())
    assert record["target_frame"] == "arm_tool_link"
    planned, random = (record[k]["predicted_pose_error"] for k in ("planned", "random"))
    assert planned["position_rms_mm"] < random["position_rms_mm"]
    robot = load_robot(
        "tiago", TIAGO[1], None, TIAGO[2], [float(v) for v in TIAGO_BOARD.split(",")]
    )
    qs = read_plan(plan, robot)
    setup = Setup("target-in-camera", pose_from_record(record["fixed_frame_pose"]))
    assert sees(FrameKinematics(robot).poses(qs), setup).all()
    checker = SelfCollision(robot, np.random.default_rng(0))
    assert all(checker.free(q) for q in qs)
