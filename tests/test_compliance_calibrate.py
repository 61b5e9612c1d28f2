"""Joint compliance in calibrate (issue 22): the ladder's choice, units, the CLI, its record."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pinocal.exceptions import InvalidInput
from pinocal.fit.precision import Tolerance, limits
from pinocal.fit.prior import uniform_prior
from pinocal.fit.problem import Problem
from pinocal.fit.solvers.pso import PSOOptions, unit_scale
from pinocal.model.error_models import CompliantErrorModel, GenericErrorModel, Payload
from pinocal.model.robot import load_robot
from pinocal.simulation.camera import NoiseModel, Plate
from pinocal.simulation.compliance import inject_compliance
from pinocal.simulation.sensors import default_tracker
from pinocal.workflows.crossval import ComplianceOptions, choose
from pinocal.workflows.pipeline import random_errors, simulate_dataset

PAYLOAD = Payload(2.0, (0.03, -0.02, 0.08))
NOISE = NoiseModel(5e-5, float(np.deg2rad(0.005)))  # 0.05 mm, 0.005 deg: a laser tracker


def _data(scale: float, seed: int, n: int = 30):  # noqa: ANN202
    """ur10 tool-in-tracker data of a geometric truth, with compliance of ``scale`` mrad."""
    rng = np.random.default_rng(seed)
    geometric = GenericErrorModel(load_robot("ur10"))
    p = random_errors(geometric, rng, 1e-3, np.deg2rad(0.2))
    model, p_true = inject_compliance(geometric, p, rng, scale, PAYLOAD)
    plate = Plate(default_tracker(model.robot, rng))
    data = simulate_dataset(model, p_true, plate, n, 1, NOISE, rng, "tool-in-tracker")
    return model, p_true, data.measurements()


def _choose(measurements, robot):  # noqa: ANN001, ANN202
    options = ComplianceOptions("auto", PAYLOAD)
    rng = np.random.default_rng(0)
    return choose(
        robot, measurements, "tool-in-tracker", NOISE, "auto", None, None, rng, compliance=options
    )


def test_a_stiff_arm_keeps_its_geometric_model():
    """Compliance truth zero: the compliance rung is scored and not taken (the 2 % rule), or
    has no rung at all, every joint's estimate negative or under 2 SE and held at 0 (issue 26)."""
    model, _, measurements = _data(0.0, 11)
    candidate, selection = _choose(measurements, model.robot)
    assert selection is not None
    rows = [row.candidate for row in selection.rows]
    assert not candidate.compliance, selection.reason
    if any(c.compliance for c in rows):
        assert "Joint compliance under gravity: not taken" in selection.reason
    print(selection.reason)


def test_a_compliant_arm_gets_compliance_and_the_reason_says_why():
    model, _, measurements = _data(1.0, 12)
    candidate, selection = _choose(measurements, model.robot)
    assert candidate.compliance, selection.reason
    assert "Joint compliance under gravity: taken" in selection.reason
    record = selection.as_dict()
    assert record["chosen_compliance"] is True
    assert any(row["compliance"] for row in record["rows"])


def test_compliance_tolerance_is_the_angle_at_each_joints_largest_torque():
    model, p_true, measurements = _data(1.0, 13, n=10)
    problem = Problem(model, measurements, "plate", observation="tool-in-tracker")
    tolerance = Tolerance()
    out = limits(tolerance, problem)
    torques = np.abs(model.gravity_torques(measurements.qs)).max(axis=0)
    columns = list(model.compliance_columns)
    assert np.allclose(out[columns][1:], tolerance.angle / torques[1:], rtol=1e-12)
    geometric = np.array(model.units[: model.n_geometric])
    assert np.all(out[: model.n_geometric][geometric == "m"] == tolerance.length)
    # A uniform prior holds no compliance; PSO scales a compliance by 1e-6 rad/(N m).
    prior = uniform_prior(model, 1e-3, 1e-3, 1e-4)
    assert prior is not None and np.all(np.isinf(prior.sigmas[columns]))
    free = problem.with_free(tuple(columns))
    assert np.all(unit_scale(free, PSOOptions())[: len(columns)] == 1e-6)


@pytest.fixture(scope="module")
def compliant_run(tmp_path_factory):  # noqa: ANN001, ANN201
    """simulate --compliance FILE --payload-kg, then calibrate --compliance on --truth."""
    from pinocal.cli import main

    folder = tmp_path_factory.mktemp("compliant")
    robot = load_robot("ur10")
    values = dict(zip(robot.joint_names, [0.0, 1.5e-5, 4e-5, 2e-4, 5e-4, 1e-3], strict=True))
    (folder / "c.json").write_text(json.dumps(values))
    payload = ["--payload-kg", "2", "--payload-com", "0.03,-0.02,0.08"]
    common = ["--robot", "ur10", "--observation", "tool-in-tracker", "--seed", "3", "-q"]
    noise = ["--noise-mm", "0.05", "--noise-deg", "0.005"]
    data = folder / "d.csv"
    argv = ["simulate", *common, *noise, "--n-poses", "40", "--repetitions", "1"]
    assert main([*argv, "--compliance", str(folder / "c.json"), *payload, "--out", str(data)]) == 0
    out = folder / "cal"
    argv = ["calibrate", *common, *noise, *payload, "--data", str(data), "--out", str(out)]
    argv += ["--error-model", "generic", "--compliance", "on"]
    assert main([*argv, "--truth", str(folder / "d.truth.json")]) == 0
    return folder, values, json.loads((out / "calibration.json").read_text())


def test_calibration_json_carries_the_compliance_with_its_units(compliant_run):
    import jsonschema

    from pinocal.report.schema import calibration_schema

    folder, values, record = compliant_run
    jsonschema.validate(record, calibration_schema())
    truth = json.loads((folder / "d.truth.json").read_text())
    assert truth["compliance"]["joints"]["elbow_joint"]["value"] == values["elbow_joint"]
    block = record["compliance"]
    assert block["gravity"] == [0.0, 0.0, -9.81]
    assert block["payload"] == {"mass": 2.0, "com": [0.03, -0.02, 0.08], "frame": "tool0"}
    first = block["joints"]["shoulder_pan_joint"]  # vertical: no torque, not estimated
    assert first["estimated"] is False and first["standard_error"] is None
    assert "shoulder_pan_joint.compliance" in record["dropped"]
    for name in list(values)[1:]:
        entry = block["joints"][name]
        assert entry["unit"] == "rad/(N m)" and entry["estimated"]
        z = (entry["value"] - values[name]) / entry["standard_error"]
        assert abs(z) < 4.0, (name, entry, values[name])
    assert record["units"]["parameters"]["elbow_joint.compliance"] == "rad/(N m)"
    deflection = block["deflection"]
    assert len(deflection["per_configuration"]) == 40
    assert 0.1 < deflection["position_max_mm"] < 50.0  # mm: the arm does bend
    names = [row["name"] for row in record["truth_comparison"]["parameters"]]
    assert "elbow_joint.compliance" in names
    aligned = record["truth_comparison"]["errors"]["identified"]["aligned"]
    assert aligned["position_rms_mm"] < 0.2  # the noise is 0.05 mm


def test_report_shows_the_deflection_per_configuration(compliant_run):
    folder, _, _ = compliant_run
    text = (folder / "cal" / "report.html").read_text()
    assert "Joint compliance under gravity" in text
    assert "µrad/(N m)" in text and "Deflection of the measured frame" in text
    assert "The corrected URDF alone is" in text and "pinocal compensate" in text


def test_the_record_says_how_far_the_urdf_alone_is_from_the_data(compliant_run):
    """Issue 26.3: the corrected URDF alone against its training data, and with the compliance
    applied (what compensate / predict_poses reach); the truth's compliance is positive, so no
    joint is held by the bound."""
    _, _, record = compliant_run
    fit = record["compliance"]["fit"]
    assert fit["urdf_alone"]["position_rms_mm"] > 5 * fit["with_compliance"]["position_rms_mm"]
    assert not any("negative" in why for why in record["compliance"]["held"].values())


def test_simulate_refuses_a_payload_without_compliance_and_a_foreign_joint(tmp_path, capsys):
    from pinocal.cli import main

    base = ["simulate", "--robot", "ur10", "--observation", "tool-in-tracker", "--force"]
    base += ["--out", str(tmp_path / "d.csv"), "-q"]
    assert main([*base, "--payload-kg", "2"]) == 2
    assert "--payload-kg needs --compliance-scale or --compliance" in capsys.readouterr().err
    (tmp_path / "c.json").write_text(json.dumps({"panda_joint1": 1e-5}))
    assert main([*base, "--compliance", str(tmp_path / "c.json")]) == 2
    assert "panda_joint1" in capsys.readouterr().err


def test_a_geometric_fit_of_a_compliant_truth_says_it_is_not_compared(compliant_run, caplog):
    from pinocal.jobs.options import read_truth

    folder, _, _ = compliant_run
    names = GenericErrorModel(load_robot("ur10")).names
    truth = read_truth(folder / "d.truth.json", names)
    assert truth is not None and not any(name.endswith(".compliance") for name in truth)
    assert "joint compliance (6 joints) is not compared" in caplog.text


def test_compensate_cli_on_the_simulated_arm_reaches_the_commanded_poses(compliant_run):
    """Targets at new configurations; the true (bent) arm at ``pinocal compensate``'s commands
    is where the calibration says the targets are, in the tracker's frame, within the noise
    (0.05 mm per axis); left uncompensated it is off by the deflection (mm)."""
    from pinocal.cli import main
    from pinocal.io import pose_from_record
    from pinocal.model.kinematics import Kinematics
    from pinocal.plan.planfile import format_plan
    from pinocal.simulation.camera import sample_reference_configurations

    folder, _, record = compliant_run
    truth = json.loads((folder / "d.truth.json").read_text())
    robot = load_robot("ur10")
    targets = sample_reference_configurations(robot, 20, np.random.default_rng(14))
    (folder / "targets.csv").write_text(format_plan(robot, targets))
    argv = ["compensate", "--robot", "ur10", "--calibration", str(folder / "cal/calibration.json")]
    argv += ["--in", str(folder / "targets.csv"), "--out", str(folder / "commands.csv"), "-q"]
    assert main(argv) == 0
    lines = (folder / "commands.csv").read_text().splitlines()[1:]
    commands = np.array([[float(v) for v in line.split(",")[1:]] for line in lines])
    geometric = GenericErrorModel(robot)
    fitted = {k: v for k, v in record["parameters"].items() if k in geometric.names}
    wanted = Kinematics(geometric).poses(geometric.vector(fitted), targets)
    true_model = CompliantErrorModel(geometric, PAYLOAD)
    arm = Kinematics(true_model)
    p_true = true_model.vector(truth["true_parameters"])
    oMw_fit = pose_from_record(record["fixed_frame_pose"])
    oMw_true = pose_from_record(truth["fixed_frame_pose"])

    def gap(poses) -> float:  # noqa: ANN001
        """RMS position difference in the tracker frame [m]."""
        d = [
            oMw_true.actInv(a).translation - oMw_fit.actInv(b).translation
            for a, b in zip(poses, wanted, strict=True)
        ]
        return float(np.sqrt(np.mean(np.sum(np.square(d), axis=1))))

    reached, bent = gap(arm.poses(p_true, commands)), gap(arm.poses(p_true, targets))
    print(f"compensated {1e3 * reached:.4f} mm, uncompensated {1e3 * bent:.3f} mm RMS")
    assert reached < np.sqrt(3) * 5e-5 < 1e-3 < bent


def test_held_out_sessions_score_the_compliance_rungs_and_off_leaves_them_out():
    """--select-on: the compliance rungs are judged on the session like the geometric ones."""
    model, _, measurements = _data(1.0, 15, n=25)
    _, _, session = _data(1.0, 15, n=50)  # the same arm (seed), other configurations
    session = session.subset(np.arange(25, 50))
    rng, robot = np.random.default_rng(0), model.robot

    def pick(mode: str):  # noqa: ANN202
        options = ComplianceOptions(mode, PAYLOAD)
        return choose(
            robot,
            measurements,
            "tool-in-tracker",
            NOISE,
            "auto",
            None,
            None,
            rng,
            compliance=options,
            select_on=[("session", session)],
        )

    candidate, selection = pick("auto")
    assert candidate.compliance and selection.protocol == "validate", selection.reason
    assert all("session" in row.sessions for row in selection.rows)
    off, table = pick("off")
    assert not off.compliance and not any(row.candidate.compliance for row in table.rows)
    with pytest.raises(InvalidInput, match="compliance must be one of auto, on, off"):
        ComplianceOptions("yes")


def test_viewer_draws_the_calibrated_arm_bent_by_gravity(compliant_run):
    """The scene's identified and true arms are at q + c * tau_g(q): their measured frames agree
    to the noise, while the unbent truth is off by the deflection."""
    from dataclasses import replace

    from pinocal.report.viewer import error_vectors, scene_from_calibration

    _, _, record = compliant_run
    scene = scene_from_calibration(record)
    assert set(scene.bent) == {"identified", "true"} and "bent by gravity" in scene.note
    qs = scene.calibration_qs
    assert np.abs(scene.seen("identified", qs) - qs).max() > 1e-4  # rad: it bends
    bent = np.linalg.norm(error_vectors(scene)["identified"], axis=1)
    rigid = replace(scene, bent={"identified": scene.bent["identified"]})  # truth unbent
    unbent = np.linalg.norm(error_vectors(rigid)["identified"], axis=1)
    print(
        f"viewer: identified vs true {1e3 * bent.max():.3f} mm; vs unbent {1e3 * unbent.max():.2f}"
    )
    assert bent.max() < 3e-4 < 1e-3 < unbent.max()
