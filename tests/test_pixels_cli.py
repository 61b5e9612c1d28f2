"""``--observation pixels`` through the CLI: simulate detections (and images), detect, calibrate."""

import json

import pytest

from pinocal.cli import main


@pytest.mark.slow
def test_noise_free_pixels_calibrate_to_zero_held_out_reprojection(tmp_path, camera):
    data = tmp_path / "px.csv"
    kind = ["--robot", "ur5", "--observation", "pixels", *camera]
    assert (
        main(
            [
                "simulate",
                *kind,
                "--sigma-px",
                "0",
                "--n-poses",
                "20",
                "--holdout",
                "10",
                "--repetitions",
                "1",
                "--seed",
                "4",
                "--out",
                str(data),
            ]
        )
        == 0
    )
    out = tmp_path / "out"
    assert (
        main(
            [
                "calibrate",
                *kind,
                "--data",
                str(data),
                "--validate",
                str(data.with_name("px.holdout.csv")),
                "--out",
                str(out),
                "--no-report",
                "--estimate-intrinsics",
                "-q",
            ]
        )
        == 0
    )
    record = json.loads((out / "calibration.json").read_text())
    assert record["observation"] == "pixels"
    held = record["validation"]["calibrated"]
    assert held["pixel_max_px"] < 1e-6 and held["target_max_mm"] < 1e-6
    assert (out / "camera_info.yaml").is_file() and (out / "ur5_calibrated.urdf").is_file()


def test_pixels_need_a_target_and_intrinsics(tmp_path, capsys):
    code = main(
        ["simulate", "--robot", "ur5", "--observation", "pixels", "--out", str(tmp_path / "px.csv")]
    )
    assert code == 2
    assert "needs --target and --intrinsics" in capsys.readouterr().err


def test_quiet_simulate_of_images_prints_nothing(tmp_path, camera, capsys):
    images = tmp_path / "images"
    argv = ["simulate", "--robot", "ur5", "--observation", "pixels", *camera, "--n-poses", "4"]
    argv += ["--seed", "6", "--images", str(images), "--out", str(tmp_path / "px.csv"), "-q"]
    assert main(argv) == 0
    assert capsys.readouterr().out == ""
    assert (images / "joints.csv").is_file()


@pytest.mark.slow
def test_rendered_images_detected_and_calibrated(tmp_path, camera, capsys):
    """simulate --images -> detect -> calibrate: the image chain end to end, every image found."""
    data, images = tmp_path / "px.csv", tmp_path / "images"
    kind = ["--robot", "ur5", "--observation", "pixels", *camera]
    assert (
        main(
            [
                "simulate",
                *kind,
                "--sigma-px",
                "0",
                "--n-poses",
                "8",
                "--repetitions",
                "2",
                "--seed",
                "6",
                "--images",
                str(images),
                "--out",
                str(data),
            ]
        )
        == 0
    )
    detected = tmp_path / "det.csv"
    assert (
        main(
            [
                "detect",
                "--images",
                str(images),
                "--joints",
                str(images / "joints.csv"),
                *camera,
                "--out",
                str(detected),
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "rendered 8 x 2 images (16 files)" in printed and "wrote 8 x 2 measurements" in printed
    assert "detected the target in 16 of 16 images" in printed  # whole boards only
    rows = detected.read_text().splitlines()[1:]
    assert len(rows) == 8 * 2 * 54  # two shots of each configuration, rows sharing its pose id
    out = tmp_path / "out"
    assert (
        main(
            [
                "calibrate",
                *kind,
                "--data",
                str(detected),
                "--sigma-px",
                "0.3",
                "--out",
                str(out),
                "--no-report",
                "-q",
            ]
        )
        == 0
    )
    record = json.loads((out / "calibration.json").read_text())
    assert record["fit"]["residuals"]["calibrated"]["pixel_rms_px"] < 0.5
    assert record["goodness_of_fit"]["assumed_noise"] == {"sigma_px": 0.3}  # px, not mm
