"""Issue 19: identification at the noise, plausible estimates, estimated noise, leave-one-out,
joint readings past a limit, relabelled rows."""

from __future__ import annotations

import json
import logging

import numpy as np
import pinocchio as pin
import pytest

from pinocal.cli import main
from pinocal.exceptions import InvalidInput
from pinocal.fit.identifiability import analyse, consistent_problem
from pinocal.fit.loo import loo_errors
from pinocal.fit.noise import residual_noise
from pinocal.fit.precision import Tolerance, implausible, precise
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.relabelling import relabellings, repaired
from pinocal.fit.solvers import calibrate
from pinocal.fit.solvers.lm import LMOptions, solve_lm
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.robot import check_limits, joint_limits, load_robot
from pinocal.observations.measurements import Measurements
from pinocal.simulation.camera import NoiseModel
from pinocal.simulation.scenario import paper_scenario
from pinocal.workflows.pipeline import random_errors, simulate_dataset


def _tracker_data(robot_name: str, n: int, noise: NoiseModel, seed: int = 0):  # noqa: ANN202
    from pinocal.simulation.camera import Plate
    from pinocal.simulation.sensors import default_tracker

    robot = load_robot(robot_name)
    model = GenericErrorModel(robot)
    rng = np.random.default_rng(seed)
    p_true = random_errors(model, rng, 1e-3, np.deg2rad(0.2))
    plate = Plate(default_tracker(robot, rng))
    data = simulate_dataset(model, p_true, plate, n, 1, noise, rng, "tool-in-tracker")
    return model, data.measurements(), p_true


def test_a_near_gauge_is_dropped_with_its_standard_error_and_partner(tmp_path):
    data = tmp_path / "so.csv"
    sim = ["simulate", "--robot", "so101", "--n-poses", "30", "--repetitions", "3"]
    assert main([*sim, "--seed", "1", "--out", str(data), "--quiet"]) == 0
    out = tmp_path / "cal"
    argv = ["calibrate", "--robot", "so101", "--data", str(data), "--out", str(out)]
    argv += ["--error-model", "generic", "--no-report", "--quiet"]
    assert main(argv) == 0
    record = json.loads((out / "calibration.json").read_text())
    # shoulder tx and ty form one redundant group with the fixed frame; which the pivoting keeps
    # is a tie decided by rounding: the near-gauge one (tx, ~100 m standard error) is dropped
    # with its standard error and partner (the words: tests/test_path.py), or not picked at all
    reason = record["dropped"]["shoulder_lift.tx"]
    estimated = {r["name"] for r in record["parameter_table"]}
    assert "shoulder_lift.tx" not in estimated
    assert "combination" in reason or ("standard error" in reason and "fixed frame" in reason)
    assert record["fit"]["nit"] < 30  # no creeping along the valley
    arm = [r for r in record["parameter_table"] if "_mount." not in r["name"]]
    assert max(abs(r["estimate"]) for r in arm if r["unit"] == "m") < 0.03
    assert record["predicted_error"]["workspace"]["position_rms_mm"] < 5.0


def test_the_paper_case_keeps_22_of_24_at_its_noise():
    scenario = paper_scenario()
    from pinocal.simulation.camera import sample_calibration_configurations, simulate_measurements

    rng = np.random.default_rng(0)
    model = scenario.error_model
    qs = sample_calibration_configurations(model.robot, scenario.plate, 40, rng)
    m = simulate_measurements(model.apply(scenario.p_true), scenario.plate, qs, rng, scenario.noise)
    full = Problem(model, m, "adjacent", k_w=default_kw(scenario.noise))
    ident = analyse(consistent_problem(full))
    kept = precise(consistent_problem(full), ident.free, scenario.noise, Tolerance())
    assert len(ident.free) == len(kept.free) == 22 == model.size - 2


def test_implausible_estimates_are_named_but_not_the_mount():
    tol = Tolerance(5e-3, np.deg2rad(0.5))
    names, units = ["j.tx", "j.rz", "tool_mount.rz"], ["m", "rad", "rad"]
    bad = implausible(names, units, np.array([0.254, 1e-3, 2.0]), np.full(3, 1e-4), tol, names[2:])
    assert set(bad) == {"j.tx"} and "estimate" in bad["j.tx"]
    bad = implausible(names, units, np.zeros(3), np.array([144.0, 1e-4, 1e-4]), tol, names[2:])
    assert set(bad) == {"j.tx"} and "standard error" in bad["j.tx"]


def test_noise_is_estimated_from_the_residual():
    truth = NoiseModel(2e-3, np.deg2rad(0.3))
    model, m, _ = _tracker_data("ur5", 80, truth)
    full = Problem(model, m, "plate", None, default_kw(truth), None, "tool-in-tracker")
    problem = full.with_free(analyse(consistent_problem(full)).free)
    x = calibrate(problem, "lm").x
    estimate = residual_noise(problem, x).noise
    assert estimate.sigma_position == pytest.approx(truth.sigma_position, rel=0.15)
    assert estimate.sigma_angle == pytest.approx(truth.sigma_angle, rel=0.15)
    robust = residual_noise(problem, x, robust=True).noise  # the median row
    assert robust.sigma_position == pytest.approx(truth.sigma_position, rel=0.25)


def test_calibrate_estimates_an_unknown_noise_and_says_so(tmp_path):
    data = tmp_path / "d.csv"
    sim = ["simulate", "--robot", "ur5", "--observation", "tool-in-tracker", "--n-poses", "40"]
    sim += ["--repetitions", "1", "--noise-mm", "3", "--noise-deg", "0.3", "--quiet"]
    assert main([*sim, "--out", str(data)]) == 0
    out = tmp_path / "cal"
    argv = ["calibrate", "--robot", "ur5", "--observation", "tool-in-tracker", "--data", str(data)]
    assert main([*argv, "--out", str(out), "--no-report", "--quiet"]) == 0
    record = json.loads((out / "calibration.json").read_text())
    assert record["noise"]["source"] == "estimated"
    assert 2.0 < record["noise"]["sigma_position_mm"] < 4.0
    assert "corrected_urdf" in record
    # the default noise (0.8 mm) given as a fact refuses the same data
    given = tmp_path / "given"
    assert main([*argv, "--out", str(given), "--noise-mm", "0.8", "--no-report", "-q"]) == 1


def test_leave_one_out_matches_a_refit():
    noise = NoiseModel(1e-3, np.deg2rad(0.1))
    model, m, _ = _tracker_data("ur5", 30, noise, seed=2)
    full = Problem(model, m, "plate", None, default_kw(noise), None, "tool-in-tracker")
    problem = full.with_free(analyse(consistent_problem(full)).free)
    x = calibrate(problem, "lm").x
    predicted = loo_errors(problem, x)
    for k in (0, 7):
        rest = np.setdiff1d(np.arange(len(m)), [k])
        sub = Problem(
            model, m.subset(rest), "plate", problem.free, problem.k_w, None, "tool-in-tracker"
        )
        y = solve_lm(sub, x, LMOptions()).x
        left = Problem(
            model,
            m.subset([k, rest[0]]),
            "plate",
            problem.free,
            problem.k_w,
            None,
            "tool-in-tracker",
        )
        nuisance = sub.nuisance(y)
        poses = left.kinematics.poses(sub.parameters(y), left.measurements.qs)
        actual = left.kind.errors(poses, nuisance)[0]
        assert np.linalg.norm(predicted[k] - actual) < 0.05 * np.linalg.norm(actual)


def test_readings_a_little_past_a_limit_warn_and_far_past_refuse(caplog):
    robot = load_robot("ur5")
    low, high = joint_limits(robot)
    q = np.zeros((2, robot.model.nv))
    q[1, 1] = high[1] + 0.01  # 0.6 deg past
    with caplog.at_level(logging.WARNING):
        check_limits(robot, q, ["line 2", "line 3"])
    assert robot.joint_names[1] in caplog.text and "line 3" in caplog.text
    q[1, 1] = high[1] + 1.0
    with pytest.raises(InvalidInput, match="degrees instead of radians"):
        check_limits(robot, q, ["line 2", "line 3"])
    with pytest.raises(InvalidInput, match="outside the URDF limits"):
        check_limits(robot, np.rad2deg(np.full((1, robot.model.nv), 1.5)), ["line 2"])


def test_relabelled_rows_are_clustered_and_repaired():
    noise = NoiseModel(0.5e-3, np.deg2rad(0.05))
    model, m, _ = _tracker_data("ur5", 40, noise, seed=3)
    flip = pin.SE3(pin.utils.rotate("z", np.pi), np.array([0.05, 0.0, 0.0]))
    rows = [3, 11, 12, 30]
    tMc = m.tMc.copy()
    for k in rows:
        tMc[k] = tMc[k] @ flip.homogeneous
    flipped = Measurements(m.qs, tMc, m.repetitions, m.joint_names)
    from pinocal.fit.robust import RobustOptions, configuration_weights, robust_calibrate

    full = Problem(model, flipped, "plate", None, default_kw(noise), None, "tool-in-tracker")
    problem = full.with_free(analyse(consistent_problem(full)).free)
    fitted = robust_calibrate(problem, noise, RobustOptions("cauchy"), "lm")
    outliers = configuration_weights(fitted.problem) < 0.5
    clusters = relabellings(fitted.problem, fitted.result.x, outliers)
    assert len(clusters) == 1 and list(clusters[0].rows) == rows
    assert clusters[0].angle_deg == pytest.approx(180.0, abs=1.0)
    fixed = repaired(flipped, clusters)
    assert np.allclose(fixed.tMc[rows][:, :3, 3], m.tMc[rows][:, :3, 3], atol=5e-3)


def test_a_large_zero_offset_the_data_determine_is_kept():
    """8 deg on a joint's zero at 1.6 deg SE (5 SE from zero) is a real offset, not a near
    gauge; the same value at 2 deg SE (4 SE) or a 254 mm link length determined to 0.1 mm
    is still refused, and so is a zero offset beyond half a turn."""
    names = ["arm_2_joint.offset", "arm_3_joint.offset", "arm_4_joint.tx", "arm_5_joint.offset"]
    units = ["rad", "rad", "m", "rad"]
    tol = Tolerance()  # 5 mm, 0.5 deg: the bound is 5 deg, 50 mm
    values = np.array([np.deg2rad(8.0), np.deg2rad(8.0), 0.254, np.deg2rad(200.0)])
    errors = np.array([np.deg2rad(1.6), np.deg2rad(2.0), 1e-4, np.deg2rad(1.0)])
    offsets = [names[0], names[1], names[3]]
    bad = implausible(names, units, values, errors, tol, (), None, offsets)
    assert set(bad) == {"arm_3_joint.offset", "arm_4_joint.tx", "arm_5_joint.offset"}
    assert "estimate 8 deg beyond 5 deg" in bad["arm_3_joint.offset"]
