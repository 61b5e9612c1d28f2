"""calibration.json against its shipped JSON Schema: units, labelled poses, portable paths."""

from __future__ import annotations

import json
import shutil
from importlib import resources
from pathlib import Path

import jsonschema
import pytest

from pinocal.cli import main
from pinocal.report import html as report
from pinocal.report.schema import SCHEMA_FILE, SCHEMA_VERSION, calibration_schema

ROOT = Path(__file__).resolve().parents[1]


def _run(folder: Path, robot: list[str], kind: str, truth: bool = True) -> tuple[Path, dict]:
    """simulate + calibrate through the CLI in ``folder``; the output folder and its record."""
    data = folder / "data" / "d.csv"
    simulate = ["simulate", *robot, "--observation", kind, "--n-poses", "14"]
    assert main([*simulate, "--repetitions", "2", "--seed", "3", "--out", str(data)]) == 0
    out = folder / "results" / "cal"
    calibrate = ["calibrate", *robot, "--observation", kind, "--data", str(data), "--quiet"]
    calibrate += ["--error-model", "generic"]  # the truth's own model: rows named as identified
    extra = ["--truth", str(data.with_name("d.truth.json"))] if truth else []
    assert main([*calibrate, *extra, "--out", str(out)]) == 0
    return out, json.loads((out / "calibration.json").read_text())


@pytest.fixture(scope="module")
def camera_run(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("camera"), ["--robot", "ur5"], "target-in-camera")


@pytest.fixture(scope="module")
def tracker_run(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("tracker"), ["--robot", "ur5"], "tool-in-tracker")


def test_the_schema_ships_and_is_a_valid_schema():
    shipped = resources.files("pinocal.report").joinpath(SCHEMA_FILE)
    assert shipped.is_file()
    jsonschema.Draft202012Validator.check_schema(calibration_schema())
    text = (ROOT / "pyproject.toml").read_text()
    assert f'"pinocal.report" = ["{SCHEMA_FILE}"]' in text  # package data of a wheel


@pytest.mark.parametrize("run", ["camera_run", "tracker_run"])
def test_calibration_json_follows_the_schema(run, request):
    out, record = request.getfixturevalue(run)
    jsonschema.validate(record, calibration_schema())
    assert record["schema_version"] == SCHEMA_VERSION
    units = record["units"]
    assert units["length"] == "m" and units["angle"] == "rad"
    assert set(record["parameters"]) <= set(units["parameters"])
    assert {units["parameters"][n] for n in record["standard_errors"]} == {"m", "rad"}
    for key in ("plate_pose", "fixed_frame_pose"):
        assert set(record[key]) == {"xyz", "quat_xyzw"}, key
    assert record["plate_pose"] == record["fixed_frame_pose"]
    assert record["robot"]["urdf"] == "ur5"  # a packaged robot: its name, not a path
    assert record["data"] == "../../data/d.csv" and (out / record["data"]).is_file()
    assert (out / record["corrected_urdf"]).is_file()


@pytest.mark.parametrize("run", ["camera_run", "tracker_run"])
def test_errors_against_the_truth_are_in_calibration_json(run, request):
    _, record = request.getfixturevalue(run)
    comparison = record["truth_comparison"]
    errors = comparison["errors"]
    for view in ("absolute", "aligned", "relative"):
        assert errors["identified"][view]["position_rms_mm"] < errors["nominal"][view][
            "position_rms_mm"
        ], view
    names = [row["name"] for row in comparison["parameters"]]
    assert names == record["identified"]


def test_schema_rejects_what_the_issue_complained_about(camera_run):
    _, record = camera_run
    schema = calibration_schema()
    bad = [
        {**record, "plate_pose": [0.5, 0, 0, 0, 0, 0, 1]},  # an unlabelled 7-vector
        {**record, "robot": {**record["robot"], "urdf": "/usr/lib/python3/site-packages/a.urdf"}},
        {**record, "data": "/home/user/d.csv"},
        {k: v for k, v in record.items() if k != "units"},
    ]
    for value in bad:
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(value, schema)


def test_urdf_path_is_relative_to_the_output_folder(tmp_path, monkeypatch):
    """A user's URDF is recorded relative to the output folder; the report finds it anyway."""
    urdf = tmp_path / "robot" / "space_arm.urdf"
    urdf.parent.mkdir()
    shutil.copy(ROOT / "robots" / "space_arm" / "space_arm.urdf", urdf)
    monkeypatch.chdir(tmp_path)
    out, record = _run(tmp_path / "w", ["--urdf", str(urdf)], "target-in-camera", truth=False)
    assert record["robot"]["urdf"] == "../../../robot/space_arm.urdf"
    assert (out / record["robot"]["urdf"]).resolve() == urdf.resolve()
    jsonschema.validate(record, calibration_schema())
    assert "truth_comparison" not in record
    monkeypatch.chdir(out.parent)  # the path is not relative to the working directory
    html = report.write_calibration_report(out).read_text()
    assert "../../../robot/space_arm.urdf" in html
