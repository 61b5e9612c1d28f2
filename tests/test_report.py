"""report.html and its figures, for a demo and for a calibrate folder."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from pinocal.report import html as report
from pinocal.simulation.scenario import Case
from pinocal.workflows.demo import case_record, run_case

PNG = b"\x89PNG\r\n\x1a\n"


def _ur5_calibration(folder: Path) -> Path:
    path = Path(__file__).resolve().parents[1] / "scripts" / "screenshots.py"
    spec = importlib.util.spec_from_file_location("screenshots", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.ur5_calibration(folder, n=10)


def test_table_escapes_and_formats():
    text = report.table(["a<b", "x"], [["<i>", 1.23456], ["ok", 3]])
    assert "a&lt;b" in text and "&lt;i&gt;" in text and "1.235" in text and "<td>3</td>" in text


def test_demo_report(scenario, tmp_path):
    run = run_case(scenario, Case("small", 8, 2, 5), seed=2, methods=("lm",))
    results = {"robot": "space_arm", "seed": 2, "cases": [case_record(scenario, run)]}
    html = report.write_demo_report(tmp_path, results, [run], scene="scene.html").read_text()
    for text in (
        "Identifiability",
        "theta1",
        "d1",
        "has no effect",
        "aligned",
        "relative",
        "pos RMS [mm]",
        "ori max [mrad]",
        'href="scene.html"',
        "22 of 24",
        "<b>aligned</b>:",
    ):
        assert text in html, text
    assert "SPEC" not in html
    for png in ("singular_values.png", "parameters.png"):
        assert (tmp_path / png).read_bytes()[:8] == PNG
        assert f'src="{png}"' in html


@pytest.fixture(scope="module")
def ur5_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ur5")
    _ur5_calibration(folder)
    return folder


def test_calibration_report_with_truth(ur5_folder):
    html = report.write_calibration_report(ur5_folder).read_text()
    record = json.loads((ur5_folder / "calibration.json").read_text())
    assert f"{len(record['identified'])} of 42 parameters are identifiable" in html
    assert "20 random reference configurations</h2>" in html
    assert '<td class="t">residuals</td><td class="t">calibrated</td>' in html
    assert "SPEC" not in html
    for view in ("absolute", "aligned", "relative"):  # defined in words, once
        assert html.count(f"<b>{view}</b>:") == 1, view
    assert "<th>equivalent truth</th>" in html and "(estimate − equivalent) / SE" in html
    for png in (
        "convergence.png",
        "singular_values.png",
        "parameters.png",
        "normalised_errors.png",
        "reference_errors_absolute.png",
        "reference_errors_aligned.png",
    ):
        assert (ur5_folder / png).read_bytes()[:8] == PNG, png
        assert f'src="{png}"' in html


def test_calibration_report_without_truth(ur5_folder, tmp_path):
    record = json.loads((ur5_folder / "calibration.json").read_text())
    record["true_parameters"] = None
    del record["fit"]
    (tmp_path / "calibration.json").write_text(json.dumps(record))
    html = report.write_calibration_report(tmp_path).read_text()
    assert "SPEC" not in html and "truth" not in html
    assert not (tmp_path / "convergence.png").exists()
    assert (tmp_path / "parameters.png").read_bytes()[:8] == PNG


def test_equivalent_truth_explains_the_estimates(ur5_folder):
    """The estimates sit within a few standard errors of the equivalent truth, not the raw one."""
    record = json.loads((ur5_folder / "calibration.json").read_text())
    comparison = record["truth_comparison"]
    rows = comparison["parameters"]
    assert [r["name"] for r in rows] == record["identified"]
    z = np.array([r["normalised_error"] for r in rows])
    assert np.mean(np.abs(z) <= 2) >= 0.8 and np.max(np.abs(z)) < 5
    raw = np.array([(r["estimate"] - r["truth"]) / r["standard_error"] for r in rows])
    assert np.max(np.abs(raw)) > np.max(np.abs(z))  # the raw truth is the misleading one
    identified, nominal = comparison["errors"]["identified"], comparison["errors"]["nominal"]
    for view in ("absolute", "aligned", "relative"):
        assert identified[view]["position_rms_mm"] < nominal[view]["position_rms_mm"], view
    assert identified["aligned"]["position_rms_mm"] < identified["absolute"]["position_rms_mm"]
    assert len(comparison["per_configuration"]["identified"]["aligned"]) == 20


def test_normalised_error_plot(tmp_path):
    from pinocal.report import plots

    path = plots.normalised_errors({"a.tx": 0.5, "b.ry": -3.0, "c.rz": None}, tmp_path / "z.png")
    assert path.read_bytes()[:8] == PNG


def test_plan_report(tmp_path):
    """plan.html beside plan.json: the planned configurations, planned against random, the curve."""
    import pinocchio as pin

    from pinocal.cli import main
    from pinocal.model.error_models import GenericErrorModel
    from pinocal.model.robot import load_robot
    from pinocal.plan.candidates import Setup, View
    from pinocal.report.plan_curve import error_curve

    out = tmp_path / "plan.csv"
    args = ["plan", "--robot", "ur5", "--n-poses", "10", "--candidates", "400", "--out", str(out)]
    assert main(args) == 0
    record = json.loads(out.with_name("plan.json").read_text())
    pose = record["fixed_frame_pose"]  # a 7-vector, or labelled
    xyzquat = [*pose["xyz"], *pose["quat_xyzw"]] if isinstance(pose, dict) else pose
    oMt = pin.XYZQUATToSE3(np.asarray(xyzquat, dtype=float))
    model = GenericErrorModel(load_robot("ur5"))
    curve = error_curve(
        model,
        Setup("target-in-camera", oMt, View()),
        np.random.default_rng(1),
        ns=(10, 15),
        pool=300,
    )
    assert curve["n"] == [10, 15]
    assert all(v > 0 for s in ("planned", "random") for v in curve[s]["position_rms_mm"])
    record["error_curve"] = curve
    html = report.write_plan_report(out, record).read_text()
    assert out.with_name("plan.html").is_file()
    assert (tmp_path / "plan_error_curve.png").read_bytes()[:8] == PNG
    assert 'src="plan_error_curve.png"' in html
    assert "Planned configurations (10, in visiting order)" in html
    assert "<th>shoulder_pan_joint</th>" in html and "random / planned" in html
    assert html.count("<tr>") >= 10 + 2 + len(record["identified"])
