"""Simulated pixels like a camera: repetitions, noisy held-out data, whole boards in the image."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from pinocal.cli import main
from pinocal.exceptions import InvalidInput
from pinocal.fit.robust import _why
from pinocal.model.robot import camera_pose
from pinocal.simulation.camera import sample_calibration_configurations
from pinocal.simulation.pixels import (
    board_edge,
    board_in_image,
    centred,
    corner_angle,
    detectable_view,
    noisy_detections,
    simulate_pixels,
)
from pinocal.vision.intrinsics import Intrinsics
from pinocal.vision.pixelfile import measurements_csv, parse_pixels
from pinocal.vision.projection import project
from pinocal.vision.render import render_shots, texture
from pinocal.vision.targets import chessboard

pytest.importorskip("cv2")

CAMERA = Intrinsics(960, 720, 800.0, 800.0, 480.0, 360.0, "plumb_bob", (0.05, -0.1, 0, 0, 0))


@pytest.fixture(scope="module")
def board():
    return chessboard((9, 6), 0.03)


def _simulate(tmp_path, camera, name: str, *extra: str) -> int:
    return main(
        [
            "simulate",
            "--robot",
            "ur5",
            "--observation",
            "pixels",
            *camera,
            "--seed",
            "7",
            "--out",
            str(tmp_path / name),
            *extra,
        ]
    )


def _rows(path):
    """(pose, point) -> list of (u, v) of a pixels file, and each pose's joint values."""
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    out: dict[tuple[int, int], list[tuple[float, float]]] = {}
    joints: dict[int, tuple[str, ...]] = {}
    for line in lines[1:]:
        cells = dict(zip(header, line.split(","), strict=True))
        key = (int(cells["pose"]), int(cells["point"]))
        out.setdefault(key, []).append((float(cells["u"]), float(cells["v"])))
        joints[key[0]] = tuple(line.split(",")[1:7])
    return out, joints


def test_repetitions_are_independent_detections_sharing_the_pose(tmp_path, camera, capsys):
    args = ["--n-poses", "4", "--repetitions", "3", "--holdout", "2", "--sigma-px", "0.5"]
    assert _simulate(tmp_path, camera, "px.csv", *args) == 0
    assert "wrote 4 x 3 measurements" in capsys.readouterr().out
    for name, n in (("px.csv", 4), ("px.holdout.csv", 2)):
        rows, _ = _rows(tmp_path / name)
        assert {pose for pose, _ in rows} == set(range(n))
        assert all(len(uv) == 3 for uv in rows.values())  # 3 detections of every point
        assert all(len(set(uv)) == 3 for uv in rows.values())  # each with its own noise
    truth = json.loads((tmp_path / "px.truth.json").read_text())
    assert truth["repetitions"] == 3 and truth["sigma_px"] == 0.5


@pytest.fixture(scope="module")
def space_camera(scenario, board):
    """(true robot, oMt, target, camera, qs): the space arm seeing the whole board 3 times."""
    true_robot = scenario.error_model.apply(scenario.p_true)
    oMt = centred(board, scenario.plate.oMc)
    accept = detectable_view(board, CAMERA, oMt)
    rng = np.random.default_rng(5)
    qs = sample_calibration_configurations(true_robot, scenario.plate, 3, rng, accept=accept)
    return true_robot, oMt, board, CAMERA, qs


def test_repeated_rows_read_back_as_averaged_repetitions(scenario, space_camera, board):
    rng = np.random.default_rng(0)
    m = simulate_pixels(*space_camera, rng, 0.0)
    assert len(m.uv) == 3 * 54
    uvs = noisy_detections(m.uv, rng, 0.5, 4)
    assert uvs.shape == (4, *m.uv.shape)
    robot = scenario.error_model.robot
    back = parse_pixels(measurements_csv(m, robot, uvs), robot, board, CAMERA)
    assert (back.repetitions == 4).all()
    np.testing.assert_allclose(back.uv, uvs.mean(axis=0), atol=1e-9)
    averaged = simulate_pixels(*space_camera, np.random.default_rng(1), 0.5, None, 4)
    assert (averaged.repetitions == 4).all()
    assert 0.2 < np.std(averaged.uv - m.uv) < 0.3  # 0.5 / sqrt(4) per coordinate
    with pytest.raises(InvalidInput, match="repetitions must be at least 1"):
        noisy_detections(m.uv, rng, 0.5, 0)


@pytest.mark.slow
def test_held_out_file_has_the_asked_noise(tmp_path, camera):
    common = ["--n-poses", "3", "--repetitions", "1", "--holdout", "10"]
    assert _simulate(tmp_path, camera, "exact.csv", *common, "--sigma-px", "0") == 0
    assert _simulate(tmp_path, camera, "noisy.csv", *common, "--sigma-px", "0.5") == 0
    exact, q_exact = _rows(tmp_path / "exact.holdout.csv")
    noisy, q_noisy = _rows(tmp_path / "noisy.holdout.csv")
    assert q_exact == q_noisy and exact.keys() == noisy.keys()  # same configurations
    d = np.array([np.subtract(noisy[k][0], exact[k][0]) for k in exact])
    assert len(d) == 10 * 54
    assert 0.45 < np.sqrt(np.mean(d**2)) < 0.55  # 0.5 px per coordinate
    assert abs(d.mean()) < 0.05


def test_every_simulated_board_is_inside_the_image_with_the_margin(tmp_path, camera):
    assert _simulate(tmp_path, camera, "px.csv", "--n-poses", "30", "--repetitions", "1") == 0
    rows, _ = _rows(tmp_path / "px.csv")
    poses = {pose for pose, _ in rows}
    assert len(poses) == 30 and len(rows) == 30 * 54  # every corner of every board
    # the truth lets us put the whole board (white border included) in each true camera
    truth = json.loads((tmp_path / "px.truth.json").read_text())
    assert truth["views"] == {"margin_px": 20.0, "min_corner_angle_deg": 40.0}


@pytest.mark.slow
def test_sampled_views_keep_the_board_inside_with_the_margin(scenario, board):
    true_robot = scenario.error_model.apply(scenario.p_true)
    oMt = centred(board, scenario.plate.oMc)
    accept = detectable_view(board, CAMERA, oMt, margin_px=20.0, min_corner_angle_deg=40.0)
    rng = np.random.default_rng(2)
    qs = sample_calibration_configurations(true_robot, scenario.plate, 30, rng, accept=accept)
    free = sample_calibration_configurations(true_robot, scenario.plate, 30, rng)
    data = true_robot.model.createData()
    edge = board_edge(board)

    def extent(q):
        cMt = camera_pose(true_robot, data, q).actInv(oMt)
        uv = project(CAMERA, edge @ cMt.rotation.T + cMt.translation)
        return uv.min(axis=0), uv.max(axis=0), corner_angle(CAMERA, cMt, board.points, 0.03)

    for q in qs:
        lo, hi, angle = extent(q)
        assert (lo >= 19.5).all() and (hi <= np.array([960, 720]) - 20.5).all()
        assert angle >= 40.0
    outside = 0  # without the test, boards do leave the image: the test is not vacuous
    for q in free:
        lo, hi, _ = extent(q)
        outside += not ((lo >= 19.5).all() and (hi <= np.array([960, 720]) - 20.5).all())
    assert outside > 0


def test_board_edge_surrounds_the_points_with_the_white_border(board):
    edge = board_edge(board)
    lo, hi = board.points.min(axis=0), board.points.max(axis=0)
    assert (edge[:, :2].min(axis=0) <= lo[:2] - 0.06 + 1e-9).all()  # two squares: black + white
    assert (edge[:, :2].max(axis=0) >= hi[:2] + 0.06 - 1e-3).all()


def test_lens_fold_back_is_not_in_view():
    """A point beyond the field of view whose distorted image folds back into it is not seen."""
    lens = Intrinsics(960, 720, 800.0, 800.0, 480.0, 360.0, "plumb_bob", (0.0, -0.1, 0, 0, 0))
    point = np.zeros((1, 3))
    near = pin.SE3(np.eye(3), np.array([0.2, 0.0, 0.5]))
    assert board_in_image(lens, near, point, 20.0)
    far = pin.SE3(np.eye(3), np.array([0.81, 0.0, 0.5]))  # x / z = 1.62, past the lens' peak
    u, v = project(lens, far.translation[None])[0]
    assert 20 < u < 940 and 20 < v < 700  # folded back into the image...
    assert not board_in_image(lens, far, point, 20.0)  # ...but not in view


def test_view_test_options(tmp_path, camera, board):
    with pytest.raises(InvalidInput, match="margin_px must be >= 0"):
        detectable_view(board, CAMERA, pin.SE3.Identity(), -1.0)
    with pytest.raises(InvalidInput, match="image size"):
        detectable_view(board, Intrinsics(0, 0, 800.0, 800.0, 0.0, 0.0), pin.SE3.Identity())
    assert _simulate(tmp_path, camera, "px.csv", "--n-poses", "2", "--margin-px", "-3") == 2
    assert _simulate(tmp_path, camera, "all.csv", "--n-poses", "2", "--all-views") == 0
    assert json.loads((tmp_path / "all.truth.json").read_text())["views"] == "all"


def test_shots_of_a_still_camera_differ_by_sensor_noise_only(board):
    cMt = pin.SE3(pin.rpy.rpyToMatrix(np.pi, 0.0, 0.0), np.array([-0.12, 0.075, 0.6]))
    rng = np.random.default_rng(0)
    shots = render_shots(board, CAMERA, cMt, rng, 3, board=texture(board))
    assert len(shots) == 3 and all(s.shape == (720, 960) for s in shots)
    diff = shots[0].astype(float) - shots[1]
    assert 2.0 < diff.std() < 3.6  # two independent 2-grey-level noises: 2 sqrt(2)
    with pytest.raises(InvalidInput, match="shots must be at least 1"):
        render_shots(board, CAMERA, cMt, rng, 0)


def test_pixel_residual_reasons_are_in_px():
    assert _why(np.array([2.13, 0.0]), "px") == (
        "2.13 px from the model (a wrong detection or point id?)"
    )
    assert _why(np.array([2.13e-3, 0.0, 0.0]), "m").startswith("2.13 mm from the model")
