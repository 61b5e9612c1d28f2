"""``pinocal detect``'s odd inputs: ``--out`` in a missing folder (made, as simulate's and
calibrate's --out; an existing file replaced only with --force), a target OpenCV cannot find
(refused up front), missing, unreadable or wrongly sized images."""

import csv
import json
import shutil

import numpy as np
import pinocchio as pin
import pytest

from pinocal.cli import main
from pinocal.vision.intrinsics import Intrinsics, write_intrinsics
from pinocal.vision.targets import chessboard, write_target

cv2 = pytest.importorskip("cv2")
from pinocal.vision.render import render, texture  # noqa: E402

CAMERA = Intrinsics(640, 480, 600.0, 602.0, 321.0, 239.0, "plumb_bob", (-0.1, 0.05, 0, 0, 0))
BOARD = chessboard((5, 4), 0.03)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """Two rendered images of a 5 x 4 chessboard, their joints file, target and camera files."""
    folder = tmp_path_factory.mktemp("detect")
    rng = np.random.default_rng(2)
    board = texture(BOARD)
    centre = BOARD.points.mean(axis=0)
    (folder / "images").mkdir()
    with open(folder / "joints.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["image", "j1", "j2"])
        for k, yaw in enumerate((0.2, -0.3)):
            R = pin.rpy.rpyToMatrix(np.pi + 0.1, -0.1, yaw)
            cMt = pin.SE3(R, np.array([0.0, 0.0, 0.4])) * pin.SE3(np.eye(3), -centre)
            cv2.imwrite(
                str(folder / "images" / f"{k}.png"), render(BOARD, CAMERA, cMt, rng, board=board)
            )
            writer.writerow([f"{k}.png", 0.1 * k, -0.1 * k])
    write_target(folder / "target.json", BOARD)
    write_intrinsics(folder / "camera.yaml", CAMERA)
    return folder


def _detect(folder, out, *extra, target="target.json"):
    args = ["detect", "--images", str(folder / "images"), "--joints", str(folder / "joints.csv")]
    args += ["--target", str(folder / target), "--intrinsics", str(folder / "camera.yaml")]
    return main([*args, "--out", str(out), "-q", *extra])


def test_missing_folders_of_out_are_made(folder, tmp_path):
    out = tmp_path / "not" / "yet" / "px.csv"
    assert _detect(folder, out) == 0
    names = sorted(p.name for p in out.parent.iterdir())
    assert names == ["px.csv", "px_report.json", "px_sheet.png"]  # no temporary file left
    assert json.loads((out.parent / "px_report.json").read_text())["detected"] == 2
    assert cv2.imread(str(out.parent / "px_sheet.png")) is not None
    rows = list(csv.reader(out.read_text().splitlines()))
    assert len(rows) == 1 + 2 * len(BOARD)


def test_existing_out_is_replaced_only_with_force(folder, tmp_path, capsys):
    out = tmp_path / "px.csv"
    out.write_text("kept\n")
    assert _detect(folder, out) == 2
    assert "exists; use --force to overwrite" in capsys.readouterr().err
    assert out.read_text() == "kept\n"
    assert _detect(folder, out, "--force") == 0
    assert out.read_text().startswith("pose,j1,j2,point,u,v")


def test_a_chessboard_of_2_corners_one_way_is_refused_before_the_images(folder, tmp_path, capsys):
    """OpenCV's detector raised cv2.error on a 2 x 5 board; calibrate from other detections can
    still use one, so the target file is valid and detect alone refuses it."""
    write_target(folder / "narrow.json", chessboard((2, 5), 0.03))
    out = tmp_path / "new" / "px.csv"
    assert _detect(folder, out, target="narrow.json") == 2
    err = capsys.readouterr().err
    assert "cannot detect a 2x5 chessboard" in err and "at least 3 inner corners each way" in err
    assert not out.parent.exists()


def _copy(folder, tmp_path):
    shutil.copytree(folder, tmp_path / "copy")
    return tmp_path / "copy"


def test_a_missing_first_image_is_listed_not_mistaken_for_a_size(folder, tmp_path, capsys):
    """The blank placeholder of a missing first image was size-checked: "images are 64x48 px"."""
    copy = _copy(folder, tmp_path)
    (copy / "images" / "0.png").unlink()
    out = tmp_path / "px.csv"
    assert _detect(copy, out) == 0
    report = json.loads((tmp_path / "px_report.json").read_text())
    assert report["failed"] == ["0.png"] and report["detected"] == 1
    assert report["per_image"][0]["message"] == "no such image file"


def test_an_image_of_another_size_is_refused_by_name(folder, tmp_path, capsys):
    copy = _copy(folder, tmp_path)
    cv2.imwrite(str(copy / "images" / "1.png"), np.zeros((240, 320), np.uint8))
    assert _detect(copy, tmp_path / "px.csv") == 2
    assert "1.png: the image is 320x240 px but the intrinsics are for 640x480" in (
        capsys.readouterr().err
    )


def test_a_missing_image_folder_is_refused(folder, tmp_path, capsys):
    args = ["detect", "--images", str(tmp_path / "nowhere"), "--joints", str(folder / "joints.csv")]
    args += ["--target", str(folder / "target.json"), "--out", str(tmp_path / "px.csv")]
    assert main(args) == 2
    assert "nowhere: no such folder of images" in capsys.readouterr().err
