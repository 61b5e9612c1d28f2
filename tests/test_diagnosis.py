"""The failure diagnosis tests the two commonest causes on the data and says which explains them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pinocal
from pinocal.model.robot import load_robot
from pinocal.simulation.camera import NoiseModel
from pinocal.workflows.diagnosis import diagnosis_text, same_joint_robots, try_hypotheses


@pytest.fixture(scope="module")
def ur5_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("diagnosis")
    return pinocal.simulate_files(
        folder / "ur5.csv", robot="ur5", n_poses=15, repetitions=2, seed=4
    ).data


def _wxyz(path: Path) -> Path:
    """The file with each quaternion written w, x, y, z in the columns qx, qy, qz, qw."""
    head, *rows = path.read_text().splitlines()
    names = head.split(",")
    at = [names.index(c) for c in ("qx", "qy", "qz", "qw")]
    out = [head]
    for row in rows:
        cells = row.split(",")
        x, y, z, w = (cells[k] for k in at)
        for k, value in zip(at, (w, x, y, z), strict=True):
            cells[k] = value
        out.append(",".join(cells))
    wrong = path.with_name("wxyz.csv")
    wrong.write_text("\n".join(out) + "\n")
    return wrong


def test_the_robots_of_the_same_joint_names_are_one_per_geometry():
    names = same_joint_robots(load_robot("ur10"))
    assert "ur5" in names and "ur3" not in names  # example-robot-data's ur3 is ur5's URDF
    assert "ur10_limited" not in names and "ur10" not in names


def test_ur5_data_with_ur10_is_explained_by_ur5(ur5_data: Path):
    reference, tested = try_hypotheses(
        ur5_data, load_robot("ur10"), "target-in-camera", NoiseModel()
    )
    by_cause = {h.cause: h for h in tested}
    ur5 = by_cause["a robot of the same joint names but other lengths: ur5"]
    assert ur5.explains and ur5.residual_scale < reference / 5
    assert not any(h.explains for h in tested if h is not ur5)
    text = diagnosis_text(reference, tested, load_robot("ur10"))
    assert "explains the data: calibrate with --robot ur5" in text


def test_quaternions_in_wxyz_order_are_found(ur5_data: Path):
    reference, tested = try_hypotheses(
        _wxyz(ur5_data), load_robot("ur5"), "target-in-camera", NoiseModel()
    )
    (explained,) = [h for h in tested if h.explains]
    assert explained.cause.startswith("quaternions written in w, x, y, z order")
    assert explained.residual_scale < min(reference / 5, 10)
    # and the right file, tested the same way, is not blamed on the order
    reference, tested = try_hypotheses(
        ur5_data, load_robot("ur5"), "target-in-camera", NoiseModel()
    )
    assert reference == pytest.approx(explained.residual_scale, rel=1e-6)
    assert not any(h.explains for h in tested)


def test_the_failure_message_names_what_explains_the_data(ur5_data: Path):
    result = pinocal.calibrate_files(ur5_data, robot="ur10", error_model="offsets", report=False)
    assert not result.ok and result.exit_code == 1
    assert "Tested on the data" in result.message
    assert "ur5: " in result.message and "calibrate with --robot ur5" in result.message
    assert np.isfinite(result.record["goodness_of_fit"]["residual_scale"])
