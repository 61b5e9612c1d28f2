"""simulate -> calibrate -> corrected URDF, end to end through the CLI."""

import hashlib
import json

import numpy as np
import pinocchio as pin
import pytest

from pinocal.cli import main
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.robot import camera_pose, load_robot
from pinocal.report.validation import base_aligned_errors


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize(("robot", "formulation"), [("ur5", "plate"), ("panda", "adjacent")])
def test_noise_free_corrected_urdf_matches_truth(tmp_path, robot, formulation):
    data = tmp_path / "data.csv"
    assert (
        main(
            [
                "simulate",
                "--robot",
                robot,
                "--n-poses",
                "30",
                "--repetitions",
                "1",
                "--noise-mm",
                "0",
                "--noise-deg",
                "0",
                "--seed",
                "2",
                "--out",
                str(data),
            ]
        )
        == 0
    )
    truth = json.loads((tmp_path / "data.truth.json").read_text())
    before = _digest(data)
    out = tmp_path / "out"
    assert (
        main(
            [
                "calibrate",
                "--robot",
                robot,
                "--data",
                str(data),
                "--formulation",
                formulation,
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    assert _digest(data) == before
    record = json.loads((out / "calibration.json").read_text())
    assert record["success"] and len(record["identified"]) + len(record["dropped"]) == len(
        record["parameters"]
    )
    corrected = load_robot(out / f"{robot}_calibrated.urdf", record["corrected_camera_frame"])
    nominal = load_robot(robot)
    model = GenericErrorModel(nominal)
    true_robot = model.apply(model.vector(truth["true_parameters"]))
    rng = np.random.default_rng(11)  # 100 configurations never used in the fit
    qs = [
        rng.uniform(nominal.model.lowerPositionLimit, nominal.model.upperPositionLimit)
        for _ in range(100)
    ]
    d_true, d_cal = true_robot.model.createData(), corrected.model.createData()
    true = [camera_pose(true_robot, d_true, q) for q in qs]
    cal = [camera_pose(corrected, d_cal, q) for q in qs]
    position, orientation, _ = base_aligned_errors(true, cal)
    assert position.max() * 1e3 < 1e-6 and orientation.max() < 1e-9


def test_corrected_urdf_reproduces_calibrated_model(tmp_path):
    from pinocal.model.urdf_writer import corrected_urdf

    nominal = load_robot("ur5", camera_offset=[0.0, 0.05, 0.1, 0.1, 0.0, 0.2])
    model = GenericErrorModel(nominal)
    calibrated = model.apply(np.random.default_rng(0).normal(0, 1e-2, model.size))
    text, camera = corrected_urdf(nominal, calibrated)
    assert "package://" in text
    path = tmp_path / "c.urdf"
    path.write_text(text)
    reloaded = load_robot(path, camera)
    d1, d2 = calibrated.model.createData(), reloaded.model.createData()
    for _ in range(50):
        q = pin.randomConfiguration(nominal.model)
        err = pin.log6(camera_pose(calibrated, d1, q).actInv(camera_pose(reloaded, d2, q))).vector
        assert np.abs(err).max() < 1e-9


def test_calibrate_with_holdout_and_noise(tmp_path, capsys):
    data = tmp_path / "d.csv"
    assert (
        main(
            [
                "simulate",
                "--robot",
                "space_arm",
                "--error-model",
                "dh",
                "--n-poses",
                "30",
                "--repetitions",
                "5",
                "--holdout",
                "20",
                "--out",
                str(data),
            ]
        )
        == 0
    )
    out = tmp_path / "out"
    code = main(
        [
            "calibrate",
            "--robot",
            "space_arm",
            "--error-model",
            "dh",
            "--data",
            str(data),
            "--validate",
            str(tmp_path / "d.holdout.csv"),
            "--truth",
            str(tmp_path / "d.truth.json"),
            "--out",
            str(out),
        ]
    )
    assert code == 0
    record = json.loads((out / "calibration.json").read_text())
    assert set(record["dropped"]) == {"theta1", "d1"}
    assert all(v > 0 for v in record["standard_errors"].values() if v)
    held = record["validation"]
    assert held["calibrated"]["position_rms_mm"] < held["nominal"]["position_rms_mm"] / 3
    assert 0.7 < record["fit"]["residual_scale"] < 1.3
    predicted = record["predicted_error"]["workspace"]
    assert 0.01 < predicted["position_rms_mm"] < 5 and predicted["n_configurations"] == 100
    assert "held-out relative pose RMS" in capsys.readouterr().out


def test_outputs_get_the_usual_file_mode(tmp_path):
    from pinocal.io import staged_output_dir, write_text_atomic

    reference = tmp_path / "plain.txt"
    reference.write_text("x")
    with staged_output_dir(tmp_path / "out") as staging:
        write_text_atomic(staging / "a.txt", "x")
    assert (tmp_path / "out" / "a.txt").stat().st_mode == reference.stat().st_mode
    plain_dir = tmp_path / "plain"
    plain_dir.mkdir()
    assert (tmp_path / "out").stat().st_mode == plain_dir.stat().st_mode


def test_force_replaces_the_old_folder_as_a_whole(tmp_path):
    """A stale file of an earlier run (a scene.html the new one lacks) goes with --force."""
    from pinocal.exceptions import InvalidInput
    from pinocal.io import check_output_dir, staged_output_dir, write_text_atomic

    out = tmp_path / "out"
    out.mkdir()
    (out / "scene.html").write_text("old")
    (out / "calibration.json").write_text("old")
    with pytest.raises(InvalidInput, match="not empty; use --force"):
        check_output_dir(out)
    with staged_output_dir(out, force=True) as staging:
        write_text_atomic(staging / "calibration.json", "new")
    assert sorted(p.name for p in out.iterdir()) == ["calibration.json"]
    assert (out / "calibration.json").read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no staging or old folder left
    (out / "data.csv").write_text("pose")  # an input in the folder stays, with the new outputs
    with staged_output_dir(out, True, [out / "data.csv", None]) as staging:
        write_text_atomic(staging / "report.html", "new")
    assert sorted(p.name for p in out.iterdir()) == ["data.csv", "report.html"]
    with pytest.raises(InvalidInput, match="data.csv: an input the run would overwrite"):
        with staged_output_dir(out, True, [out / "data.csv"]) as staging:
            write_text_atomic(staging / "data.csv", "new")
    assert (out / "data.csv").read_text() == "pose"
    assert [p.name for p in tmp_path.iterdir()] == ["out"]
