"""Goodness of fit: inconsistent data or a wrong noise assumption never give a corrected URDF."""

import csv
import json

import numpy as np
import pytest

from pinocal.cli import main
from pinocal.fit.goodness import P_FAIL, SCALE_FAIL, assess, estimate_noise
from pinocal.fit.problem import Problem
from pinocal.fit.solvers import calibrate
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.robot import load_robot
from pinocal.observations.datafile import read_measurements
from pinocal.simulation.camera import NoiseModel

ROBOT = ["--robot", "ur5"]


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    """40 configurations x 3 repetitions of the UR5 (0.8 mm, 0.1 deg noise)."""
    path = tmp_path_factory.mktemp("goodness") / "data.csv"
    args = ["simulate", *ROBOT, "--n-poses", "40", "--repetitions", "3", "--seed", "1"]
    assert main([*args, "--out", str(path)]) == 0
    return path


def _calibrate(data, out, *extra):
    return main(["calibrate", *ROBOT, "--data", str(data), "--out", str(out), "-q", *extra])


def _frozen(data, path):
    """The file with every row's joints those of the first row (a logger that froze)."""
    rows = list(csv.reader(data.open()))
    joints = [i for i, name in enumerate(rows[0]) if name in load_robot("ur5").joint_names]
    body = [[rows[1][i] if i in joints else v for i, v in enumerate(r)] for r in rows[1:]]
    with path.open("w", newline="") as f:
        csv.writer(f).writerows([rows[0], *body])
    return path


def _error_lines(err):
    return [line for line in err.splitlines() if line.startswith("pinocal calibrate: error:")]


def test_frozen_logger_gives_one_message_and_no_urdf(tmp_path, data, capsys):
    out = tmp_path / "out"
    assert _calibrate(_frozen(data, tmp_path / "frozen.csv"), out) in (1, 2)
    err = capsys.readouterr().err
    assert len(_error_lines(err)) == 1 and "Traceback" not in err
    assert not list(tmp_path.glob("out/*.urdf"))


def test_noise_assumed_ten_times_too_small_fails_naming_the_noise_first(tmp_path, data, capsys):
    out = tmp_path / "out"
    assert _calibrate(data, out, "--noise-mm", "0.08", "--noise-deg", "0.01") == 1
    err = capsys.readouterr().err
    assert len(_error_lines(err)) == 1 and "Traceback" not in err
    assert "1. the noise assumed too small" in err  # the repetitions' noise explains the residual
    assert "joint columns in the wrong order" in err and "Worst configurations" in err
    assert not list(out.glob("*.urdf"))
    goodness = json.loads((out / "calibration.json").read_text())["goodness_of_fit"]
    assert not goodness["passed"] and goodness["residual_scale"] > 5


def test_clean_fit_passes_estimates_the_noise_and_scales_errors_on_request(tmp_path, data):
    assert _calibrate(data, tmp_path / "a") == 0
    assert _calibrate(data, tmp_path / "b", "--scale-errors") == 0
    a = json.loads((tmp_path / "a" / "calibration.json").read_text())
    b = json.loads((tmp_path / "b" / "calibration.json").read_text())
    g = a["goodness_of_fit"]
    assert g["passed"] and g["p_value"] > 1e-4 and 0.7 < g["residual_scale"] < 1.3
    assert g["estimated_noise"]["sigma_position_mm"] == pytest.approx(0.8, rel=0.25)
    assert g["estimated_noise"]["sigma_angle_deg"] == pytest.approx(0.1, rel=0.25)
    assert list(tmp_path.glob("a/*.urdf"))
    scale = b["standard_errors_scaled_by"]
    assert scale == pytest.approx(g["residual_scale"])
    for name, value in a["standard_errors"].items():
        assert b["standard_errors"][name] == pytest.approx(value * scale, rel=1e-9)


def test_assess_thresholds_and_noise_estimate(data):
    robot = load_robot("ur5")
    measurements = read_measurements(data, robot)
    estimated = estimate_noise(Problem(GenericErrorModel(robot), measurements, "plate"))
    assert estimated.sigma_position == pytest.approx(0.8e-3, rel=0.25)
    model = GenericErrorModel(robot)
    problem = Problem(model, measurements, "plate", None, None, None)
    from pinocal.fit.identifiability import analyse, consistent_problem

    problem = problem.with_free(analyse(consistent_problem(problem)).free)
    x = calibrate(problem).x
    small = NoiseModel(0.08e-3, np.deg2rad(0.01))
    bad = assess(problem, x, small)
    assert not bad.passed and bad.p_value < P_FAIL and bad.residual_scale > SCALE_FAIL
    assert bad.causes()[0].startswith("the noise assumed too small")
    assert len(bad.worst) == 5 and bad.worst[0].noise_units >= bad.worst[-1].noise_units
    zero = assess(problem, x, NoiseModel(0.0, 0.0))  # nothing to test against
    assert zero.passed and np.isnan(zero.p_value)
