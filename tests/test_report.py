"""report.html and its figures, for a demo and for a calibrate folder.

A report is one self-contained file: its figures are inline SVG (valid XML), nothing is loaded
from beside it, no raw Python value (True, None) reaches a reader, and each explanation sits under
its own heading.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from pinocal.report import html as report
from pinocal.simulation.scenario import Case
from pinocal.workflows.demo import case_record, run_case


def assert_self_contained(html: str, figures: int, links: tuple[str, ...] = ()) -> None:
    """``figures`` inline SVGs that parse as XML; nothing fetched; no raw Python values."""
    svgs = re.findall(r"<svg .*?</svg>", html, flags=re.S)
    assert len(svgs) == figures, len(svgs)
    for svg in svgs:
        ET.fromstring(svg)  # raises on malformed SVG
    sources = re.findall(r'(?:src|href)="([^"]*)"', html)
    assert all(s.startswith("data:") or s in links for s in sources), sources
    cells = re.findall(r"<t[dh][^>]*>([^<]*)</t[dh]>", html)
    assert not {"True", "False", "None", "nan"} & set(cells), "raw Python value in a table"
    assert not re.search(r">(True|False|None) \(", html), "raw Python value in the text"


def figures_of(record: dict) -> int:
    """How many figures the report of a calibration.json shows."""
    shown = ["singular_values", "model_selection"]
    n = sum(bool(record.get(key)) for key in shown) + 1  # + parameters
    n += bool(record.get("fit", {}).get("cost_history"))
    return n + (3 if record.get("true_parameters") else 0)  # normalised, absolute, aligned


def section(html: str, heading: str) -> str:
    """The text from the heading containing ``heading`` to the next h2."""
    start = html.index(heading)
    end = html.find("<h2>", start + len(heading))
    return html[start : end if end >= 0 else len(html)]


def _ur5_calibration(folder: Path) -> Path:
    """10 poses x 10 with the truth, the generic model without a prior: the parameters the data
    cannot see are dropped, which is what the equivalent truth is about."""
    path = Path(__file__).resolve().parents[1] / "scripts" / "screenshots.py"
    spec = importlib.util.spec_from_file_location("screenshots", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.ur5_calibration(folder, n=10, error_model="generic")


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
    assert_self_contained(html, figures=6, links=("scene.html",))
    assert not list(tmp_path.glob("*.png"))  # the report writes no figure files
    first_case = section(html, "<h2>Case small")
    assert "<b>aligned</b>:" in section(first_case, "Errors at the reference configurations")
    assert "<td>yes</td>" in html or '<td class="t">yes</td>' in html  # solver success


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
    # convergence, singular values, parameters, normalised errors, absolute and aligned errors
    assert figures_of(record) >= 6
    assert_self_contained(html, figures=figures_of(record))
    assert not list(ur5_folder.glob("*.png"))
    truth = section(html, "random reference configurations</h2>")
    assert all(f"<b>{view}</b>:" in truth for view in ("absolute", "aligned", "relative"))
    assert re.search(r'converged</td><td class="t">(yes|no)', html)


def test_explanations_under_their_headings(ur5_folder, tmp_path):
    """Held-out relative errors carry the relative view's text; the three views stay with the
    table that lists all three (the truth's reference configurations)."""
    record = json.loads((ur5_folder / "calibration.json").read_text())
    stats = record["truth_comparison"]["errors"]["identified"]["absolute"]
    pair = {"nominal": stats, "calibrated": stats}
    record["validation"] = {**pair, "relative": pair}
    (tmp_path / "calibration.json").write_text(json.dumps(record))
    html = report.write_calibration_report(tmp_path).read_text()
    held = section(html, "Held-out configurations (relative poses, all pairs)")
    assert report.RELATIVE_TEXT in held and report.VIEWS_TEXT not in held
    assert report.VIEWS_TEXT in section(html, "random reference configurations</h2>")
    assert html.count(report.VIEWS_TEXT) == 1
    assert_self_contained(html, figures=figures_of(record))


def test_report_needs_no_matplotlib(ur5_folder, tmp_path):
    """The report draws its figures itself: matplotlib (most of a second) is never imported."""
    code = (
        "import sys; from pinocal.report.html import write_calibration_report; "
        f"write_calibration_report({str(ur5_folder)!r}); "
        "print('matplotlib' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_calibration_report_without_truth(ur5_folder, tmp_path):
    record = json.loads((ur5_folder / "calibration.json").read_text())
    record["true_parameters"] = None
    del record["fit"]
    (tmp_path / "calibration.json").write_text(json.dumps(record))
    html = report.write_calibration_report(tmp_path).read_text()
    assert "SPEC" not in html and "truth" not in html
    assert_self_contained(html, figures=figures_of(record))  # no convergence, no truth
    assert "Cost H per iteration" not in html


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

    svg = plots.normalised_errors({"a.tx": 0.5, "b.ry": -3.0, "c.rz": None})
    root = ET.fromstring(svg)
    circles = root.findall(".//{http://www.w3.org/2000/svg}circle")
    fills = [c.get("fill") for c in circles]
    assert fills.count(plots.TAB["tab:red"]) == 2  # b.ry and its legend swatch
    assert fills.count(plots.TAB["tab:blue"]) == 2  # a.tx and its swatch; c.rz is not drawn
    assert "50% within ±2" in svg


def test_chart_log_axis_and_gaps():
    from pinocal.report import charts

    assert list(charts.log_ticks(2e-3, 0.3)) == [1e-3, 1e-2, 1e-1, 1.0]
    assert list(charts.nice_ticks(0.0, 9.0)) == [0.0, 2.0, 4.0, 6.0, 8.0, 10.0]
    series = charts.Series("s", [0, 1, 2, 3], [1.0, np.nan, 0.0, 4.0])
    svg = charts.figure([charts.Panel("t", (series,), log_y=True)], "t")
    lines = ET.fromstring(svg).findall(".//{http://www.w3.org/2000/svg}polyline")
    assert [len(p.get("points").split()) for p in lines] == [1, 1]  # NaN and 0 are gaps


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
    assert not list(tmp_path.glob("*.png"))
    assert_self_contained(html, figures=1)
    assert "Planned configurations (10, in visiting order)" in html
    assert "<th>shoulder_pan_joint</th>" in html and "random / planned" in html
    assert html.count("<tr>") >= 10 + 2 + len(record["identified"])


def test_axes_of_configuration_numbers_have_whole_ticks(tmp_path):
    """1..12 configurations: ticks 5, 10 (not 2.5, 7.5), in the SVG and in the demo's PNG."""
    from pinocal.report import charts, plots

    assert list(charts.nice_ticks(1.0, 12.0)) == [0.0, 2.5, 5.0, 7.5, 10.0, 12.5]
    assert list(charts.nice_ticks(1.0, 12.0, integer=True)) == [0.0, 5.0, 10.0, 15.0]
    assert list(charts.nice_ticks(0.0, 3.0, integer=True)) == [0.0, 1.0, 2.0, 3.0]
    x = np.arange(1, 13)
    svg = charts.figure([charts.Panel("t", (charts.Series("s", x, x * 0.1),))], "t")
    texts = [t.text for t in ET.fromstring(svg).iter("{http://www.w3.org/2000/svg}text")]
    assert "5" in texts and "10" in texts and "2.5" not in texts and "7.5" not in texts
    plt = plots._pyplot()
    fig, ax = plt.subplots()
    ax.plot(x, x * 0.1)
    ax.xaxis.set_major_locator(plots._whole_numbers())
    fig.canvas.draw()
    assert all(float(t).is_integer() for t in ax.get_xticks())
    plt.close(fig)


@pytest.mark.parametrize("package", ["pinocal.report.html", "pinocal.report.viewer"])
def test_every_name_the_report_packages_export_exists(package):
    module = importlib.import_module(package)
    assert module.__all__ and all(hasattr(module, name) for name in module.__all__)
