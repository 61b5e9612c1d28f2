"""The corrected URDF is the input's text with only the calibrated origins changed."""

import difflib

import numpy as np
import pinocchio as pin
import pytest

from pinocal.model.error_models import GenericErrorModel
from pinocal.model.robot import camera_pose, load_robot
from pinocal.model.urdf_writer import corrected_urdf, nearest_rpy
from pinocal.simulation.camera import random_configuration


def _corrected(name, tmp_path, offset=None, sigma=1e-3):
    nominal = load_robot(name, camera_offset=offset)
    model = GenericErrorModel(nominal)
    calibrated = model.apply(np.random.default_rng(0).normal(0, sigma, model.size))
    text, camera = corrected_urdf(nominal, calibrated)
    path = tmp_path / f"{name}_calibrated.urdf"
    path.write_bytes(text.encode())
    return nominal, calibrated, load_robot(path, camera), text


def _changed(before: str, after: str) -> list[str]:
    diff = difflib.unified_diff(before.splitlines(), after.splitlines(), lineterm="", n=0)
    return [line for line in diff if line[:1] in "+-" and line[:3] not in ("+++", "---")]


@pytest.mark.parametrize("offset", [None, [0.0, 0.05, 0.1, 0.1, 0.0, 0.2]])
def test_ur5_diff_shows_only_origins_and_added_frames(tmp_path, offset):
    nominal, calibrated, reloaded, text = _corrected("ur5", tmp_path, offset)
    changed = _changed(nominal.urdf.read_text(), text)
    added = [line for line in changed if "<origin" not in line]
    if offset is None:
        assert not added and len(changed) == 2 * 7  # 6 joints and the tool0 mount
    else:
        assert ["+" + line[1:].strip() for line in added] == [
            '+<link name="camera_calibrated"/>',
            '+<joint name="camera_calibrated_mount" type="fixed">',
            '+<parent link="tool0"/>',
            '+<child link="camera_calibrated"/>',
            "+</joint>",
        ]
    d1, d2, rng = (
        calibrated.model.createData(),
        reloaded.model.createData(),
        np.random.default_rng(1),
    )
    for _ in range(50):
        q = random_configuration(nominal, rng)
        error = pin.log6(camera_pose(calibrated, d1, q).actInv(camera_pose(reloaded, d2, q)))
        assert np.abs(error.vector).max() < 1e-9


@pytest.mark.parametrize("name", ["kinova", "so100", "panda"])
def test_other_urdfs_keep_their_text(tmp_path, name):
    """kinova: a commented-out origin and a gimbal-locked mount; so100: CRLF line ends."""
    nominal, calibrated, reloaded, text = _corrected(name, tmp_path)
    before = nominal.urdf.read_bytes().decode()
    assert ("\r\n" in before) == ("\r\n" in text)
    changed = _changed(before, text)
    assert all(
        "origin" in line or "calibrated" in line or "link" in line or "joint>" in line
        for line in changed
    )
    d1, d2 = calibrated.model.createData(), reloaded.model.createData()
    q = random_configuration(nominal, np.random.default_rng(2))
    error = pin.log6(camera_pose(calibrated, d1, q).actInv(camera_pose(reloaded, d2, q)))
    assert np.abs(error.vector).max() < 1e-9


def test_uncalibrated_origins_are_left_as_written(tmp_path):
    nominal = load_robot("ur5")
    text, _ = corrected_urdf(nominal, nominal)
    assert text == nominal.urdf.read_text()


@pytest.mark.parametrize("pitch", [np.pi / 2, -np.pi / 2, 0.3, 1.57])
def test_nearest_rpy(pitch):
    rng = np.random.default_rng(3)
    for _ in range(50):
        near = np.array([rng.uniform(-4, 4), pitch, rng.uniform(-4, 4)])
        R = pin.rpy.rpyToMatrix(*near)
        np.testing.assert_allclose(nearest_rpy(R, near), near, atol=1e-9)
        turned = R @ pin.exp3(rng.normal(0, 1e-3, 3))
        rpy = nearest_rpy(turned, near)
        assert np.linalg.norm(pin.log3(pin.rpy.rpyToMatrix(*rpy).T @ turned)) < 1e-12


def test_gimbal_lock_is_not_rewritten_far_away():
    """The issue's case: 0 pi/2 0 became -2.817 1.567 -2.817; the nearest triple is kept."""
    near = np.array([0.0, np.pi / 2, 0.0])
    R = pin.rpy.rpyToMatrix(*near) @ pin.exp3(np.array([0.0, -3.8e-3, 0.0]))
    np.testing.assert_allclose(nearest_rpy(R, near), [0.0, np.pi / 2 - 3.8e-3, 0.0], atol=1e-9)
