"""Words and units follow the observation kind: calibrate's summary, calibration.json, the report.

Each kind runs through the CLI in-process on tiny simulated data (a few configurations), so that
every test takes seconds.
"""

import json

import pytest
from conftest import PIXEL_TARGET

from pinocal.cli import main
from pinocal.cli.calibrate import summary
from pinocal.observations import KINDS
from pinocal.observations.words import WORDS
from pinocal.plan.criteria import CRITERIA, criterion_value, criterion_words

ROBOT = ["--robot", "ur5"]


def _simulate(tmp_path, kind, camera=(), extra=()):
    """A small data file, its held-out file and its truth (seeded; pixels: 54 points a view)."""
    data = tmp_path / "d.csv"
    n, held = ("8", "3") if kind == "pixels" else ("12", "6")
    args = ["simulate", *ROBOT, "--observation", kind, *camera, "--n-poses", n]
    args += ["--repetitions", "2", "--holdout", held, "--seed", "3", "--out", str(data), "-q"]
    assert main([*args, *extra]) == 0
    return data


def _calibrate(tmp_path, kind, data, camera=(), extra=(), out="out"):
    """(exit code, calibration.json record or None) of a calibrate run with --validate."""
    args = ["calibrate", *ROBOT, "--observation", kind, *camera, "--data", str(data)]
    args += ["--validate", str(data.with_name("d.holdout.csv")), "--out", str(tmp_path / out)]
    code = main([*args, "--no-report", *extra])
    path = tmp_path / out / "calibration.json"
    return code, json.loads(path.read_text()) if path.is_file() else None


def _pixel_args(kind, camera):
    return camera if kind == "pixels" else []


@pytest.fixture
def small_board(camera, tmp_path):
    """conftest's camera with a 5 x 6 chessboard (30 points a view, not 54): the words do not
    depend on the board, and the pixels ladder's cost grows with the points (9.4 -> 4.8 s CPU)."""
    target = tmp_path / "small_target.json"
    target.write_text(json.dumps({**PIXEL_TARGET, "inner_corners": [5, 6]}))
    return ["--target", str(target), *camera[2:]]


@pytest.mark.parametrize("kind", sorted(WORDS))
def test_summary_speaks_the_kind(tmp_path, capsys, small_board, kind):
    pixels = _pixel_args(kind, small_board)
    data = _simulate(tmp_path, kind, pixels)
    code, record = _calibrate(tmp_path, kind, data, pixels, ["--error-model", "generic"])
    assert code == 0
    text = capsys.readouterr().out
    assert text.strip() == summary(record)
    w = WORDS[kind]
    header = text.splitlines()[0]
    assert f"{w.measured} ({kind})" in header and "solver lm (Levenberg-Marquardt)" in header
    assert f"{w.fixed_frame} pose" in header and "plate" not in header
    assert f"({w.measured_frame} {record['corrected_frame']})" in text
    assert f"predicted RMS pose error of the {w.measured_frame}" in text
    assert f"held-out RMS of {w.measured}" in text
    goodness = next(line for line in text.splitlines() if line.startswith("goodness of fit"))
    if kind.endswith("tracker"):  # a tracker has no camera and no plate
        assert "camera" not in text.lower() and "plate" not in text.lower()
    if kind == "point-in-tracker":  # marker positions have no angle
        assert " mm" in goodness and "deg" not in goodness
    elif kind == "pixels":  # image points in px, never a px error read as mm
        assert "px" in goodness and " mm" not in goodness
        fit = next(line for line in text.splitlines() if line.startswith("fit residual"))
        assert fit.endswith(" px") and "mm" not in fit
        held = next(line for line in text.splitlines() if line.startswith("held-out RMS"))
        assert " px (at the target " in held
    else:
        assert " mm, " in goodness and " deg" in goodness
    assert KINDS[kind].words is w  # the kind class carries its words


def test_table_marks_the_fitted_model_when_the_user_chose_it(tmp_path, capsys):
    kind = "tool-in-tracker"
    data = _simulate(tmp_path, kind)
    args = ["calibrate", *ROBOT, "--observation", kind, "--data", str(data), "--error-model"]
    args += ["frames", "--validate", str(data.with_name("d.holdout.csv"))]
    main([*args, "--out", str(tmp_path / "out")])  # frames cannot fit generic errors: exit 1
    record = json.loads((tmp_path / "out" / "calibration.json").read_text())
    selection = record["model_selection"]
    assert record["error_model"] == "frames" and selection["chosen"] != "frames"
    text = summary(record)
    assert "best by held-out error" not in text
    assert "fitted: frames, as --error-model asked" in text
    rows = [line for line in text.splitlines() if line.startswith("  ")]
    marked = [line for line in rows if line.endswith("(fitted)")]
    assert len(marked) == 1 and marked[0].split()[0] == "frames"
    assert not any(line.endswith("(chosen)") for line in rows)
    capsys.readouterr()


def test_report_marks_the_fitted_model(tmp_path):
    kind = "tool-in-tracker"
    data = _simulate(tmp_path, kind)
    args = ["calibrate", *ROBOT, "--observation", kind, "--data", str(data), "--error-model"]
    args += ["generic", "--validate", str(data.with_name("d.holdout.csv")), "-q"]
    assert main([*args, "--out", str(tmp_path / "out")]) == 0
    record = json.loads((tmp_path / "out" / "calibration.json").read_text())
    page = (tmp_path / "out" / "report.html").read_text()
    fitted = "generic (chosen)" if record["model_selection"]["chosen"] == "generic" else None
    assert (fitted or "generic (fitted)") in page
    assert page.count("(chosen)") == (1 if fitted else 0)
    assert "camera frame" not in page and "tool frame" in page


def test_pso_with_a_robust_loss_is_refused(tmp_path, capsys):
    kind = "tool-in-tracker"
    data = _simulate(tmp_path, kind)
    base = ["calibrate", *ROBOT, "--observation", kind, "--data", str(data), "--error-model"]
    base += ["generic", "--method", "pso", "--no-report"]
    assert main([*base, "--out", str(tmp_path / "a")]) == 2  # default --robust huber
    err = capsys.readouterr().err
    assert "--method pso" in err and "--robust off" in err and "pso+lm" in err
    assert not (tmp_path / "a").exists()  # refused before any work
    out = tmp_path / "b"
    code = main([*base, "--robust", "off", "--max-iterations", "30", "--out", str(out)])
    record = json.loads((out / "calibration.json").read_text())
    assert record["method"] == "pso" and "30 iterations" in record["message"]
    assert record["fit"]["nit"] == 30  # PSO's own iterations: no LM ran after it
    if code == 0:
        assert "solver pso (particle swarm)" in capsys.readouterr().out


def test_pso_check_in_the_library():
    from pinocal.exceptions import InvalidInput
    from pinocal.fit.solvers import check_method

    assert check_method("pso", "off") == "pso" and check_method("pso+lm", "huber") == "pso+lm"
    with pytest.raises(InvalidInput, match="--robust off"):
        check_method("pso", "cauchy")


@pytest.mark.parametrize("level", ["offsets", "dh"])
def test_truth_works_with_every_error_model(tmp_path, capsys, level):
    kind = "tool-in-tracker"
    data = _simulate(tmp_path, kind, extra=["--error-model", level])
    truth = json.loads(data.with_name("d.truth.json").read_text())
    assert truth["true_level_parameters"]["error_model"] == level
    assert all("." in name for name in truth["true_parameters"])  # generic placement names
    for model in ("frames", "offsets", "dh", "generic", "auto"):
        args = ["--error-model", model, "--truth", str(data.with_name("d.truth.json")), "-q"]
        code, record = _calibrate(tmp_path, kind, data, extra=args, out=model)
        assert code in (0, 1), (model, capsys.readouterr().err)  # 1: too small a model
        comparison = record["truth_comparison"]
        stats = comparison["errors"]["identified"]["relative"]
        assert stats["position_rms_mm"] == stats["position_rms_mm"]  # a number, not NaN
        if model in (level, "generic"):  # a model that holds the truth fits it
            assert code == 0
            assert (
                stats["position_rms_mm"]
                < comparison["errors"]["nominal"]["relative"]["position_rms_mm"]
            )


def test_noise_help_is_kind_neutral(capsys):
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "camera position noise" not in text and "sensor position noise" in text


def test_plan_criterion_has_its_unit():
    assert criterion_value("pose", 5.453e-07) == "0.5453 mm^2 (RMS 0.738 mm)"
    assert "mm^2" in criterion_words("pose")
    for name in set(CRITERIA) - {"pose"}:
        assert "dimensionless" in criterion_words(name)
        assert criterion_value(name, 60.9) == "60.9"


@pytest.mark.parametrize(
    ("kind", "level"), [("point-in-tracker", "generic"), ("tool-in-tracker", "dh")]
)
def test_aligned_truth_is_the_kinds_and_the_levels(tmp_path, kind, level):
    """The aligned view compares with the truth as the calibration could see it: marker positions
    for the point kind (its mount is absorbed by the markers), the level's own span for a level;
    the identified model is then closer to it than to the raw truth, and far closer than the
    nominal model."""
    from pinocal.model.robot import load_robot
    from pinocal.report.truth import record_truth_comparison
    from pinocal.workflows.pipeline import make_error_model

    data = _simulate(tmp_path, kind, extra=["--error-model", level])
    truth = json.loads(data.with_name("d.truth.json").read_text())["true_parameters"]
    code, record = _calibrate(tmp_path, kind, data, extra=["--error-model", level, "-q"])
    assert code == 0
    model = make_error_model(load_robot("ur5"), level)
    errors = record_truth_comparison(model, record, truth)["errors"]
    aligned = errors["identified"]["aligned"]["position_rms_mm"]
    assert aligned < errors["identified"]["absolute"]["position_rms_mm"]
    assert aligned < 0.2 * errors["nominal"]["aligned"]["position_rms_mm"]
    assert aligned < 2.0  # [mm] at 0.8 mm noise, 12 x 2 measurements
