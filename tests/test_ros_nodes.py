"""The ROS 2 loop on loopback against a simulated arm node: plan -> ros capture -> calibrate ->
held-out error at the noise level; the compensate node puts the arm at the nominal poses; the
faults over real topics; the corrected URDF on /robot_description.

Each test process has its own ROS_DOMAIN_ID (from its pid) and localhost-only discovery, so that
parallel runs do not hear each other. The simulated time is fast: a 10 ms joint lag, 50 ms dwell.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

os.environ["ROS_DOMAIN_ID"] = str(1 + os.getpid() % 100)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
pytest.importorskip("rclpy", reason="the ros extra is not installed: pip install -e '.[ros]'")

# In the slow tier (.ci/run runs it): live nodes on a loopback domain, ~35 s of processes and waits
pytestmark = pytest.mark.slow

from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from pinocal.cli import main  # noqa: E402
from pinocal.geometric_compensation import load_calibrated_arm  # noqa: E402
from pinocal.io import pose_from_record  # noqa: E402
from pinocal.model.robot import camera_pose, load_robot  # noqa: E402
from pinocal.plan.planfile import write_plan  # noqa: E402
from pinocal.plan.self_collision import SelfCollision  # noqa: E402
from pinocal.ros.compensate_node import CompensateNode  # noqa: E402
from pinocal.ros.context import duration_message, ros_context  # noqa: E402
from pinocal.ros.description import DescriptionNode, description_qos  # noqa: E402
from pinocal.ros.plan_order import parse_plan_ids  # noqa: E402
from pinocal.ros.simulated_arm import ArmSimulation, angles_of, make_truth  # noqa: E402
from pinocal.ros.simulated_arm_node import SimulatedArmNode  # noqa: E402
from pinocal.ros.trajectory import Compensator  # noqa: E402
from pinocal.simulation.camera import sample_reference_configurations  # noqa: E402

FAST = (
    "--observation tool-in-tracker --repetitions 3 --max-speed 100 --min-duration 0.02 "
    "--tolerance 1e-4 --dwell 0.03 --settle-timeout 1 --sensor-timeout 1 -q"
).split()
NOISE_MM = 0.1  # make_truth's tracker: 0.1 mm per coordinate


class Faulty(ArmSimulation):
    """Applies ``fault`` to itself at the k-th command."""

    k, fault, commands = 0, None, 0

    def command(self, angles, duration, t):
        self.commands += 1
        if self.commands == self.k and self.fault is not None:
            self.fault(self)
        super().command(angles, duration, t)


class Spinner:
    """Nodes spun in a background thread, in their own context."""

    def __init__(self, make):
        self.stop, self.ready, self.nodes = threading.Event(), threading.Event(), None
        self.thread = threading.Thread(target=self._run, args=(make,), daemon=True)
        self.thread.start()
        assert self.ready.wait(10)

    def _run(self, make):
        with ros_context() as context:
            self.nodes = make(context)
            executor = SingleThreadedExecutor(context=context)
            for node in self.nodes:
                executor.add_node(node.node)
            self.ready.set()
            while not self.stop.is_set():
                executor.spin_once(timeout_sec=0.005)
            executor.shutdown()
            for node in self.nodes:
                node.node.destroy_node()

    def close(self):
        self.stop.set()
        self.thread.join(10)


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5")


def _arm(ur5, seed=0, k=0, fault=None):
    rng = np.random.default_rng(seed)
    arm = Faulty(make_truth(ur5, rng), np.zeros(6), rng, lag=0.005, latency=0.01)
    arm.k, arm.fault = k, fault
    return arm


@pytest.fixture
def simulated(ur5):
    """Starts a simulated arm node: ``simulated(arm)``; stopped after the test."""
    spinners = []

    def start(arm):
        spinner = Spinner(lambda ctx: [SimulatedArmNode(ctx, arm, ur5.joint_names)])
        spinners.append(spinner)
        return spinner

    yield start
    for spinner in spinners:
        spinner.close()


def _plan(path, n, seed):
    argv = f"plan --robot ur5 --observation tool-in-tracker --n-poses {n} --candidates 200"
    assert main([*argv.split(), "--seed", str(seed), "--out", str(path), "-q"]) == 0
    return path


@pytest.fixture(scope="module")
def free_qs(ur5):
    """Configurations free of self-collision (plans of the fault tests: no planning, no check)."""
    checker = SelfCollision(ur5, np.random.default_rng(0))
    qs = sample_reference_configurations(ur5, 40, np.random.default_rng(1))
    return np.array([q for q in qs if checker.free(q)])


def _random_plan(path, ur5, qs):
    write_plan(path, ur5, qs)
    return path


def _capture(plan, out, *extra):
    return main(["ros", "capture", "--plan", str(plan), "--out", str(out), "--robot", "ur5",
                 *FAST, *extra])  # fmt: skip


def _pose_ids(path):
    return [int(line.split(",")[0]) for line in Path(path).read_text().splitlines()[1:]]


@pytest.fixture(scope="module")
def calibrated(ur5, free_qs, tmp_path_factory):
    """plan -> ros capture (calibration and held-out plans) -> calibrate, on one arm."""
    t = tmp_path_factory.mktemp("ros")
    arm = _arm(ur5, seed=2)
    spinner = Spinner(lambda ctx: [SimulatedArmNode(ctx, arm, ur5.joint_names)])
    try:  # one plan and one capture of 28 poses: the first 20 calibrate, the last 8 are held out
        assert _capture(_plan(t / "plan.csv", 28, 0), t / "all.csv") == 0
    finally:
        spinner.close()
    header, *rows = (t / "all.csv").read_text().splitlines(keepends=True)
    (t / "data.csv").write_text("".join([header, *(r for r in rows if int(r.split(",")[0]) < 20)]))
    (t / "hold_data.csv").write_text(
        "".join([header, *(r for r in rows if int(r.split(",")[0]) >= 20)])
    )
    plan_header, *planned = (t / "plan.csv").read_text().splitlines(keepends=True)
    (t / "hold.csv").write_text("".join([plan_header, *planned[20:]]))
    argv = f"calibrate --robot ur5 --observation tool-in-tracker --data {t}/data.csv"
    argv += f" --validate {t}/hold_data.csv --out {t}/cal -q"
    assert main(argv.split()) == 0
    return t, arm


def test_capture_then_calibrate_predicts_held_out_poses_at_the_noise_level(calibrated):
    t, _ = calibrated
    assert sorted(set(_pose_ids(t / "data.csv"))) == list(range(20))
    assert len(_pose_ids(t / "data.csv")) == 60
    validation = json.loads((t / "cal" / "calibration.json").read_text())["validation"]
    print("held-out position RMS [mm]:", validation["nominal"]["position_rms_mm"], "->",
          validation["calibrated"]["position_rms_mm"])  # fmt: skip
    # a 3-shot mean's noise: 0.1 mm * sqrt(3 coordinates / 3 shots) = 0.1 mm RMS
    assert validation["calibrated"]["position_rms_mm"] < 2 * NOISE_MM
    assert validation["nominal"]["position_rms_mm"] > 10 * NOISE_MM


def test_compensate_node_puts_the_arm_at_the_nominal_poses(calibrated, ur5):
    t, arm = calibrated
    cal = load_calibrated_arm(t / "cal")
    F = pose_from_record(
        json.loads((t / "cal" / "calibration.json").read_text())["fixed_frame_pose"]
    )
    qs = parse_plan_ids((t / "hold.csv").read_text(), ur5).qs
    errors = {"compensated": [], "nominal": []}
    data = ur5.model.createData()
    with ros_context() as context:
        node = CompensateNode(context, Compensator(cal, "geometry"), "/planner", "/forward")
        sim = SimulatedArmNode(context, arm, ur5.joint_names, command="/forward")
        planner = node.node.create_publisher(node.publisher.msg_type, "/planner", 10)
        direct = node.node.create_publisher(node.publisher.msg_type, "/forward", 10)
        executor = SingleThreadedExecutor(context=context)
        for n in (node, sim):
            executor.add_node(n.node)
        publishers = (planner, direct, node.publisher)
        while not all(p.get_subscription_count() for p in publishers):  # discovery
            executor.spin_once(timeout_sec=0.01)
        for q in qs:
            for name, publisher in (("compensated", planner), ("nominal", direct)):
                publisher.publish(_trajectory(ur5, angles_of(ur5, q)))
                _spin_until_settled(executor, arm)
                expected = arm.truth.frame * F.inverse() * camera_pose(ur5, data, q)
                errors[name].append(expected.actInv(arm.true_pose()).translation * 1e3)
        assert node.handled == len(qs) and node.refused == 0
    rms = {k: float(np.sqrt(np.mean(np.sum(np.square(v), axis=1)))) for k, v in errors.items()}
    print(f"RMS distance to the nominal poses [mm]: {rms}")
    assert rms["compensated"] < NOISE_MM < rms["nominal"] / 10, rms


def _trajectory(robot, angles):
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    msg = JointTrajectory(joint_names=list(robot.joint_names))
    msg.points = [JointTrajectoryPoint(positions=[float(v) for v in angles],
                                       time_from_start=duration_message(0.05))]  # fmt: skip
    return msg


def _spin_until_settled(executor, arm, timeout=3.0):
    before, start = arm.commands, time.monotonic()
    while time.monotonic() - start < timeout:
        executor.spin_once(timeout_sec=0.005)
        if arm.commands > before and arm.arrived():
            return
    raise AssertionError("the simulated arm did not settle")


@pytest.mark.parametrize(
    ("fault", "message"),
    [
        (lambda arm: setattr(arm, "tracker_alive", False), "/pose: no message for 1 s"),
        (lambda arm: setattr(arm, "joints_alive", False), "/joint_states: none for"),
        (lambda arm: setattr(arm, "stuck", True), "the arm did not reach pose"),
    ],
    ids=["tracker stops", "joint states stop", "arm never arrives"],
)
def test_a_fault_on_the_topics_exits_1_keeping_the_complete_poses(
    ur5, free_qs, simulated, tmp_path, capsys, fault, message
):
    simulated(_arm(ur5, k=3, fault=fault))
    plan = _random_plan(tmp_path / "plan.csv", ur5, free_qs[:5])
    capsys.readouterr()
    assert _capture(plan, tmp_path / "d.csv", "--no-collision-check") == 1
    err = capsys.readouterr().err
    assert message in err and "2 complete poses are in" in err and "--resume" in err
    assert len(set(_pose_ids(tmp_path / "d.csv"))) == 2


def test_interrupt_then_resume_has_every_pose_once(ur5, free_qs, simulated, tmp_path):
    simulated(_arm(ur5))
    plan = _random_plan(tmp_path / "plan.csv", ur5, free_qs[:6])
    out = tmp_path / "d.csv"
    argv = [sys.executable, "-m", "pinocal.cli", "ros", "capture", "--plan", str(plan), "--out",
            str(out), "--robot", "ur5", *FAST, "--no-collision-check"]  # fmt: skip
    slow = [*argv, "--dwell", "0.25"]  # time to interrupt before the last pose
    child = subprocess.Popen(slow, stderr=subprocess.PIPE, text=True, preexec_fn=_sigint_default)
    start = time.monotonic()
    while len(set(_pose_ids(out) if out.exists() else [])) < 2:
        assert child.poll() is None and time.monotonic() - start < 60, "no pose written"
        time.sleep(0.02)
    child.send_signal(signal.SIGINT)
    assert child.wait(30) == 130
    err = child.stderr.read()
    assert "interrupted;" in err and "complete poses are in" in err and "--resume" in err
    done = set(_pose_ids(out))
    assert 2 <= len(done) < 6
    assert _capture(plan, out, "--resume", "--no-collision-check") == 0
    ids = _pose_ids(out)
    assert sorted(ids) == sorted(k for k in range(6) for _ in range(3))  # none lost or twice


def test_the_corrected_urdf_reaches_a_late_subscriber(calibrated):
    from std_msgs.msg import String

    t, _ = calibrated
    text = (t / "cal" / "ur5_calibrated.urdf").read_text()
    got = []
    with ros_context() as context:
        publisher = DescriptionNode(context, text, "/robot_description")
        time.sleep(0.2)  # the subscriber comes later: transient local keeps the message
        import rclpy

        listener = rclpy.create_node("late", context=context)
        listener.create_subscription(String, "/robot_description", got.append, description_qos())
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(listener)
        executor.add_node(publisher.node)
        start = time.monotonic()
        while not got and time.monotonic() - start < 5:
            executor.spin_once(timeout_sec=0.05)
    assert got and got[0].data == text and "<robot" in text


def test_description_command_serves_until_interrupted(calibrated):
    from std_msgs.msg import String

    t, _ = calibrated
    argv = [sys.executable, "-m", "pinocal.cli", "ros", "description", str(t / "cal")]
    child = subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_sigint_default
    )
    got = []
    try:
        assert child.stdout is not None and "transient local" in child.stdout.readline()
        with ros_context() as context:
            import rclpy

            listener = rclpy.create_node("late", context=context)
            qos = description_qos()
            listener.create_subscription(String, "/robot_description", got.append, qos)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(listener)
            start = time.monotonic()
            while not got and time.monotonic() - start < 10:
                executor.spin_once(timeout_sec=0.05)
    finally:
        child.send_signal(signal.SIGINT)
        code = child.wait(20)
    assert got and got[0].data == (t / "cal" / "ur5_calibrated.urdf").read_text()
    assert code == 130


def _sigint_default() -> None:
    """The child's SIGINT as a terminal's: a pytest started in the background (``nohup``, ``&``)
    passes SIGINT on as ignored, and the Ctrl-C under test would never arrive."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
