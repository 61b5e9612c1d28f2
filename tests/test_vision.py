"""Images: render a target, detect it (folder and ROS bag, through ``pinocal detect``)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pinocchio as pin
import pytest

from pinocal.cli import main
from pinocal.vision.intrinsics import Intrinsics, write_intrinsics
from pinocal.vision.projection import project
from pinocal.vision.targets import charuco, chessboard, circles, write_target

cv2 = pytest.importorskip("cv2")
from pinocal.vision.bags import read_bag, still_stretches, write_bag  # noqa: E402
from pinocal.vision.detect import detect  # noqa: E402
from pinocal.vision.render import render, texture  # noqa: E402

CAMERA = Intrinsics(
    640, 480, 600.0, 602.0, 321.0, 239.0, "plumb_bob", (-0.1, 0.05, 1e-3, -5e-4, 0.01)
)
TARGETS = {
    "chessboard": chessboard((9, 6), 0.025),
    "charuco": charuco((7, 5), 0.035, 0.026, "DICT_5X5_100"),
    "circles": circles((7, 5), 0.03, 0.015, False),
}


def _poses(target, rng, n, spin=True):
    """n target poses in the camera, the board facing it 0.4-0.6 m away, turned in its plane."""
    centre = 0.5 * (target.points.min(axis=0) + target.points.max(axis=0))
    out = []
    for _ in range(n):
        yaw = rng.uniform(-np.pi, np.pi) if spin else rng.normal(0, 0.2)
        R = pin.rpy.rpyToMatrix(np.pi + rng.normal(0, 0.3), rng.normal(0, 0.3), yaw)
        t = np.array([rng.normal(0, 0.03), rng.normal(0, 0.03), rng.uniform(0.4, 0.6)])
        out.append(pin.SE3(R, t) * pin.SE3(np.eye(3), -centre))
    return out


def _truth(target, cMt, ids):
    X = target.points[target.index(ids)] @ cMt.rotation.T + cMt.translation
    return project(CAMERA, X)


@pytest.mark.parametrize("name", list(TARGETS))
def test_render_then_detect(name):
    """Detected points (ids included) match the true projections to a fraction of a pixel."""
    target, rng = TARGETS[name], np.random.default_rng(0)
    board = texture(target)
    errors = []
    for cMt in _poses(target, rng, 2, spin=name != "circles"):  # a symmetric grid can't spin
        detection = detect(render(target, CAMERA, cMt, rng, board=board), target)
        assert detection.ok, detection.message
        assert len(detection.ids) >= (24 if name == "charuco" else len(target))
        errors.append(np.linalg.norm(detection.uv - _truth(target, cMt, detection.ids), axis=1))
    errors = np.concatenate(errors)
    assert np.median(errors) < 0.15 and errors.max() < 0.4


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """A folder of 4 rendered chessboard images (one blank), its joints file and a target file."""
    folder = tmp_path_factory.mktemp("session")
    target, rng = TARGETS["chessboard"], np.random.default_rng(1)
    board = texture(target)
    images = [render(target, CAMERA, cMt, rng, board=board) for cMt in _poses(target, rng, 3)]
    images.insert(2, np.full((480, 640), 128, np.uint8))  # the board out of view
    joints = rng.uniform(-1, 1, (4, 3))
    (folder / "images").mkdir()
    for k, image in enumerate(images):
        cv2.imwrite(str(folder / "images" / f"{k:03d}.png"), image)
    with open(folder / "joints.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["image", "j1", "j2", "j3"])
        for k, q in enumerate(joints):
            writer.writerow([f"{k:03d}.png", *(repr(float(v)) for v in q)])
    write_target(folder / "target.json", target)
    write_intrinsics(folder / "camera.yaml", CAMERA)
    return folder, images, joints


def _rows(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_detect_folder(session, tmp_path):
    folder, _, joints = session
    out = tmp_path / "det.csv"
    args = ["detect", "--images", str(folder / "images"), "--joints", str(folder / "joints.csv")]
    args += ["--target", str(folder / "target.json"), "--intrinsics", str(folder / "camera.yaml")]
    assert main([*args, "--out", str(out), "-q"]) == 0
    header, rows = _rows(out)
    assert header == ["pose", "j1", "j2", "j3", "point", "u", "v"]
    assert sorted(set(rows[:, 0].astype(int))) == [0, 1, 3] and len(rows) == 3 * 54
    np.testing.assert_array_equal(rows[rows[:, 0] == 3, 1:4][0], joints[3])
    report = json.loads((tmp_path / "det_report.json").read_text())
    assert report["failed"] == ["002.png"] and report["detected"] == 3
    sheet = cv2.imread(str(tmp_path / "det_sheet.png"))
    assert sheet.shape == (240, 4 * 320, 3)


@pytest.mark.parametrize("ros1", [False, True])
def test_bag_gives_the_folder_detections(session, tmp_path, ros1):
    """Joint states moving between still stretches, an image in each: the folder's detections."""
    folder, images, joints = session
    names = ("j1", "j2", "j3")
    stamps, q, image_stamps = [], [], []
    t = 10**9
    for k, target_q in enumerate(joints):  # 1 s still, then 0.3 s moving to the next stretch
        for _ in range(11):
            stamps.append(t)
            q.append(target_q)
            t += 10**8
        image_stamps.append(stamps[-6])
        if k + 1 < len(joints):
            for s in np.linspace(0.1, 0.9, 3):
                stamps.append(t)
                q.append((1 - s) * target_q + s * joints[k + 1])
                t += 10**8
    bag = tmp_path / ("session.bag" if ros1 else "session")
    write_bag(bag, names, stamps, np.array(q), image_stamps, images, CAMERA, ros1=ros1)
    assert len(still_stretches(np.array(stamps), np.array(q))) == 4
    assert read_bag(bag).intrinsics == CAMERA
    out = tmp_path / "bag.csv"
    target = str(folder / "target.json")
    assert main(["detect", "--bag", str(bag), "--target", target, "--out", str(out), "-q"]) == 0
    reference = tmp_path / "folder.csv"
    args = ["detect", "--images", str(folder / "images"), "--joints", str(folder / "joints.csv")]
    assert main([*args, "--target", target, "--out", str(reference), "-q"]) == 0
    assert _rows(out)[0] == _rows(reference)[0]
    np.testing.assert_allclose(_rows(out)[1], _rows(reference)[1], rtol=0, atol=1e-12)
    assert (tmp_path / "bag_camera_info.yaml").exists()
