"""Odd but legal pixels inputs: small boards, points on one line, a board seen partly, far pixels.

A board cut by the image edge can leave one row of corners in view: OpenCV's SQPnP raised an
uncaught ``cv2.error`` on such a row (the rotation about the line is free), which stopped
``calibrate`` on a 5 x 4 or 7 x 4 chessboard.
"""

import json

import numpy as np
import pinocchio as pin
import pytest

from pinocal.cli import main
from pinocal.exceptions import InvalidInput, NotIdentifiable
from pinocal.model.robot import load_robot
from pinocal.vision.intrinsics import Intrinsics
from pinocal.vision.pixelfile import PixelMeasurements, parse_pixels
from pinocal.vision.targets import chessboard, points_target

cv2 = pytest.importorskip("cv2")
from pinocal.observations.pixels import pnp_poses, solve_pnp, spans_a_plane  # noqa: E402

CAMERA = Intrinsics(960, 720, 800.0, 800.0, 480.0, 360.0, "plumb_bob", (0.05, -0.1, 0, 0, 0))


def _seen(points, cMt):
    """The exact pixels of target points (P, 3) [m] with the board at cMt."""
    rvec = cv2.Rodrigues(cMt.rotation)[0]
    uv, _ = cv2.projectPoints(
        points.reshape(-1, 1, 3), rvec, cMt.translation, CAMERA.K, CAMERA.dist
    )
    return uv.reshape(-1, 2)


def _facing(centre):
    """The board 0.5 m in front of the camera, facing it and a little tilted."""
    R = pin.rpy.rpyToMatrix(np.pi + 0.2, 0.1, 0.3)
    return pin.SE3(R, np.array([0.02, -0.01, 0.5])) * pin.SE3(np.eye(3), -centre)


def test_a_row_of_corners_is_refused_by_pnp_not_raised():
    """One row of a 5 x 4 board: OpenCV itself raises; solve_pnp says it cannot solve."""
    board = chessboard((5, 4), 0.03)
    row = board.points[:5]  # corners 0..4, all on y = 0
    uv = _seen(row, _facing(row.mean(axis=0)))
    obj, img = row.reshape(-1, 1, 3), uv.reshape(-1, 1, 2)
    with pytest.raises(cv2.error):  # the cause: SQPnP's assertion on collinear points
        cv2.solvePnP(obj, img, CAMERA.K, CAMERA.dist, flags=cv2.SOLVEPNP_SQPNP)
    assert not spans_a_plane(row)
    assert solve_pnp(row, uv, CAMERA) is None


@pytest.mark.parametrize("size", [(5, 4), (7, 4), (2, 5)])
def test_two_rows_of_corners_give_the_pose(size):
    """A row and two corners of the next (a set just off one line) recover the pose."""
    board = chessboard(size, 0.03)
    cols = size[0]
    points = board.points[: cols + 2]
    cMt = _facing(points.mean(axis=0))
    assert spans_a_plane(points)
    found = solve_pnp(points, _seen(points, cMt), CAMERA)
    assert found is not None
    assert np.linalg.norm(pin.log6(found.actInv(cMt)).vector) < 1e-8


def test_a_line_target_is_not_identifiable_with_a_message():
    robot = load_robot("ur5")
    line = points_target({i: (0.03 * i, 0.0, 0.0) for i in range(5)})
    cMt = _facing(line.points.mean(axis=0))
    uv = _seen(line.points, cMt)
    m = PixelMeasurements(
        np.zeros((2, robot.model.nq)),
        np.repeat([0, 1], 5),
        np.tile(np.arange(5), 2),
        np.vstack([uv, uv]),
        np.ones(10, dtype=int),
        line,
        CAMERA,
        robot.joint_names,
    )
    with pytest.raises(NotIdentifiable, match="not all on one line"):
        pnp_poses(m)


def _pixels_text(robot, rows):
    header = ["pose", *robot.joint_names, "point", "u", "v"]
    zeros = ["0.0"] * len(robot.joint_names)
    return "\n".join([",".join(header)] + [",".join(["0", *zeros, *r]) for r in rows]) + "\n"


@pytest.mark.parametrize("u", ["5000", "-1e300", "1e300"])
def test_a_pixel_far_outside_the_image_is_refused(u):
    """A u of 1e300 px overflowed the record into a ValueError traceback; now the reader says."""
    robot = load_robot("ur5")
    text = _pixels_text(robot, [["0", "100.0", "200.0"], ["1", u, "200.0"]])
    with pytest.raises(InvalidInput, match=r"line 3: pixel .* within 100 px of the 960x720"):
        parse_pixels(text, robot, chessboard((5, 4), 0.03), CAMERA)


def test_a_pixel_just_outside_the_image_is_kept():
    """Noise can push a detection at the edge a little out of the image: still a detection."""
    robot = load_robot("ur5")
    text = _pixels_text(robot, [["0", "-3.0", "200.0"], ["1", "962.0", "721.0"]])
    m = parse_pixels(text, robot, chessboard((5, 4), 0.03), CAMERA)
    np.testing.assert_array_equal(m.uv, [[-3.0, 200.0], [962.0, 721.0]])


@pytest.fixture
def files(tmp_path):
    """A camera file, and a writer of chessboard target files in tmp."""
    camera = tmp_path / "cam.yaml"
    camera.write_text(
        "image_width: 960\nimage_height: 720\ncamera_name: cam\n"
        "camera_matrix: {rows: 3, cols: 3, data: [800.0, 0, 480.0, 0, 800.0, 360.0, 0, 0, 1]}\n"
        "distortion_model: plumb_bob\n"
        "distortion_coefficients: {rows: 1, cols: 5, data: [0.05, -0.1, 0.0, 0.0, 0.0]}\n"
    )

    def board(cols, rows):
        path = tmp_path / f"board_{cols}x{rows}.json"
        path.write_text(
            json.dumps({"type": "chessboard", "inner_corners": [cols, rows], "square": 0.03})
        )
        return ["--target", str(path), "--intrinsics", str(camera)]

    return board


@pytest.mark.parametrize(
    ("size", "views"),
    [
        pytest.param((5, 4), [], id="5x4"),
        pytest.param((7, 4), [], id="7x4"),
        pytest.param((5, 4), ["--all-views"], id="5x4-all-views", marks=pytest.mark.slow),
        pytest.param((2, 5), [], id="2x5", marks=pytest.mark.slow),
    ],
)
def test_small_boards_calibrate_noise_free(tmp_path, files, size, views):
    """simulate -> calibrate on small boards (seed 3 raised cv2.error on 5 x 4 and 7 x 4, in the
    identifiability check's partly seen boards; --all-views puts partly seen boards in the data)."""
    data = tmp_path / "px.csv"
    kind = ["--robot", "ur5", "--observation", "pixels", *files(*size)]
    simulate = ["simulate", *kind, "--sigma-px", "0", "--n-poses", "20", "--holdout", "5"]
    assert main([*simulate, *views, "--seed", "3", "--out", str(data), "-q"]) == 0
    out = tmp_path / "out"
    held = ["--validate", str(data.with_name("px.holdout.csv"))]
    calibrate = ["calibrate", *kind, "--data", str(data), *held, "--out", str(out)]
    assert main([*calibrate, "--no-report", "-q"]) == 0
    record = json.loads((out / "calibration.json").read_text())
    assert record["validation"]["calibrated"]["pixel_max_px"] < 1e-6
