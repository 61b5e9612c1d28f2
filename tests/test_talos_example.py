"""The shipped real example (``pinocal example talos``): its data byte-exact with their licence, the
converter against an independent computation, and the example's runs: the left arm's held-out
error below the publisher's, the right arm's flipped rows and mid-run change reported."""

import contextlib
import csv
import hashlib
import io
import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pinocal.cli import main
from pinocal.examples import talos
from pinocal.exceptions import InvalidInput

#: sha256 of the published files, first and last hex digits, as NOTES.md gives them.
SHA256 = {
    "qualisys_2022-03-15-1354_left_static_postures.csv": ("4bfa50c2", "92ef"),
    "qualisys_2022-03-15-1418_right_static_postures.csv": ("8b1d0c5e", "e5ea"),
    "qualisys_2022-03-15-1439_right_static_postures.csv": ("c6cc469b", "2f1989"),
}


def test_shipped_sessions_are_the_published_bytes_with_their_licence():
    folder = talos.data_folder()
    for name, (head, tail) in SHA256.items():
        digest = hashlib.sha256((folder / name).read_bytes()).hexdigest()
        assert digest.startswith(head) and digest.endswith(tail), name
        assert f"`{head}…{tail}`" in (folder / "NOTES.md").read_text(encoding="utf-8")
    assert "Apache License, Version 2.0" in (folder / "LICENSE").read_text()
    assert "CNRS, Toward SAS" in (folder / "NOTICE").read_text()
    assert not list(folder.glob("*.urdf")), "the URDF comes from example-robot-data"
    assert {s.source for s in talos.SESSIONS} == set(SHA256)


def _matrix(row: dict, body: str) -> np.ndarray:
    """A body's 4x4 pose in the room from its columns, with scipy (not pinocchio)."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat([float(row[f"{body}_q{k}"]) for k in "xyzw"]).as_matrix()
    T[:3, 3] = [float(row[f"{body}_{k}"]) for k in "xyz"]
    return T


@pytest.mark.parametrize("session", talos.SESSIONS, ids=lambda s: s.name)
def test_converter_gives_the_end_effector_body_in_the_waist_body(session):
    text = (talos.data_folder() / session.source).read_text()
    source = list(csv.DictReader(io.StringIO(text)))
    converted = list(csv.DictReader(io.StringIO(talos.convert_text(text))))
    assert len(converted) == len(source)
    for k in (0, len(source) // 2, len(source) - 1):
        row, out = source[k], converted[k]
        expected = np.linalg.inv(_matrix(row, "waist")) @ _matrix(row, "endeffector")
        position = [float(out[c]) for c in "xyz"]
        rotation = Rotation.from_quat([float(out[c]) for c in ("qx", "qy", "qz", "qw")])
        np.testing.assert_allclose(position, expected[:3, 3], atol=1e-12)
        np.testing.assert_allclose(rotation.as_matrix(), expected[:3, :3], atol=1e-12)
        assert out["pose"] == row["plateau"]
        for joint in talos.joint_names(session.side):
            assert float(out[joint]) == float(row[joint])
    assert list(converted[0])[:3] == ["pose", "torso_1_joint", "torso_2_joint"]


def test_converter_names_what_is_wrong():
    text = (talos.data_folder() / talos.LEFT.source).read_text()
    header, first = text.splitlines()[:2]
    cells = first.split(",")
    cells[header.split(",").index("waist_qw")] = "0.5"
    with pytest.raises(InvalidInput, match="line 2: the waist quaternion has norm"):
        talos.convert_text("\n".join([header, ",".join(cells)]), "s.csv")
    without = header.replace("arm_left_3_joint", "elbow")
    with pytest.raises(InvalidInput, match="missing column.*arm_left_3_joint"):
        talos.convert_text("\n".join([without, first]), "s.csv")


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    """``pinocal example talos --quiet`` once: its exit status, what it printed, its folder."""
    out = tmp_path_factory.mktemp("talos") / "example"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed), contextlib.redirect_stderr(printed):
        code = main(["example", "talos", "--out", str(out), "--quiet", "--seed", "0"])
    return code, printed.getvalue(), out


def _record(out, run: str) -> dict:
    return json.loads((out / run / "calibration.json").read_text())


@pytest.mark.slow
def test_example_writes_its_data_runs_and_report_quietly(example):
    code, printed, out = example
    assert code == 0 and printed == ""
    names = {p.name for p in (out / "data").iterdir()}
    assert names == {s.converted for s in talos.SESSIONS} | set(talos.LICENCE_FILES)
    for run in ("1354_left_cv5", "1418_right", "1418_right_repaired", "1439_right"):
        assert (out / run / "output.txt").is_file() and (out / run / "report.html").is_file()
    report = (out / "talos_example.md").read_text()
    assert "CNRS, Toward SAS" in report and "5.389" in report and "8.093" in report


@pytest.mark.slow
def test_left_arm_default_predicts_held_out_postures_better_than_the_publisher(example):
    _, _, out = example
    selection = _record(out, "1354_left_cv5")["model_selection"]
    assert selection["protocol"] == "cv" and selection["folds"] == talos.FOLDS
    chosen = next(r for r in selection["rows"] if r["label"] == selection["chosen"])
    published = {p.model: p.cv_mm for p in talos.PUBLISHED}
    assert chosen["position_rms_mm"] < published["full map (the publisher's choice)"]
    frames = next(r for r in selection["rows"] if r["level"] == "frames")
    assert frames["position_rms_mm"] > chosen["position_rms_mm"]  # the arm needs calibrating
    assert f"| {chosen['position_rms_mm']:.3f} |" in (out / "talos_example.md").read_text()


@pytest.mark.slow
def test_right_arm_flipped_rows_are_reported_then_repaired(example):
    _, _, out = example
    flips = _record(out, "1418_right")
    clusters = flips["frame_clusters"]["clusters"]
    rows = {k for c in clusters for k in c["rows"]}
    assert clusters and {c["kind"] for c in clusters} == {"relabelling"}
    assert rows <= set(talos.FLIPPED_1418) and len(rows) >= 10
    assert "corrected_urdf" not in flips
    assert "relabelling" in (out / "1418_right" / "output.txt").read_text()
    repaired = _record(out, "1418_right_repaired")
    assert repaired["frame_clusters"]["repaired"] and "corrected_urdf" in repaired


@pytest.mark.slow
def test_right_arm_mid_run_change_is_reported_not_a_crash(example):
    _, _, out = example
    change = _record(out, "1439_right")
    kinds = {c["kind"]: c for c in change["frame_clusters"]["clusters"]}
    assert kinds["mid-run change"]["pose_ids"] == [4, 5, 6, 7, 8, 9]
    assert "corrected_urdf" not in change
    output = (out / "1439_right" / "output.txt").read_text()
    assert "the measured frame changed during the run" in output
    assert "Traceback" not in output
    report = (out / "talos_example.md").read_text()
    assert "--out 1439_right`: exit 1" in report


@pytest.mark.slow
def test_example_refuses_an_unknown_name_and_an_existing_folder(example, capsys):
    _, _, out = example
    assert main(["example", "ur5", "--out", str(out.parent / "other")]) == 2
    assert "unknown example 'ur5'; valid examples: talos" in capsys.readouterr().err
    before = (out / "talos_example.md").read_text()
    assert main(["example", "talos", "--out", str(out)]) == 2
    assert "use --force to overwrite" in capsys.readouterr().err
    assert (out / "talos_example.md").read_text() == before


@pytest.mark.parametrize(("left", "repaired", "code"), [(0, 0, 0), (1, 0, 1), (0, 1, 1)])
def test_example_prints_its_report_and_exits_1_if_an_expected_calibration_failed(
    left, repaired, code, monkeypatch, tmp_path, capsys
):
    def runs(status: int) -> talos.Run:
        return talos.Run("run", "pinocal calibrate ...", status, "", {})

    def fake(out, calibrate, seed, force):
        assert (out, seed, force) == (tmp_path, 3, True) and callable(calibrate)
        return talos.Example(runs(left), runs(1), runs(repaired), runs(1), report="# the report\n")

    monkeypatch.setattr(talos, "run_example", fake)
    assert main(["example", "talos", "--out", str(tmp_path), "--seed", "3", "--force"]) == code
    assert capsys.readouterr().out.startswith("# the report\nwrote ")
