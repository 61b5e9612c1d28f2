"""pinocal check (issue 29): the verdict on undrifted and drifted data, the log, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pinocal.cli import main
from pinocal.io import pose_from_record
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.robot import load_robot
from pinocal.observations.datafile import write_measurements
from pinocal.simulation.camera import NoiseModel, Plate
from pinocal.workflows.pipeline import simulate_dataset

NOISE = NoiseModel(0.8e-3, float(np.deg2rad(0.1)))


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """A ur5 calibration folder (30 poses, 10 repetitions, the paper's camera) and its truth."""
    from pinocal import calibrate_files, simulate_files

    tmp = tmp_path_factory.mktemp("check")
    files = simulate_files(tmp / "data.csv", robot="ur5", n_poses=30, repetitions=10, seed=3)
    calibrate_files(
        files.data,
        robot="ur5",
        error_model="generic",
        noise_mm=0.8,
        noise_deg=0.1,
        out=tmp / "cal",
        report=False,
    )
    return tmp / "cal", json.loads(files.truth.read_text())


def _check_data(truth: dict, path: Path, seed: int, drift: dict[str, float]) -> Path:
    """8 poses of the true ur5 with ``drift`` added to its generic errors, written to path."""
    model = GenericErrorModel(load_robot("ur5"))
    p = model.vector(truth["true_parameters"]) + model.vector(drift)
    plate = Plate(pose_from_record(truth["fixed_frame_pose"]))
    data = simulate_dataset(model, p, plate, 8, 10, NOISE, np.random.default_rng(seed))
    return write_measurements(path, data.qs, data.raw, model.robot)


def test_undrifted_data_are_still_valid_and_the_log_grows(calibrated, tmp_path):
    folder, truth = calibrated
    data = _check_data(truth, tmp_path / "today.csv", 11, {})
    before = (
        len((folder / "checks.jsonl").read_text().splitlines())
        if (folder / "checks.jsonl").exists()
        else 0
    )
    assert main(["check", str(folder), "--data", str(data), "-q"]) == 0
    lines = (folder / "checks.jsonl").read_text().splitlines()
    assert len(lines) == before + 1
    entry = json.loads(lines[-1])
    assert entry["verdict"] == "still valid" and entry["n_poses"] == 8
    assert entry["position_rms_mm"] < 3 * entry["band_position_rms_mm"]
    assert "<svg" in (folder / "checks.html").read_text()


def test_a_bumped_mount_is_drifted_and_named(calibrated, tmp_path, capsys):
    folder, truth = calibrated
    frame = json.loads((folder / "calibration.json").read_text())["robot"]["camera_frame"]
    bump = {f"{frame}_mount.tx": 1e-3, f"{frame}_mount.ry": float(np.deg2rad(0.2))}
    data = _check_data(truth, tmp_path / "bumped.csv", 12, bump)
    out = tmp_path / "result.json"
    code = main(["check", str(folder), "--data", str(data), "--no-log", "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 1, printed
    assert "likeliest cause: mount" in printed
    result = json.loads(out.read_text())
    mount = next(t for t in result["tests"] if t["group"] == "mount")
    change = dict(zip(mount["names"], mount["change"], strict=True))
    assert change[f"{frame}_mount.tx"] == pytest.approx(1e-3, abs=4e-4)
    assert change[f"{frame}_mount.ry"] == pytest.approx(np.deg2rad(0.2), abs=1e-3)


def test_check_files_in_python(calibrated, tmp_path):
    from pinocal import check_files

    folder, truth = calibrated
    data = _check_data(truth, tmp_path / "py.csv", 13, {})
    result = check_files(folder, data, log=False)
    assert result.verdict == "still valid" and result.exit_code == 0
    assert len(result.poses) == 8 and result.dof == 6 * 8 - 6
    assert result.thresholds.chi2 > result.dof


def test_bad_input_exits_2(calibrated, tmp_path, capsys):
    folder, _ = calibrated
    assert main(["check", str(tmp_path), "--data", str(tmp_path / "x.csv")]) == 2
    assert "no calibration.json" in capsys.readouterr().err
    bad = tmp_path / "bad.csv"
    bad.write_text("pose,nothing\n0,1\n")
    assert main(["check", str(folder), "--data", str(bad), "--no-log"]) == 2
    assert main(["check", str(folder), "--data", str(bad), "--level", "2", "--no-log"]) == 2


def test_help(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["check", "--help"])
    assert stop.value.code == 0
    assert "--data" in capsys.readouterr().out


def test_the_covariance_is_in_calibration_json_and_an_unusable_fit_is_refused(
    calibrated, tmp_path, capsys
):
    folder, _ = calibrated
    record = json.loads((folder / "calibration.json").read_text())
    names, matrix = record["covariance"]["names"], np.array(record["covariance"]["matrix"])
    assert (
        matrix.shape == (len(names), len(names))
        and names[: len(record["estimated"])] == record["estimated"]
    )
    errors = np.sqrt(np.diag(matrix))[: len(record["estimated"])]
    expected = [record["standard_errors"][name] for name in record["estimated"]]
    np.testing.assert_allclose(errors, expected, rtol=1e-9)
    broken = tmp_path / "broken"
    broken.mkdir()
    del record["corrected_urdf"]
    (broken / "calibration.json").write_text(json.dumps(record))
    assert main(["check", str(broken), "--data", str(tmp_path / "x.csv")]) == 2
    assert "not one to use" in capsys.readouterr().err


def test_a_moved_joint_zero_is_named_in_memory():
    """A precise tracker: a 0.5 mrad zero of the elbow is found and sized (Python API)."""
    from pinocal.check.folder import CalibratedArm
    from pinocal.check.job import check_measurements
    from pinocal.fit.robust import RobustOptions
    from pinocal.model.error_models.levels import level_model
    from pinocal.simulation.sensors import default_tracker
    from pinocal.workflows.pipeline import random_errors, run_calibration

    rng = np.random.default_rng(5)
    model = GenericErrorModel(load_robot("ur5"))
    tracker = NoiseModel(1e-4, float(np.deg2rad(0.02)))
    p_true = random_errors(model, rng, 1e-3, np.deg2rad(0.2))
    plate = Plate(default_tracker(model.robot, rng))
    data = simulate_dataset(model, p_true, plate, 30, 1, tracker, rng, "tool-in-tracker")
    cal = run_calibration(
        model,
        data.measurements(),
        "plate",
        "lm",
        tracker,
        rng,
        observation="tool-in-tracker",
        robust=RobustOptions("off"),
    )
    arm = CalibratedArm.from_calibration(cal)
    offsets = level_model(model.robot, "offsets")
    delta = offsets.T[:, offsets.names.index("elbow_joint.offset")] * 5e-4  # type: ignore[attr-defined]
    new = simulate_dataset(model, p_true + delta, plate, 8, 1, tracker, rng, "tool-in-tracker")
    result = check_measurements(arm, new.measurements())
    assert result.drifted and result.cause is not None, result.words()
    assert result.cause.group == "offset elbow_joint", result.words()
    assert result.cause.change[0] == pytest.approx(5e-4, abs=4 * result.cause.standard_errors[0])
    assert result.cause.explains(0.01)


def test_plan_for_check_writes_a_short_set(tmp_path, capsys):
    out = tmp_path / "check.csv"
    argv = ["plan", "--robot", "ur5", "--for", "check", "--n-poses", "8", "--candidates", "300"]
    argv += ["--noise-mm", "0.25", "--noise-deg", "0.03", "--out", str(out), "--seed", "2"]
    assert main(argv) == 0
    assert "predicted power" in capsys.readouterr().out
    assert len(out.read_text().splitlines()) == 1 + 8
    record = json.loads(out.with_suffix(".json").read_text())
    assert record["for"] == "check" and "mount" in record["power"]
    assert "offset shoulder_pan_joint" in record["left_out"]  # the tracker pose absorbs it
    assert all(0.0 <= v <= 1.0 for v in record["power"].values())


def test_the_history_page_plots_every_logged_check():
    from pinocal.report.check_page import check_page

    entries = [
        {"date": f"2026-12-2{k}T10:00:00+00:00", "data": f"/x/day{k}.csv", "n_poses": 8,
         "position_rms_mm": 0.4 + k, "band_position_rms_mm": 0.45, "nominal_position_rms_mm": 5.0,
         "chi2": 40.0 + k, "dof": 42, "p_value": 0.5, "verdict": "drifted" if k == 2 else
         "still valid", "cause": {"group": "mount", "change": "tx +1 mm", "explains": True}
         if k == 2 else None}
        for k in range(3)
    ]  # fmt: skip
    page = check_page(entries, "cal")
    assert page.count("<circle") == 3 and page.count("<rect") == 3
    assert page.count('fill="#b00"') == 1 and "mount: tx +1 mm" in page and "day1.csv" in page
    assert "<script" not in page and "http" not in page.replace("http://www.w3.org/2000/svg", "")
    assert "no checks logged yet" in check_page([], "cal")


def test_the_calibration_report_links_the_check_history(calibrated):
    """report.html says how to check the calibration later and names checks.html, the page
    ``pinocal check`` draws beside it (named, not linked: the report stays self-contained)."""
    from pinocal.report.html import write_calibration_report

    folder, _ = calibrated
    text = write_calibration_report(folder).read_text()
    assert "<code>checks.html</code>" in text and "pinocal check DIR --data new.csv" in text
