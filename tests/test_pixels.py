"""The pixels observation kind: projection, intrinsics and target files, Jacobians, recovery."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_jacobian_matches_central_differences

from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.fit.identifiability import analyse
from pinocal.fit.problem import Problem
from pinocal.fit.solvers import calibrate
from pinocal.report.validation import view_errors
from pinocal.simulation.camera import sample_reference_configurations
from pinocal.simulation.pixels import centred, simulate_pixels
from pinocal.vision.intrinsics import Intrinsics, read_intrinsics, write_intrinsics
from pinocal.vision.pixelfile import measurements_csv, parse_pixels
from pinocal.vision.projection import project_with_jacobians
from pinocal.vision.targets import chessboard, read_target, target_from_dict, write_target

cv2 = pytest.importorskip("cv2")

CAMERAS = {
    "none": Intrinsics(1280, 960, 900.0, 905.0, 640.0, 480.0),
    "plumb_bob": Intrinsics(
        1280, 960, 900.0, 905.0, 641.0, 479.0, "plumb_bob", (-0.1, 0.05, 1e-3, -5e-4, 0.01)
    ),
    "rational_polynomial": Intrinsics(
        1280,
        960,
        900.0,
        905.0,
        641.0,
        479.0,
        "rational_polynomial",
        (0.2, -0.1, 1e-3, -5e-4, 0.02, 0.15, -0.05, 0.01),
    ),
}


@pytest.fixture(scope="module")
def board():
    return chessboard((9, 6), 0.025)


@pytest.fixture(scope="module")
def pixels(scenario, space_qs, board):
    """Noise-free detections of the true space arm at 12 configurations."""
    true_robot = scenario.error_model.apply(scenario.p_true)
    oMt = centred(board, scenario.plate.oMc)
    camera = CAMERAS["plumb_bob"]
    rng = np.random.default_rng(3)
    return simulate_pixels(true_robot, oMt, board, camera, space_qs[:12], rng)


@pytest.mark.parametrize("model", list(CAMERAS))
def test_projection_matches_opencv(model):
    camera = CAMERAS[model]
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.uniform(-0.3, 0.3, (20, 2)), rng.uniform(0.5, 1.5, 20)])
    uv, dX, dK = project_with_jacobians(camera, X)
    dist = camera.dist if camera.distortion else np.zeros(5)
    for r, point in enumerate(X):  # tvec = X moves the point as the point itself does
        ref, jac = cv2.projectPoints(np.zeros((1, 3)), np.zeros(3), point, camera.K, dist)
        np.testing.assert_allclose(uv[r], ref.ravel(), atol=1e-9)
        np.testing.assert_allclose(dX[r], jac[:, 3:6], rtol=1e-7, atol=1e-6)
        n = len(camera.distortion)
        cv_intrinsics = np.hstack([jac[:, 6:8], jac[:, 8:10], jac[:, 10 : 10 + n]])
        np.testing.assert_allclose(dK[r], cv_intrinsics, rtol=1e-7, atol=1e-6)


def test_intrinsics_files(tmp_path):
    camera = CAMERAS["rational_polynomial"]
    write_intrinsics(tmp_path / "ros.yaml", camera)
    assert read_intrinsics(tmp_path / "ros.yaml") == camera
    fs = cv2.FileStorage(str(tmp_path / "cv.yaml"), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 1280)
    fs.write("image_height", 960)
    fs.write("camera_matrix", CAMERAS["plumb_bob"].K)
    fs.write("distortion_coefficients", CAMERAS["plumb_bob"].dist.reshape(1, -1))
    fs.release()
    assert read_intrinsics(tmp_path / "cv.yaml") == CAMERAS["plumb_bob"]
    (tmp_path / "bad.yaml").write_text(
        "camera_matrix: {data: [1, 0, 0, 0, 1, 0, 0, 0, 1]}\ndistortion_model: fisheye\n"
    )
    with pytest.raises(InvalidName, match="valid distortion models: none, plumb_bob"):
        read_intrinsics(tmp_path / "bad.yaml")
    with pytest.raises(InvalidInput, match="plumb_bob model has 5 coefficients"):
        Intrinsics(640, 480, 500, 500, 320, 240, "plumb_bob", (0.1, 0.2))


def test_target_files(tmp_path, board):
    write_target(tmp_path / "board.json", board)
    again = read_target(tmp_path / "board.json")
    assert again.ids == board.ids and np.array_equal(again.points, board.points)
    assert board.points[10].tolist() == [0.025, 0.025, 0.0]  # id r cols + c at (c s, r s)
    plate = target_from_dict({"type": "points", "points": {"3": [0.1, 0.1, 0], "7": [0, 0, 0]}})
    assert plate.ids == (3, 7)
    with pytest.raises(InvalidName, match="valid target types: points, chessboard, charuco"):
        target_from_dict({"type": "april"})
    with pytest.raises(InvalidInput, match="one odd and one even"):
        chessboard((8, 6), 0.02)
    with pytest.raises(InvalidName, match="valid ArUco dictionarys: .*DICT_5X5_100"):
        target_from_dict(
            {"type": "charuco", "squares": [5, 4], "square": 0.04, "marker": 0.03,
             "dictionary": "DICT_9X9_1"}
        )  # fmt: skip


def test_pixel_file_round_trip(scenario, pixels, board):
    robot = scenario.error_model.robot
    text = measurements_csv(pixels, robot)
    assert text.splitlines()[0] == ",".join(["pose", *robot.joint_names, "point", "u", "v"])
    again = parse_pixels(text, robot, board, pixels.intrinsics)
    np.testing.assert_allclose(again.qs, pixels.qs, atol=1e-12)
    np.testing.assert_array_equal(again.point, pixels.point)
    np.testing.assert_allclose(again.uv, pixels.uv, atol=1e-12)
    with pytest.raises(InvalidName, match="unknown target point id '99'"):
        parse_pixels(text.replace(",53,", ",99,", 1), robot, board, pixels.intrinsics)


@pytest.mark.parametrize("estimate", [False, True])
def test_pixel_jacobian(scenario, pixels, estimate):
    data = pixels.subset(range(6)).with_intrinsics(pixels.intrinsics, estimate)
    problem = Problem(scenario.error_model, data, "plate", observation="pixels")
    assert problem.size == 24 + 6 + (9 if estimate else 0)
    rng = np.random.default_rng(1)
    x = rng.normal(0, 1e-3, problem.size)
    assert_jacobian_matches_central_differences(problem, x)


@pytest.mark.parametrize("estimate", [False, True])
def test_noise_free_pixels_recover_the_camera_poses(scenario, pixels, estimate):
    """Identify from exact pixels (intrinsics 2% off when estimated), validate on 100 poses."""
    nominal = pixels.intrinsics.scaled(1.02) if estimate else pixels.intrinsics
    problem = Problem(
        scenario.error_model, pixels.with_intrinsics(nominal, estimate), "plate",
        observation="pixels",
    )  # fmt: skip
    ident = analyse(problem)
    assert set(ident.dropped) == {"theta1", "d1"}  # the base gauge, absorbed by the target pose
    result = calibrate(problem.with_free(ident.free), "lm")
    assert result.success
    rng = np.random.default_rng(5)
    qs = sample_reference_configurations(scenario.error_model.robot, 100, rng)
    errors = view_errors(scenario.error_model, scenario.p_true, result.parameters, qs, ident.free)
    for view in ("aligned", "relative"):
        position, orientation = errors[view]
        assert position.max() < 1e-9 and orientation.max() < 1e-9  # 1e-6 mm, 1e-6 mrad
    if estimate:
        fitted = problem.with_free(ident.free).nuisance(result.x).intrinsics
        np.testing.assert_allclose(fitted.vector(), pixels.intrinsics.vector(), atol=1e-6)
