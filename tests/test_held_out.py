"""Held out means held out (issue 30): --validate files never choose the model, and the quoted
held-out figure is what the written calibration gives on them."""

from __future__ import annotations

import json

import example_robot_data
import numpy as np
import pinocchio as pin
import pytest

from pinocal.cli import main
from pinocal.jobs.calibrate import calibrate_files

COMMON = ["--robot", "ur5", "--observation", "tool-in-tracker"]


@pytest.fixture(scope="module")
def files(tmp_path_factory):  # noqa: ANN201
    """20 training poses and two held-out sessions of 8 (one repetition each), one of them
    after the tool mount was bumped (1 mm, 0.2 deg): the case of issue 30."""
    folder = tmp_path_factory.mktemp("held_out")
    data = folder / "d.csv"
    sim = ["simulate", *COMMON, "--n-poses", "20", "--repetitions", "1", "--seed", "4"]
    assert main([*sim, "--holdout", "8", "--out", str(data), "-q"]) == 0
    bumped = folder / "bumped.csv"
    rows = np.genfromtxt(folder / "d.holdout.csv", delimiter=",", names=True)
    header = (folder / "d.holdout.csv").read_text().splitlines()[0]
    shift = pin.SE3(pin.rpy.rpyToMatrix(0.0, np.deg2rad(0.2), 0.0), np.array([1e-3, 0.0, 0.0]))
    lines = [header]
    for row in rows:
        values = list(row)
        wMf = pin.XYZQUATToSE3(np.array(values[-7:])) * shift
        values[-7:] = list(pin.SE3ToXYZQUAT(wMf))
        lines.append(
            ",".join(f"{int(v)}" if i == 0 else repr(float(v)) for i, v in enumerate(values))
        )
    bumped.write_text("\n".join(lines) + "\n")
    return data, folder / "d.holdout.csv", bumped


def _calibrate(data, **options) -> dict:  # noqa: ANN001
    return calibrate_files(
        data, robot="ur5", observation="tool-in-tracker", seed=0, **options
    ).record


def test_the_default_choice_does_not_depend_on_the_validate_files(files):
    """The ladder's scores and pick are the same with no, one or two --validate files."""
    data, holdout, bumped = files
    alone = _calibrate(data)["model_selection"]
    one = _calibrate(data, validate=[bumped])
    two = _calibrate(data, validate=[holdout, bumped])
    for record in (one, two):
        selection = record["model_selection"]
        assert selection["protocol"] == "loo" and selection["used_for_choice"] == []
        assert selection["chosen"] == alone["chosen"]
        assert [r["score_mm"] for r in selection["rows"]] == [r["score_mm"] for r in alone["rows"]]
        assert all(not f["used_for_choice"] for f in record["validation_files"])
    assert [f["file"] for f in two["validation_files"]] == ["d.holdout.csv", "bumped.csv"]
    for f in two["validation_files"]:  # a band for each file, around a positive figure
        low, high = f["predicted"]["position_band_mm"]
        assert 0 < low < f["predicted"]["position_rms_mm"] < high


def test_select_on_drives_the_choice_and_says_so(files):
    """--select-on: the session chooses (protocol validate), its figure is labelled used for
    the choice, and a figure not used for the choice (the pick's LOO score) stands beside it."""
    data, holdout, bumped = files
    record = _calibrate(data, validate=[holdout], select_on=[bumped])
    selection = record["model_selection"]
    assert selection["protocol"] == "validate" and selection["used_for_choice"] == ["bumped.csv"]
    labels = {f["file"]: f["used_for_choice"] for f in record["validation_files"]}
    assert labels == {"d.holdout.csv": False, "bumped.csv": True}
    other = selection["not_used_for_choice"]
    assert other["protocol"] == "loo" and other["score_mm"] > 0
    with pytest.raises(Exception, match="--cv K and --select-on FILE both choose"):
        _calibrate(data, select_on=[bumped], cv=3)


def _independent_rms_mm(out, holdout, bent: bool = True) -> tuple[float, float]:  # noqa: ANN001
    """Position and orientation RMS [mm, mrad] of the written URDF on ``holdout``, with the
    tracker pose calibration.json records, by Pinocchio alone (no pinocal); with the joint
    compliance of calibration.json applied where one was taken: the URDF at
    ``q + c * tau_g(q)``, tau_g from the nominal URDF's inertias (example-robot-data's ur5)."""
    record = json.loads((out / "calibration.json").read_text())
    model = pin.buildModelFromUrdf(str(out / record["corrected_urdf"]))
    data = model.createData()
    frame = model.getFrameId(record["corrected_frame"])
    pose = record["fixed_frame_pose"]
    oMw = pin.XYZQUATToSE3(np.array(pose["xyz"] + pose["quat_xyzw"]))
    rows = np.genfromtxt(holdout, delimiter=",", names=True)
    names = rows.dtype.names
    joints = [model.names[i] for i in range(1, model.njoints)]
    block = record.get("compliance")
    c = np.zeros(len(joints))
    if block is not None and bent:
        c = np.array([block["joints"][name]["value"] for name in joints])
        assert block["payload"] is None and block["gravity"] == [0.0, 0.0, -9.81]
    nominal = example_robot_data.load("ur5").model  # the inertias tau_g is computed from
    nominal_data = nominal.createData()
    position, angle = [], []
    for row in rows:
        q = np.array([row[name] for name in joints])
        q = q - c * pin.computeGeneralizedGravity(nominal, nominal_data, q)  # tau_g = -g(q)
        pin.framesForwardKinematics(model, data, q)
        wMf = oMw.actInv(data.oMf[frame])
        measured = pin.XYZQUATToSE3(np.array([row[n] for n in names[-7:]]))
        position.append(np.linalg.norm(wMf.translation - measured.translation))
        angle.append(np.linalg.norm(pin.log3(wMf.rotation.T @ measured.rotation)))
    return 1e3 * float(np.sqrt(np.mean(np.square(position)))), 1e3 * float(
        np.sqrt(np.mean(np.square(angle)))
    )


def test_the_quoted_held_out_figure_is_the_written_calibration_on_the_files(files, tmp_path):
    """Each file's calibrated RMS in calibration.json equals the corrected URDF, reloaded with
    Pinocchio, with the recorded tracker pose (the fixed frame of the fit), on that file."""
    data, holdout, bumped = files
    out = tmp_path / "out"
    argv = ["calibrate", *COMMON, "--data", str(data), "--validate", str(holdout), str(bumped)]
    assert main([*argv, "--compliance", "off", "--no-report", "--out", str(out), "-q"]) == 0
    record = json.loads((out / "calibration.json").read_text())
    for quoted in record["validation_files"]:
        path = holdout if quoted["file"] == holdout.name else bumped
        position, angle = _independent_rms_mm(out, path)
        assert quoted["calibrated"]["position_rms_mm"] == pytest.approx(position, rel=1e-6)
        assert quoted["calibrated"]["orientation_rms_mrad"] == pytest.approx(angle, rel=1e-6)


def test_the_quoted_held_out_figure_with_compliance_is_the_urdf_bent_by_it(tmp_path):
    """With joint compliance taken (simulated compliance, --compliance on), each file's quoted
    RMS equals the corrected URDF at the deflected readings q + c tau_g(q), by Pinocchio alone;
    the URDF alone (no deflection) is further off, so the check can fail."""
    data = tmp_path / "c.csv"
    sim = ["simulate", *COMMON, "--n-poses", "30", "--repetitions", "1", "--seed", "5"]
    assert main([*sim, "--compliance-scale", "2", "--holdout", "10", "--out", str(data), "-q"]) == 0
    holdout, out = tmp_path / "c.holdout.csv", tmp_path / "out"
    argv = ["calibrate", *COMMON, "--data", str(data), "--validate", str(holdout)]
    assert main([*argv, "--compliance", "on", "--no-report", "--out", str(out), "-q"]) == 0
    record = json.loads((out / "calibration.json").read_text())
    assert record["compliance"] is not None
    assert any(j["value"] > 0 for j in record["compliance"]["joints"].values())
    (quoted,) = record["validation_files"]
    position, angle = _independent_rms_mm(out, holdout)
    assert quoted["calibrated"]["position_rms_mm"] == pytest.approx(position, rel=1e-6)
    assert quoted["calibrated"]["orientation_rms_mrad"] == pytest.approx(angle, rel=1e-6)
    alone, _ = _independent_rms_mm(out, holdout, bent=False)
    assert alone > 1.1 * position  # the compliance matters here: the URDF alone is further off
