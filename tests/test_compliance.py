"""Joint compliance under gravity (issue 22): torques, Jacobians, recovery, compensation."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from pinocal.compliance import (
    compensate,
    compliance_of,
    compliance_record,
    deflect,
    load_compliance,
    predict_poses,
)
from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.fit.identifiability import analyse, consistent_problem
from pinocal.fit.problem import Problem
from pinocal.fit.solvers import calibrate
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.error_models.compliance import CompliantErrorModel, Payload, gravity_torques
from pinocal.model.kinematics import Kinematics
from pinocal.model.robot import _read_urdf, load_robot
from pinocal.observations.measurements import Measurements
from pinocal.simulation.camera import sample_reference_configurations
from pinocal.simulation.compliance import inject_compliance
from pinocal.simulation.sensors import default_tracker

PAYLOAD = Payload(2.0, (0.03, -0.02, 0.08))  # off every wrist axis: each wrist joint is loaded
ROBOTS: dict[str, object] = {}


def _robot(name: str):  # noqa: ANN202
    if name not in ROBOTS:
        ROBOTS[name] = load_robot(name)
    return ROBOTS[name]


def _model(name: str, payload: Payload | None = PAYLOAD) -> CompliantErrorModel:
    return CompliantErrorModel(GenericErrorModel(_robot(name)), payload)


@pytest.mark.parametrize("name", ["ur10", "panda"])
def test_reduced_model_gravity_is_the_full_models_at_the_locked_neutral(name):
    """panda's fingers are locked: their mass is merged into the hand by buildReducedModel."""
    robot = _robot(name)
    full = _read_urdf(robot.urdf)
    rng = np.random.default_rng(0)
    qs = rng.uniform(-1.5, 1.5, (10, robot.model.nq))
    full_qs = np.tile(pin.neutral(full), (len(qs), 1))
    for j, joint in enumerate(robot.joint_names):
        full_qs[:, full.joints[full.getJointId(joint)].idx_q] = qs[:, j]
    chain = [full.joints[full.getJointId(joint)].idx_v for joint in robot.joint_names]
    expected = gravity_torques(full, full_qs)[:, chain]
    assert np.abs(gravity_torques(robot.model, qs) - expected).max() < 1e-12
    assert np.abs(expected).max() > 10.0  # N m: the arm is loaded


def test_payload_adds_the_torques_of_its_weight():
    """τ_payload = J_com^T (m g), J_com the payload point's world-aligned linear Jacobian (the
    torque gravity exerts on the joints: minus the torque that holds the payload)."""
    robot = _robot("panda")
    bare, loaded = _model("panda", None), _model("panda")
    q = np.random.default_rng(1).uniform(-1.0, 1.0, robot.model.nq)
    model = robot.model.copy()
    frame = model.frames[robot.camera_frame_id]
    placement = frame.placement * pin.SE3(np.eye(3), np.array(PAYLOAD.com))
    model.addFrame(pin.Frame("payload", frame.parentJoint, placement, pin.FrameType.OP_FRAME))
    data = model.createData()
    J = pin.computeFrameJacobian(model, data, q, model.nframes - 1, pin.LOCAL_WORLD_ALIGNED)
    expected = J[:3].T @ (PAYLOAD.mass * np.array([0.0, 0.0, -9.81]))
    added = loaded.gravity_torques([q])[0] - bare.gravity_torques([q])[0]
    assert np.abs(added - expected).max() < 1e-12


def test_the_callers_model_is_not_changed():
    robot = _robot("ur10")
    masses = [i.mass for i in robot.model.inertias]
    model = _model("ur10", Payload(5.0, (0.0, 0.0, 0.1)))
    model.apply(model.zeros())
    assert [i.mass for i in robot.model.inertias] == masses
    assert len(model.names) == model.geometric.size + 6
    assert model.units[-1] == "rad/(N m)" and model.names[-1] == "wrist_3_joint.compliance"


def _random_parameters(model: CompliantErrorModel, rng: np.random.Generator) -> np.ndarray:
    return np.r_[
        rng.normal(0.0, 1e-3, model.n_geometric), rng.uniform(1e-5, 1e-4, len(model.joints))
    ]


@pytest.mark.parametrize("name", ["ur10", "panda"])
def test_pose_jacobian_matches_central_differences(name):
    """LOCAL pose Jacobian, geometric and compliance columns, against central differences.

    Steps: 1e-6 on the geometric parameters [m, rad], 1e-8 rad/(N m) on the compliances (a
    deflection step of ~1e-6 rad under ~100 N m), so both truncation errors are ~1e-10.
    """
    model = _model(name)
    rng = np.random.default_rng(2)
    p = _random_parameters(model, rng)
    qs = rng.uniform(-1.5, 1.5, (6, model.robot.model.nq))
    kin = Kinematics(model)
    poses, J = kin.poses_and_jacobians(p, qs)
    assert np.abs(poses.homogeneous - kin.poses(p, qs).homogeneous).max() < 1e-14
    worst = 0.0
    for k in range(model.size):
        h = 1e-6 if k < model.n_geometric else 1e-8
        e = np.zeros(model.size)
        e[k] = h
        plus, minus = kin.poses(p + e, qs), kin.poses(p - e, qs)
        fd = np.array(
            [
                (pin.log6(T.actInv(a)).vector - pin.log6(T.actInv(b)).vector) / (2 * h)
                for T, a, b in zip(poses, plus, minus, strict=True)
            ]
        )
        worst = max(worst, np.abs(J[:, :, k] - fd).max() / max(1.0, np.abs(fd).max()))
    print(f"{name}: largest relative difference to central differences {worst:.2g}")
    assert worst < 1e-7
    columns = [0, 7, model.n_geometric + 1, model.size - 1]  # a subset, as a fit asks
    assert np.array_equal(kin.poses_and_jacobians(p, qs, columns)[1], J[:, :, columns])


def test_a_compliant_model_refuses_the_numba_engine():
    with pytest.raises(InvalidInput, match="does not support compliance"):
        Kinematics(_model("ur10"), "numba")
    assert Kinematics(_model("ur10"), "auto").engine == "pinocchio"


def test_deflection_is_the_compliance_times_the_torque():
    model = _model("ur10")
    rng = np.random.default_rng(3)
    p, qs = _random_parameters(model, rng), rng.uniform(-1, 1, (4, 6))
    c = p[model.n_geometric :]
    assert np.allclose(model.deflect(p, qs) - qs, c * model.gravity_torques(qs), atol=1e-16)
    # The geometric robot at the deflected configurations is the compliant model's pose.
    geometric = Kinematics(model.geometric).poses(p[: model.n_geometric], model.deflect(p, qs))
    assert np.allclose(Kinematics(model).poses(p, qs).homogeneous, geometric.homogeneous)


def _simulate(model, p_true, kind, n, rng, frame):  # noqa: ANN001, ANN202
    """Noise-free measurements of the compliant truth at n configurations."""
    qs = sample_reference_configurations(model.robot, n, rng)
    poses = Kinematics(model).poses(p_true, qs)
    if kind == "tool-in-tracker":
        T = np.array([frame.actInv(oMt).homogeneous for oMt in poses])  # wMf
    else:
        T = np.array([oMt.actInv(frame).homogeneous for oMt in poses])  # tMc
    return Measurements(qs, T, np.ones(n, dtype=int), model.robot.joint_names)


def _problem(model, measurements, kind):  # noqa: ANN001, ANN202
    return Problem(model, measurements, "plate", observation=kind)


def _free(model, kind, rng):  # noqa: ANN001, ANN202
    """The identifiable parameters at 40 configurations."""
    frame = default_tracker(model.robot, rng)
    probe = _simulate(model, model.zeros(), kind, 40, rng, frame)
    return analyse(consistent_problem(_problem(model, probe, kind)))


@pytest.mark.parametrize(
    ("name", "kind"), [("ur10", "tool-in-tracker"), ("panda", "target-in-camera")]
)
def test_noise_free_recovery_of_geometry_and_compliance(name, kind):
    """Truth: geometric errors on the identifiable set, ~1 mrad RMS deflection per joint."""
    model, rng = _model(name), np.random.default_rng(4)
    ident = _free(model, kind, rng)
    p_geometric = rng.normal(0.0, 1.0, model.n_geometric) * np.where(
        np.array(model.units[: model.n_geometric]) == "m", 1e-3, np.deg2rad(0.2)
    )
    truth, p_true = inject_compliance(model.geometric, p_geometric, rng, 1.0, PAYLOAD)
    dropped = np.setdiff1d(np.arange(truth.size), ident.free)
    p_true[dropped] = 0.0
    frame = default_tracker(truth.robot, rng)
    data = _simulate(truth, p_true, kind, 40, rng, frame)
    problem = _problem(truth, data, kind).with_free(ident.free)
    result = calibrate(problem, "lm")
    geometric_error = np.abs(result.parameters - p_true)[: truth.n_geometric].max()
    compliance_error = np.abs(result.parameters - p_true)[truth.n_geometric :].max()
    deflection = np.abs(truth.deflection(p_true, data.qs)).max()
    print(
        f"{name} {kind}: {len(ident.free)} of {truth.size} identified; largest deflection "
        f"{1e3 * deflection:.2f} mrad; recovery errors: geometric {geometric_error:.2g} [m, rad], "
        f"compliance {compliance_error:.2g} rad/(N m) (truth "
        f"{p_true[truth.n_geometric :].min():.2g}..{p_true[truth.n_geometric :].max():.2g})"
    )
    assert result.success
    assert geometric_error < 1e-9 and compliance_error < 1e-9
    assert compliance_error < 1e-6 * np.abs(p_true[truth.n_geometric :]).max()
    fitted = problem.plate_pose(result.x)  # the tracker's pose, or the target's
    assert np.linalg.norm(pin.log6(fitted.actInv(frame)).vector) < 1e-9


@pytest.mark.parametrize("name", ["ur10", "panda"])
def test_a_joint_without_gravity_torque_is_not_identifiable(name):
    """The first axis of both arms is vertical: it carries no gravity torque."""
    model = _model(name)
    ident = _free(model, "tool-in-tracker", np.random.default_rng(5))
    first = f"{model.joints[0]}.compliance"
    assert first in ident.dropped, ident.summary()
    assert "no effect" in ident.reasons[first]
    others = {f"{joint}.compliance" for joint in model.joints[1:]}
    assert others <= set(ident.identified), ident.summary()


def test_without_payload_the_unloaded_wrist_joints_are_not_identifiable():
    """ur10's wrist 2 and 3 carry no torque from its own links (their masses are on the axes)."""
    ident = _free(_model("ur10", None), "tool-in-tracker", np.random.default_rng(6))
    for joint in ("shoulder_pan_joint", "wrist_2_joint", "wrist_3_joint"):
        assert f"{joint}.compliance" in ident.dropped, ident.summary()


def test_compensation_reaches_the_geometric_targets(tmp_path):
    """Commands from compensate, sent to the simulated compliant arm, reach the poses that the
    geometric model gives at the targets (to 1e-9 m, rad); the fixed point to 1e-12."""
    geometric = GenericErrorModel(_robot("ur10"))
    rng = np.random.default_rng(7)
    p_geometric = rng.normal(0.0, 1e-3, geometric.size)
    truth, p_true = inject_compliance(geometric, p_geometric, rng, 2.0, PAYLOAD)
    compliance = compliance_of(truth, p_true)
    path = tmp_path / "calibration.json"
    path.write_text(json.dumps({"compliance": compliance_record(compliance, truth.robot)}))
    loaded = load_compliance(path)
    assert loaded == compliance
    robot, calibrated = truth.robot, truth.apply(p_true)  # nominal (torques), corrected geometry
    targets = sample_reference_configurations(robot, 30, rng)
    commands = compensate(robot, loaded, targets)
    reached = truth.deflect(p_true, commands)
    assert np.abs(reached - targets).max() < 1e-12
    wanted = Kinematics(geometric).poses(p_geometric, targets)
    arm = Kinematics(truth).poses(p_true, commands)  # the deflected arm at the commands
    worst = max(
        np.linalg.norm(pin.log6(a.actInv(b)).vector) for a, b in zip(wanted, arm, strict=True)
    )
    uncompensated = Kinematics(truth).poses(p_true, targets)
    before = np.abs(uncompensated.translations - wanted.translations).max()
    print(f"compensated pose error {worst:.2g}; uncompensated {1e3 * before:.2f} mm")
    assert worst < 1e-9 and before > 1e-3
    # predict_poses: the calibrated geometry at the deflected readings, torques of the nominal.
    predicted = predict_poses(calibrated, loaded, commands, torques_of=robot)
    assert np.abs(predicted.homogeneous - arm.homogeneous).max() < 1e-12
    assert np.allclose(deflect(robot, loaded, commands), reached, atol=1e-15)


def test_a_compliance_of_another_robot_is_refused(tmp_path):
    model = _model("ur10")
    compliance = compliance_of(model, model.zeros())
    with pytest.raises(InvalidName, match="panda_joint1"):
        compensate(_robot("panda"), compliance, np.zeros((1, 7)))
    path = tmp_path / "c.json"
    path.write_text(json.dumps({"parameters": {}}))
    with pytest.raises(InvalidInput, match="no compliance block"):
        load_compliance(path)


def test_batched_costs_of_a_compliant_problem_are_its_costs():
    """Problem.costs (PSO's) of target-in-camera data: row by row, at the deflected arm."""
    model, rng = _model("ur10"), np.random.default_rng(8)
    p_true = _random_parameters(model, rng)
    data = _simulate(model, p_true, "target-in-camera", 8, rng, default_tracker(model.robot, rng))
    problem = _problem(model, data, "target-in-camera")
    xs = rng.normal(0.0, 1e-5, (3, problem.size))
    assert np.allclose(problem.costs(xs), [problem.cost(x) for x in xs], rtol=1e-12, atol=0)


def test_the_gravity_vector_is_the_models():
    """Upside down (a ceiling mount seen from its base): every torque changes sign."""
    qs = np.random.default_rng(10).uniform(-1.0, 1.0, (3, 6))
    down = _model("ur10").gravity_torques(qs)
    up = CompliantErrorModel(GenericErrorModel(_robot("ur10")), PAYLOAD, (0, 0, 9.81))
    assert np.allclose(up.gravity_torques(qs), -down, atol=1e-12)
    with pytest.raises(InvalidInput, match="gravity must be 3 finite numbers"):
        CompliantErrorModel(GenericErrorModel(_robot("ur10")), None, (0, 9.81))
