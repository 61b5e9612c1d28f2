"""Robust loss: 5% gross errors (flipped target poses, lagging joints) barely move the fit."""

import csv
import dataclasses
import json

import numpy as np
import pinocchio as pin
import pytest

from pinocal.cli import main
from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.fit.identifiability import analyse, consistent_problem
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.robust import RobustOptions, loss_weights, robust_calibrate
from pinocal.fit.solvers import calibrate
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.robot import load_robot
from pinocal.observations.datafile import read_measurements
from pinocal.simulation.camera import NoiseModel
from pinocal.workflows.pipeline import held_out_errors, run_calibration

NOISE = NoiseModel()
FLIP = pin.SE3(pin.utils.rotate("z", np.pi), np.zeros(3))  # about the plate normal
BAD = [5, 17, 33]  # 5% of 60 configurations


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """60 calibration and 30 held-out configurations of the UR5, 2 repetitions."""
    path = tmp_path_factory.mktemp("robust") / "data.csv"
    args = ["simulate", "--robot", "ur5", "--n-poses", "60", "--repetitions", "2", "--seed", "4"]
    assert main([*args, "--holdout", "30", "--out", str(path)]) == 0
    return path, path.with_name("data.holdout.csv")


@pytest.fixture(scope="module")
def model():
    return GenericErrorModel(load_robot("ur5"))


def _corrupt(measurements, how):
    if how == "flips":
        tMc = measurements.tMc.copy()
        for k in BAD:
            tMc[k] = (pin.SE3(tMc[k]) * FLIP).homogeneous
        return dataclasses.replace(measurements, tMc=tMc)
    qs = measurements.qs.copy()
    qs[BAD] = measurements.qs[[k + 1 for k in BAD]]  # the neighbouring configuration's joints
    return dataclasses.replace(measurements, qs=qs)


def _held_out_mm(model, measurements, validation, loss):
    full = Problem(model, measurements, "plate", None, default_kw(NOISE), None)
    problem = full.with_free(analyse(consistent_problem(full)).free)
    fit = robust_calibrate(problem, NOISE, RobustOptions(loss))
    errors = held_out_errors(fit.problem, fit.result.x, validation)
    return errors["calibrated"]["position_rms_mm"], fit


@pytest.fixture(scope="module")
def plain_fits(files, model):
    """held-out RMS [mm] of the plain (loss off) fit, by corruption (None: the clean data);
    each computed once for the module, as the four loss x corruption cases share them."""
    clean, validation = (read_measurements(path, model.robot) for path in files)
    done: dict = {}

    def held_out(how):
        if how not in done:
            data = clean if how is None else _corrupt(clean, how)
            done[how] = _held_out_mm(model, data, validation, "off")[0]
        return done[how]

    return held_out


@pytest.mark.parametrize("how", ["flips", "neighbours"])
@pytest.mark.parametrize("loss", ["huber", "cauchy"])
def test_five_percent_gross_errors_keep_the_held_out_error(files, model, plain_fits, how, loss):
    robot = model.robot
    clean, validation = (read_measurements(path, robot) for path in files)
    reference = plain_fits(None)
    corrupted = _corrupt(clean, how)
    plain = plain_fits(how)
    robust, fit = _held_out_mm(model, corrupted, validation, loss)
    assert plain > 5 * reference  # the gross errors matter without the robust loss
    assert robust < 1.2 * reference
    flagged = {c for d in fit.downweighted for c in d.configurations}
    assert set(BAD) <= flagged
    if how == "flips":
        assert all("flipped" in d.reason for d in fit.downweighted if d.configurations[0] in BAD)


def test_robust_off_is_todays_fit_and_huber_leaves_clean_data_unchanged(files, model):
    clean, _ = (read_measurements(path, model.robot) for path in files)
    rng = np.random.default_rng(0)
    off = run_calibration(model, clean, "plate", "lm", NOISE, rng, robust=RobustOptions("off"))
    p0 = off.problem.p0
    full = Problem(model, clean, "plate", None, default_kw(NOISE), p0)
    today = calibrate(full.with_free(off.identifiability.free), "lm")  # no robust step at all
    np.testing.assert_allclose(off.result.x, today.x, rtol=0, atol=1e-9)
    assert off.problem.row_weights is None
    huber = run_calibration(model, clean, "plate", "lm", NOISE, rng, robust=RobustOptions("huber"))
    np.testing.assert_allclose(huber.result.x, today.x, rtol=0, atol=1e-9)
    assert huber.robust.downweighted == ()


def test_cli_lists_every_downweighted_measurement(tmp_path, files, capsys):
    data, _ = files
    flipped = tmp_path / "flipped.csv"
    rows = list(csv.reader(data.open()))
    head = rows[0]
    quat = [head.index(c) for c in ("qx", "qy", "qz", "qw")]
    for row in rows[1:]:
        if int(row[0]) in BAD:
            q = pin.Quaternion(*(float(row[i]) for i in (quat[3], *quat[:3])))  # w, x, y, z
            turned = q * pin.Quaternion(FLIP.rotation)
            row[quat[0]], row[quat[1]], row[quat[2]], row[quat[3]] = map(
                repr, (turned.x, turned.y, turned.z, turned.w)
            )
    with flipped.open("w", newline="") as f:
        csv.writer(f).writerows(rows)
    out = tmp_path / "out"
    assert main(["calibrate", "--robot", "ur5", "--data", str(flipped), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    record = json.loads((out / "calibration.json").read_text())
    assert record["robust"]["loss"] == "huber"  # the default
    listed = sorted(d["configuration"] for d in record["robust"]["downweighted"])
    assert listed == BAD
    assert "3 measurement(s) down-weighted" in text and "pose 17:" in text
    assert "Down-weighted measurements" in (out / "report.html").read_text()


def test_loss_weights_and_options():
    u = np.array([0.5, 3.0, 6.0])
    np.testing.assert_allclose(loss_weights("huber", u, 3.0), [1.0, 1.0, 0.5])
    np.testing.assert_allclose(loss_weights("cauchy", u, 3.0), [1 / (1 + 1 / 36), 0.5, 0.2])
    np.testing.assert_allclose(loss_weights("off", u, 3.0), 1.0)
    with pytest.raises(InvalidName, match="valid robust losss: off, huber, cauchy"):
        RobustOptions("l1")
    with pytest.raises(InvalidInput, match="positive number of noise units"):
        RobustOptions("huber", 0.0)
