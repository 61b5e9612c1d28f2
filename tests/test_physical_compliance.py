"""Issue 26.3-6: compliance is physical (seen above the noise, >= 0, held under 2 SE), two
chains deflect, a large consistent noise is a warning, and the aligned view of a compliant level.
"""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
from conftest import pose_central_differences

from pinocal.fit import compliance as physical
from pinocal.fit.goodness import assess
from pinocal.fit.identifiability import analyse, consistent_problem
from pinocal.fit.noise import NoiseEstimate, sensor_class
from pinocal.fit.problem import Problem
from pinocal.fit.solvers import calibrate
from pinocal.fit.uncertainty import covariance
from pinocal.model.error_models import CompliantErrorModel, GenericErrorModel, Payload
from pinocal.model.kinematics import Kinematics
from pinocal.model.robot import load_robot
from pinocal.report.truth import record_truth_comparison
from pinocal.simulation.camera import NoiseModel, Plate
from pinocal.simulation.compliance import inject_compliance
from pinocal.simulation.sensors import default_tracker
from pinocal.workflows.pipeline import (
    make_error_model,
    place_plate,
    random_errors,
    simulate_dataset,
)

PAYLOAD = Payload(2.0, (0.03, -0.02, 0.08))
TRACKER = NoiseModel(5e-5, float(np.deg2rad(0.005)))


def _tracked(name: str, scale: float, seed: int, n: int = 30, noise: NoiseModel = TRACKER):  # noqa: ANN202
    rng = np.random.default_rng(seed)
    geometric = GenericErrorModel(load_robot(name))
    p = random_errors(geometric, rng, 1e-3, np.deg2rad(0.2))
    model, p_true = inject_compliance(geometric, p, rng, scale, PAYLOAD)
    plate = Plate(default_tracker(model.robot, rng))
    data = simulate_dataset(model, p_true, plate, n, 1, noise, rng, "tool-in-tracker")
    return model, p_true, data.measurements()


def test_two_chain_compliance_jacobian_matches_central_differences():
    """Both branches of TIAGo (head camera, board in the hand) deflect: the compliance columns
    of the camera's pose in the hand link against central differences."""
    robot = load_robot("tiago", "xtion_rgb_optical_frame", target_frame="arm_tool_link")
    model = CompliantErrorModel(GenericErrorModel(robot), PAYLOAD)
    kin = Kinematics(model)
    rng = np.random.default_rng(3)
    p = np.r_[rng.normal(0, 1e-3, model.n_geometric), rng.uniform(1e-4, 1e-3, len(model.joints))]
    qs = np.array([pin.randomConfiguration(robot.model) for _ in range(3)])
    _, J = kin.poses_and_jacobians(p, qs)
    fd = pose_central_differences(kin, p, qs, 1e-7)
    columns = list(model.compliance_columns)
    assert np.abs(J[:, :, columns]).max() > 1e-3  # the deflection is seen
    assert np.abs(J - fd).max() < 1e-6


def test_a_compliance_the_data_cannot_see_is_not_estimated():
    """ur5 without payload: wrist 1 carries tenths of a N m; at 5 mm noise no plausible
    compliance of it is seen (its reason names the torque span and lever arm)."""
    model, p_true, data = _tracked("ur5", 1.0, 0, noise=NoiseModel(5e-3, np.deg2rad(1.0)))
    bare = CompliantErrorModel(model.geometric)
    problem = Problem(bare, data, "plate", None, 1.0, None, "tool-in-tracker")
    free = analyse(consistent_problem(problem)).free
    kept, reasons = physical.visible(problem, free, NoiseModel(5e-3, np.deg2rad(1.0)))
    assert list(reasons) == ["wrist_1_joint.compliance"]
    assert "gravity torque spans" in reasons["wrist_1_joint.compliance"]
    assert "lever arm" in reasons["wrist_1_joint.compliance"]
    assert bare.names.index("shoulder_lift_joint.compliance") in kept


def test_a_negative_or_insignificant_compliance_is_held_and_a_signed_one_is_not():
    model, p_true, data = _tracked("ur10", 1.0, 1)
    problem = Problem(model, data, "plate", None, 1.0, None, "tool-in-tracker")
    problem = problem.with_free(analyse(consistent_problem(problem)).free)
    x = calibrate(problem, "lm").x
    unc = covariance(problem, x, TRACKER)
    assert physical.held(problem, x, unc) == {}  # the truth is compliant: all many SE
    k = problem.free.index(model.compliance_columns[1])  # shoulder_lift
    bad = x.copy()
    bad[k] = -3 * unc.standard_errors[k]
    held = physical.held(problem, bad, unc)
    assert list(held) == [model.names[model.compliance_columns[1]]]
    assert "negative" in held[model.names[model.compliance_columns[1]]]
    assert "bound active" in next(iter(held.values()))
    assert physical.held(problem, bad, unc, signed=True) == {}  # 3 SE from 0: kept
    bad[k] = 1.5 * unc.standard_errors[k]
    assert "under 2 standard errors" in next(iter(physical.held(problem, bad, unc).values()))


def test_physical_fit_holds_a_compliance_at_zero_where_the_truth_is_rigid():
    """A rigid truth, compliance estimated: every estimate is >= 0 or held, none below 2 SE."""
    rng = np.random.default_rng(4)
    geometric = GenericErrorModel(load_robot("ur10"))
    p = random_errors(geometric, rng, 1e-3, np.deg2rad(0.2))
    model = CompliantErrorModel(geometric, PAYLOAD)
    p_true = np.r_[p, np.zeros(len(model.joints))]
    plate = Plate(default_tracker(model.robot, rng))
    data = simulate_dataset(model, p_true, plate, 30, 1, TRACKER, rng, "tool-in-tracker")
    problem = Problem(model, data.measurements(), "plate", None, 1.0, None, "tool-in-tracker")
    from pinocal.fit.robust import RobustOptions

    free = analyse(consistent_problem(problem)).free
    fitted, reasons = physical.physical_fit(problem, free, TRACKER, RobustOptions("off"))
    assert fitted is not None  # rigid (the default): a fit whatever is held
    values = fitted.problem.parameters(fitted.result.x)
    unc = covariance(fitted.problem, fitted.result.x, TRACKER)
    for k, i in enumerate(fitted.problem.free):
        if i in model.compliance_columns:
            assert values[i] >= 2 * unc.standard_errors[k]
    assert reasons  # something was held (seed-fixed: a rigid truth gives noise-sized estimates)


def test_urdf_alone_is_farther_from_the_data_than_with_the_compliance():
    model, p_true, data = _tracked("ur10", 2.0, 2)
    problem = Problem(model, data, "plate", None, 1.0, None, "tool-in-tracker")
    free = [i for i in range(model.size) if i not in (0, 1, 2, 3, 4, 5)]
    problem = problem.with_free(free)
    x = calibrate(problem, "lm").x
    fit = physical.urdf_alone(problem, x)
    assert fit is not None
    assert fit["urdf_alone"]["position_rms_mm"] > 10 * fit["with_compliance"]["position_rms_mm"]
    words = physical.urdf_alone_words({"fit": fit})
    assert "URDF alone" in words and "pinocal compensate" in words and "predict_poses" in words


def test_a_large_consistent_noise_is_a_warning_naming_the_sensor():
    estimate = NoiseEstimate(NoiseModel(18e-3, np.deg2rad(2.8)), "estimated")
    assert estimate.plausible and estimate.large
    assert "consumer depth" in sensor_class(estimate.noise)
    assert "consumer depth" in estimate.warning()
    assert not NoiseEstimate(NoiseModel(80e-3, np.deg2rad(2.8)), "estimated").plausible
    assert NoiseEstimate(NoiseModel(1e-3, np.deg2rad(0.1)), "estimated").warning() is None
    assert "motion-capture" in sensor_class(NoiseModel(1e-4, 1e-4))


def test_a_fit_that_explains_nothing_is_refused_whatever_the_noise():
    """Frozen joints (every row the first configuration's) with the noise estimated: refused."""
    model, p_true, data = _tracked("ur10", 0.0, 3)
    geometric = model.geometric
    frozen = type(data)(np.tile(data.qs[:1], (len(data), 1)), data.tMc, data.repetitions)
    moving = Problem(geometric, data, "plate", None, 1.0, None, "tool-in-tracker")
    stuck = Problem(geometric, frozen, "plate", None, 1.0, None, "tool-in-tracker")
    for problem, passes in ((moving, True), (stuck, False)):
        problem = problem.with_free(())
        x = calibrate(problem, "lm").x
        from pinocal.fit.noise import residual_noise

        estimate = residual_noise(problem, x)
        g = assess(problem, x, estimate.noise, None, None, estimate)
        assert g.passed is passes, g.unexplained
    assert g.explains_nothing and "measured motion" in g.message()


def test_the_aligned_view_of_a_compliant_level_is_its_error_not_a_gauge():
    """Noise-free ur5 data of a generic truth with compliance, fitted by dh + compliance: the
    aligned view is then ~0 as the relative one (it read the truth's base misalignment, mm)."""
    rng = np.random.default_rng(0)
    robot = load_robot("ur5")
    geometric = GenericErrorModel(robot)
    dh = make_error_model(robot, "dh")
    p = dh.to_generic(random_errors(dh, rng, 1e-3, np.deg2rad(0.2)))  # in the dh span
    truth_model, p_true = inject_compliance(geometric, p, rng, 2.0)
    plate = place_plate(robot, rng)
    data = simulate_dataset(truth_model, p_true, plate, 40, 1, NoiseModel(0.0, 0.0), rng)
    model = make_error_model(robot, "dh", True)

    problem = Problem(model, data.measurements(), "plate", None, 1.0)
    free = analyse(consistent_problem(problem)).free
    problem = problem.with_free(free)
    x = calibrate(problem, "lm").x
    record = {
        "parameters": model.as_dict(problem.parameters(x)),
        "identified": [model.names[i] for i in free],
        "standard_errors": {},
    }
    truth = truth_model.as_dict(p_true)
    comparison = record_truth_comparison(model, record, truth)["errors"]["identified"]
    assert comparison["relative"]["position_rms_mm"] < 1e-6
    assert comparison["aligned"]["position_rms_mm"] < 1e-6


def test_two_chains_with_compliance_and_a_depth_camera_noise_exit_0(tmp_path, capsys, caplog):
    """TIAGo's head camera, a board in the hand, 15 mm / 1.5 deg noise and no noise flags:
    compliance on two chains is fitted (it exited 2), and the large estimated noise is a
    warning naming the sensor class (it exited 1)."""
    from pinocal.cli import main

    robot = ["--robot", "tiago", "--frame", "xtion_rgb_optical_frame"]
    robot += ["--target-frame", "arm_tool_link"]
    data = tmp_path / "data.csv"
    sim = ["simulate", *robot, "--target-offset", "0,0,0,1.619,0,-1.716", "--n-poses", "20"]
    sim += ["--repetitions", "1", "--noise-mm", "15", "--noise-deg", "1.5", "--seed", "2"]
    assert main([*sim, "--error-model", "offsets", "--out", str(data), "-q"]) == 0
    out = tmp_path / "out"
    cal = ["calibrate", *robot, "--data", str(data), "--error-model", "offsets"]
    assert main([*cal, "--compliance", "on", "--no-report", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    record = json.loads((out / "calibration.json").read_text())
    assert record["compliance"] is not None and record["noise"]["source"] == "estimated"
    assert record["noise"]["sigma_position_mm"] > 10.0
    assert "consumer depth" in record["goodness_of_fit"]["warning"]
    assert "see the warning above" in captured.out
    warned = [r for r in caplog.records if "noise estimated from the residual" in r.getMessage()]
    assert len(warned) == 1 and warned[0].levelname == "WARNING"


def test_signed_compliance_is_compliance_on():
    from pinocal.workflows.crossval import ComplianceOptions, choose

    robot = load_robot("ur5")
    rng = np.random.default_rng(0)
    options = ComplianceOptions("signed")
    kind = "target-in-camera"
    candidate, selection = choose(
        robot, None, kind, TRACKER, "dh", None, None, rng, compliance=options
    )
    assert candidate.compliance and selection is None
