"""The ROS loop's logic without ROS: plan order, settle, time matching, rows and resume, the
capture loop and its faults on a virtual-time simulated arm, geometric compensation."""

from __future__ import annotations

import sys

import numpy as np
import pinocchio as pin
import pytest

from pinocal.cli import main
from pinocal.compliance import compliance_of
from pinocal.exceptions import InvalidInput
from pinocal.geometric_compensation import (
    CalibratedArm,
    compensate_geometry,
    load_calibrated_arm,
    reached,
)
from pinocal.model.robot import camera_pose, load_robot
from pinocal.plan.planfile import write_plan
from pinocal.plan.self_collision import SelfCollision
from pinocal.ros import RosUnavailable, import_rclpy
from pinocal.ros.capture import CaptureOptions, capture
from pinocal.ros.capture_loop import CaptureFailed
from pinocal.ros.matching import JointHistory, MatchOptions, Refusal, match
from pinocal.ros.plan_order import Plan, check_collisions, motions, parse_plan_ids
from pinocal.ros.rows import header, prepare
from pinocal.ros.settle import SettleDetector, SettleOptions
from pinocal.ros.simulated_arm import ArmSimulation, SimulatedLink, angles_of, make_truth
from pinocal.ros.trajectory import CompensationRefused, Compensator
from pinocal.simulation.camera import sample_reference_configurations

FAST = dict(
    robot="ur5",
    observation="tool-in-tracker",
    repetitions=3,
    max_speed=50.0,
    min_duration=0.05,
    settle=SettleOptions(1e-4, 0.05, 1.0),
    match=MatchOptions(0.5, 0.05, 0.5),
    check_collisions=False,  # checked in test_a_plan_row_in_collision_is_refused_before_moving
)


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5")


@pytest.fixture(scope="module")
def free_qs(ur5):
    """12 configurations free of self-collision."""
    checker = SelfCollision(ur5, np.random.default_rng(0))
    qs = sample_reference_configurations(ur5, 40, np.random.default_rng(1))
    return np.array([q for q in qs if checker.free(q)][:12])


@pytest.fixture
def plan_file(tmp_path, ur5, free_qs):
    path = tmp_path / "plan.csv"
    write_plan(path, ur5, free_qs[:6])
    return path


def _link(ur5, seed=0, kind="tool-in-tracker", topics=("/pose",)):
    rng = np.random.default_rng(seed)
    truth = make_truth(ur5, rng, kind)
    return SimulatedLink(ArmSimulation(truth, np.zeros(6), rng), topics=topics)


class _Faulty:
    """A link whose arm fails when the k-th command is sent."""

    def __init__(self, link, k, fault):
        self.inner, self.k, self.fault, self.sent = link, k, fault, 0
        self.history, self.topics = link.history, link.topics

    def now(self):
        return self.inner.now()

    def spin(self, seconds):
        self.inner.spin(seconds)

    def take(self):
        return self.inner.take()

    def send(self, angles, duration):
        self.sent += 1
        if self.sent == self.k:
            self.fault(self.inner.arm)
        self.inner.send(angles, duration)


def _interrupt(arm):
    raise KeyboardInterrupt


def _rows(path):
    lines = path.read_text().splitlines()[1:]
    ids = [int(line.split(",")[0]) for line in lines]
    return {i: ids.count(i) for i in set(ids)}


# --- plan order --------------------------------------------------------------------------------


def test_plan_keeps_ids_and_refuses_a_row_beyond_the_limits(ur5, free_qs):
    text = "pose," + ",".join(ur5.joint_names) + "\n"
    text += "7," + ",".join("0.1" for _ in ur5.joint_names) + "\n"
    text += "3," + ",".join("0.2" for _ in ur5.joint_names) + "\n"
    plan = parse_plan_ids(text, ur5)
    assert plan.ids.tolist() == [7, 3]
    with pytest.raises(InvalidInput, match="pose 3, column 'shoulder_pan_joint'.*outside"):
        parse_plan_ids(text.replace("3,0.2", "3,20"), ur5)


def test_a_plan_row_in_collision_is_refused_before_moving(ur5, free_qs, tmp_path):
    checker = SelfCollision(ur5, np.random.default_rng(0))
    qs = sample_reference_configurations(ur5, 40, np.random.default_rng(1))
    bad = next(q for q in qs if not checker.free(q))
    plan = Plan(np.array([0, 1, 2]), np.vstack([free_qs[:2], bad]))
    with pytest.raises(InvalidInput, match=r"pose\(s\) 2 in self-collision; nothing was moved"):
        check_collisions(plan, checker.free)
    path = tmp_path / "plan.csv"
    write_plan(path, ur5, plan.qs)
    link = _link(ur5)
    with pytest.raises(InvalidInput, match="self-collision"):
        capture(
            CaptureOptions(path, tmp_path / "d.csv", **{**FAST, "check_collisions": True}), link
        )
    assert link.arm.t == 0.0 and not (tmp_path / "d.csv").exists()  # nothing moved or written


def test_motions_start_near_the_arm_and_skip_what_is_done(ur5, free_qs):
    plan = Plan(np.arange(6), free_qs[:6])
    start = angles_of(ur5, free_qs[4]) + 0.01
    planned = motions(ur5, plan, start, max_speed=1.0, min_duration=0.2)
    assert planned[0].pose_id == 4 and sorted(m.pose_id for m in planned) == list(range(6))
    assert planned[0].duration == pytest.approx(0.2)  # 0.01 rad at 1 rad/s: the minimum
    assert all(m.duration >= m.distance / 1.0 - 1e-12 for m in planned)
    rest = motions(ur5, plan, start, 1.0, skip=frozenset({0, 4}))
    assert sorted(m.pose_id for m in rest) == [1, 2, 3, 5]


# --- settle and matching ------------------------------------------------------------------------


def test_settle_needs_the_whole_dwell_within_tolerance():
    detector = SettleDetector([0.0, 0.0], SettleOptions(0.01, 0.1), np.array([False, True]))
    assert not detector.update(0.0, [0.005, 2 * np.pi])  # continuous joint: wrapped, at 0
    assert not detector.update(0.05, [0.0, 0.0])
    assert not detector.update(0.08, [0.02, 0.0])  # out: the dwell restarts
    assert not detector.update(0.1, [0.0, 0.0])
    assert not detector.update(0.19, [0.0, 0.0])
    assert detector.update(0.2, [0.0, 0.0])


def test_a_measurement_gets_the_interpolated_joint_state_or_a_reason():
    history = JointHistory()
    for k in range(5):
        history.add(0.01 * k, [0.1 * k])
    options = MatchOptions(max_age=0.1, max_gap=0.015, timeout=1.0)

    def error(values):
        return np.abs(np.asarray(values) - 0.2)

    assert match(history, "/pose", 0.025, 0.03, error, 1.0, options) == pytest.approx([0.25])
    stale = match(history, "/pose", 0.025, 0.2, error, 1.0, options)
    assert isinstance(stale, Refusal) and "stale" in str(stale) and "/pose" in str(stale)
    assert "175 ms old" in str(stale)
    moved = match(history, "/pose", 0.035, 0.04, error, 0.1, options)
    assert isinstance(moved, Refusal) and "from the command" in moved.reason
    assert match(history, "/pose", 0.045, 0.046, error, 1.0, options) is None  # wait for more
    late = match(history, "/pose", 0.045, 0.09, error, 1.0, options)
    assert isinstance(late, Refusal) and "no /joint_states within 15 ms" in late.reason


# --- rows and resume ----------------------------------------------------------------------------


def test_prepare_refuses_an_existing_file_and_resume_drops_a_torn_pose(tmp_path):
    columns = header(("a", "b"), "tool-in-tracker")
    path = tmp_path / "d.csv"
    row = "{},0.1,0.2,1,2,3,0,0,0,1\n"
    path.write_text(",".join(columns) + "\n" + 2 * row.format(0) + 2 * row.format(1) + "2,0.1")
    with pytest.raises(InvalidInput, match="exists; --resume carries on.*--force replaces"):
        prepare(path, columns, 2, False, False)
    assert prepare(path, columns, 2, True, False) == {0, 1}
    assert path.read_text().endswith(row.format(1))  # the torn line is gone
    with pytest.raises(InvalidInput, match="header is not"):
        prepare(path, header(("a", "c"), "tool-in-tracker"), 2, True, False)


# --- the loop and its faults --------------------------------------------------------------------


def test_capture_writes_what_calibrate_reads(ur5, plan_file, tmp_path):
    from pinocal.observations.datafile import read_measurements

    out = tmp_path / "d.csv"
    result = capture(CaptureOptions(plan_file, out, **FAST), _link(ur5))
    assert result.written == 6 and _rows(out) == {k: 3 for k in range(6)}
    data = read_measurements(out, ur5, "tool-in-tracker")
    plan = parse_plan_ids(plan_file.read_text(), ur5)
    order = np.argsort(data.pose_ids)
    assert np.abs(data.qs[order] - plan.qs).max() < 1e-4  # the settled readings: tolerance


def test_capture_points_one_topic_per_marker(ur5, plan_file, tmp_path):
    from pinocal.observations.datafile import read_measurements

    topics = ("/m0", "/m1", "/m2")
    out = tmp_path / "p.csv"
    options = CaptureOptions(plan_file, out, **{**FAST, "observation": "point-in-tracker"},
                             topics=topics)  # fmt: skip
    capture(options, _link(ur5, kind="point-in-tracker", topics=topics))
    data = read_measurements(out, ur5, "point-in-tracker")
    assert data.point_ids == (0, 1, 2) and np.all(data.repetitions == 3) and len(data.qs) == 6


@pytest.mark.parametrize(
    ("fault", "message"),
    [
        (lambda arm: setattr(arm, "tracker_alive", False), r"/pose: no message for 0.5 s at pose"),
        (lambda arm: setattr(arm, "joints_alive", False), r"/joint_states: none for 0.5\d s"),
        (lambda arm: setattr(arm, "stuck", True), r"the arm did not reach pose \d+ within"),
    ],
    ids=["tracker stops", "joint states stop", "arm never arrives"],
)
def test_a_fault_stops_with_its_cause_and_keeps_the_complete_poses(
    ur5, plan_file, tmp_path, fault, message
):
    out = tmp_path / "d.csv"
    link = _Faulty(_link(ur5), 4, fault)
    with pytest.raises(CaptureFailed, match=message):
        capture(CaptureOptions(plan_file, out, **FAST), link)
    assert _rows(out) and set(_rows(out).values()) == {3} and len(_rows(out)) == 3


def test_interrupt_then_resume_gives_the_rows_of_an_uninterrupted_run(ur5, plan_file, tmp_path):
    whole = tmp_path / "whole.csv"
    capture(CaptureOptions(plan_file, whole, **FAST), _link(ur5))
    out = tmp_path / "d.csv"
    with pytest.raises(KeyboardInterrupt):
        capture(CaptureOptions(plan_file, out, **FAST), _Faulty(_link(ur5), 3, _interrupt))
    assert len(_rows(out)) == 2
    with pytest.raises(InvalidInput, match="--resume"):
        capture(CaptureOptions(plan_file, out, **FAST), _link(ur5))
    result = capture(CaptureOptions(plan_file, out, **FAST, resume=True), _link(ur5, seed=1))
    assert (result.resumed, result.written) == (2, 4)
    assert _rows(out) == _rows(whole) == {k: 3 for k in range(6)}  # nothing lost or twice
    again = capture(CaptureOptions(plan_file, out, **FAST, resume=True), _link(ur5))
    assert again.written == 0


def test_dry_run_moves_and_writes_nothing(ur5, plan_file, tmp_path, capsys):
    out = tmp_path / "d.csv"
    argv = f"ros capture --plan {plan_file} --out {out} --robot ur5 --dry-run".split()
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert text.startswith("6 motions") and "total motion time" in text and not out.exists()


def test_without_the_extra_ros_says_how_to_install(monkeypatch, tmp_path, capsys, plan_file):
    monkeypatch.setitem(sys.modules, "rclpy", None)
    with pytest.raises(RosUnavailable, match=r"pip install 'pinocal\[ros\]'"):
        import_rclpy()
    out = tmp_path / "d.csv"
    assert main(f"ros capture --plan {plan_file} --out {out} --robot ur5".split()) == 2
    assert "pip install 'pinocal[ros]'" in capsys.readouterr().err and not out.exists()


# --- geometric compensation ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def true_arm(ur5):
    """A calibration that found the truth exactly: the truth's geometry and compliance."""
    truth = make_truth(ur5, np.random.default_rng(3), compliance_scale=2.0)
    compliance = compliance_of(truth.model, truth.p)
    return truth, CalibratedArm(ur5, truth.robot, compliance)


def test_geometric_compensation_puts_the_true_arm_at_the_nominal_pose(ur5, true_arm, free_qs):
    truth, arm = true_arm
    result = compensate_geometry(arm, free_qs)
    assert result.ok.all() and result.position_residuals.max() < 1e-9
    data, true_data = ur5.model.createData(), truth.robot.model.createData()
    for q, u in zip(free_qs, result.commands, strict=True):
        nominal = camera_pose(ur5, data, q)
        true = camera_pose(truth.robot, true_data, truth.seen(u[None])[0])  # independent FK
        before = camera_pose(truth.robot, true_data, truth.seen(q[None])[0])
        assert np.linalg.norm(pin.log6(nominal.actInv(true)).vector) < 1e-9
        assert np.linalg.norm(nominal.translation - before.translation) > 1e-4  # mm apart
    assert reached(arm, result.commands)[0].isApprox(camera_pose(ur5, data, free_qs[0]), 1e-9)


def test_geometric_compensation_flags_an_unreachable_point_and_the_limits(ur5, true_arm, free_qs):
    truth, arm = true_arm
    shifted = CalibratedArm(
        ur5, truth.robot.with_model(_moved_base(truth.robot.model, 5.0)), arm.compliance
    )
    result = compensate_geometry(shifted, free_qs[:2])
    assert not result.converged.any() and result.position_residuals.min() > 1.0
    assert "IK did not converge" in result.failures()[0]
    at_limit = free_qs[0].copy()  # the base joint at a limit (its +-2 pi are the same pose)
    at_limit[0] = ur5.model.upperPositionLimit[0]
    if compensate_geometry(arm, at_limit[None]).commands[0, 0] < at_limit[0]:
        at_limit[0] = ur5.model.lowerPositionLimit[0]  # pushed down: past the lower one
    limited = compensate_geometry(arm, at_limit[None])
    assert limited.converged.all() and not limited.within_limits.any()
    assert limited.failures() == ["point 0: the command leaves the URDF joint limits"]
    with pytest.raises(CompensationRefused, match="point 0: IK did not converge"):
        Compensator(shifted, "geometry").angles(angles_of(ur5, free_qs[0])[None])


def _moved_base(model, metres):
    """A copy of model whose first joint sits ``metres`` away: no configuration reaches the
    nominal poses."""
    moved = model.copy()
    placement = moved.jointPlacements[1].copy()
    placement.translation = placement.translation + np.array([metres, 0.0, 0.0])
    moved.jointPlacements[1] = placement
    return moved


def test_compensator_maps_joints_by_name_and_leaves_the_others(ur5, true_arm, free_qs):
    _, arm = true_arm
    names = ["gripper", *reversed(ur5.joint_names)]
    values = np.column_stack(
        [np.full(2, 0.03), angles_of(ur5, free_qs[0])[None, ::-1].repeat(2, 0)]
    )
    out = Compensator(arm, "geometry").points(names, values)
    assert np.all(out[:, 0] == 0.03)
    expected = compensate_geometry(arm, free_qs[:1]).commands[0]
    assert out[0, 1:] == pytest.approx(angles_of(ur5, expected)[::-1], abs=1e-12)
    with pytest.raises(InvalidInput, match="trajectory without joint.*shoulder_pan_joint"):
        Compensator(arm).points(names[:-1], values[:, :-1])


# --- offline, from a captured and calibrated folder ---------------------------------------------


def test_capture_calibrate_compensate_offline(ur5, free_qs, tmp_path, capsys):
    link = _link(ur5, seed=5)
    write_plan(tmp_path / "plan.csv", ur5, free_qs)
    capture(CaptureOptions(tmp_path / "plan.csv", tmp_path / "d.csv", **FAST), link)
    cal = tmp_path / "cal"
    argv = f"calibrate --robot ur5 --observation tool-in-tracker --data {tmp_path}/d.csv "
    assert main([*argv.split(), "--error-model", "generic", "--out", str(cal), "-q"]) == 0
    arm = load_calibrated_arm(cal)
    assert arm.calibrated.joint_names == ur5.joint_names
    write_plan(tmp_path / "targets.csv", ur5, free_qs[:3])
    argv = f"compensate --robot ur5 --calibration {cal} --geometry --in {tmp_path}/targets.csv"
    assert main([*argv.split(), "--out", str(tmp_path / "c.csv")]) == 0
    assert "compensated 3 configurations for the geometry" in capsys.readouterr().out
    rows = (tmp_path / "c.csv").read_text().splitlines()
    assert rows[0].endswith("residual_mm,residual_mrad,ok") and all(
        r.endswith(",1") for r in rows[1:]
    )


def test_compliance_mode_is_pinocal_compliance_compensate(ur5, true_arm, free_qs):
    from pinocal.compliance import compensate

    _, arm = true_arm
    out = Compensator(arm).angles(angles_of(ur5, free_qs[0])[None])
    assert out[0] == pytest.approx(compensate(ur5, arm.compliance, free_qs[:1])[0], abs=1e-15)
    with pytest.raises(InvalidInput, match="no compliance block"):
        Compensator(CalibratedArm(ur5, arm.calibrated))


def test_position_only_reaches_the_position_and_reports_the_orientation(true_arm, free_qs):
    from pinocal.geometric_compensation import IkOptions

    _, arm = true_arm
    result = compensate_geometry(arm, free_qs[:4], IkOptions(position_only=True))
    assert result.ok.all() and result.position_residuals.max() < 1e-9
    assert np.all(np.isfinite(result.orientation_residuals))
    full = compensate_geometry(arm, free_qs[:4])
    assert np.all(result.orientation_residuals >= full.orientation_residuals - 1e-12)


def test_the_nodes_without_the_extra_say_how_to_install(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "rclpy", None)
    monkeypatch.setitem(sys.modules, "rclpy.executors", None)
    cal = tmp_path / "cal"
    cal.mkdir()
    (cal / "calibration.json").write_text('{"robot": {"name": "ur5"}, "corrected_urdf": "u.urdf"}')
    (cal / "u.urdf").write_text("<robot name='u'/>")
    assert main(["ros", "description", str(cal)]) == 2
    assert "pip install 'pinocal[ros]'" in capsys.readouterr().err
