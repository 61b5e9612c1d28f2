"""ROS 2 loop costs on loopback, against the simulated arm node (needs ``pip install -e '.[ros]'``).

1. Capture overhead per pose beyond motion and dwell: ``pinocal ros capture`` of N poses against
   a simulated UR5 whose joints follow at once (0.1 ms lag), so that the wall time per pose is the
   motion's duration + the dwell + the measurement window (repetitions at the tracker's rate)
   + the overhead (messages, matching, writing, fsync, the 100 Hz granularity of the settle test).
2. Compensate node latency for a 100-point trajectory: the time from publishing a
   ``JointTrajectory`` of 100 points (a straight line in joint space between two random
   configurations) to receiving it compensated on the output topic (loopback,
   median of the repetitions) and the node's compute time alone, in points per second; for the
   compliance and the geometry modes, on a calibration made by capturing and calibrating first.

    python scripts/ros_benchmark.py [--poses 20] [--trajectories 20] [--seed 0]
"""

from __future__ import annotations

import argparse
import logging
import os
import tempfile
import threading
import time
from pathlib import Path

os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import numpy as np  # noqa: E402

from pinocal.cli import main  # noqa: E402
from pinocal.geometric_compensation import compensate_geometry, load_calibrated_arm  # noqa: E402
from pinocal.model.robot import angles_from_configuration, load_robot  # noqa: E402
from pinocal.plan.planfile import write_plan  # noqa: E402
from pinocal.plan.self_collision import SelfCollision  # noqa: E402
from pinocal.ros.capture import CaptureOptions, capture  # noqa: E402
from pinocal.ros.compensate_node import CompensateNode  # noqa: E402
from pinocal.ros.context import duration_message, ros_context  # noqa: E402
from pinocal.ros.matching import MatchOptions  # noqa: E402
from pinocal.ros.settle import SettleOptions  # noqa: E402
from pinocal.ros.simulated_arm import ArmSimulation, make_truth  # noqa: E402
from pinocal.ros.simulated_arm_node import SimulatedArmNode  # noqa: E402
from pinocal.ros.trajectory import Compensator  # noqa: E402
from pinocal.simulation.camera import sample_reference_configurations  # noqa: E402

RATE = 100.0  # joint states and tracker [Hz]
DWELL = 0.1  # [s]
REPETITIONS = 5


def free_configurations(robot, n: int, seed: int) -> np.ndarray:  # noqa: ANN001
    """n configurations free of self-collision."""
    checker = SelfCollision(robot, np.random.default_rng(seed))
    qs = sample_reference_configurations(robot, 4 * n, np.random.default_rng(seed + 1))
    return np.array([q for q in qs if checker.free(q)][:n])


def spin_in_thread(make):  # noqa: ANN001, ANN201
    """Nodes spun in a background thread; returns a stop function."""
    from rclpy.executors import SingleThreadedExecutor

    stop, ready = threading.Event(), threading.Event()

    def run() -> None:
        with ros_context() as context:
            nodes = make(context)
            executor = SingleThreadedExecutor(context=context)
            for node in nodes:
                executor.add_node(node.node)
            ready.set()
            while not stop.is_set():
                executor.spin_once(timeout_sec=0.002)
            executor.shutdown()

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    ready.wait(10)

    def close() -> None:
        stop.set()
        thread.join(10)

    return close


def capture_overhead(robot, folder: Path, n: int, seed: int) -> Path:  # noqa: ANN001
    """Measure (1); returns the capture file."""
    rng = np.random.default_rng(seed)
    qs = free_configurations(robot, n, seed)
    write_plan(folder / "plan.csv", robot, qs)
    arm = ArmSimulation(make_truth(robot, rng), np.zeros(6), rng, lag=1e-4, latency=0.01)
    close = spin_in_thread(lambda ctx: [SimulatedArmNode(ctx, arm, robot.joint_names, rate=RATE)])
    options = CaptureOptions(
        folder / "plan.csv",
        folder / "data.csv",
        "ur5",
        observation="tool-in-tracker",
        repetitions=REPETITIONS,
        max_speed=10.0,
        min_duration=0.2,
        settle=SettleOptions(1e-4, DWELL, 2.0),
        match=MatchOptions(0.5, 0.05, 2.0),
        check_collisions=False,
        force=True,
    )
    written = _Written()
    logging.getLogger("pinocal.ros.capture_loop").addHandler(written)
    logging.getLogger("pinocal.ros.capture_loop").setLevel(logging.INFO)
    try:
        start = time.perf_counter()
        result = capture(options)
        wall = time.perf_counter() - start
    finally:
        close()
    # between two poses written: the next motion, the dwell, the window and the overhead
    intervals = np.diff(written.times)
    durations = np.array([m.duration for m in result.motions[1:]])
    window = REPETITIONS / RATE
    overhead = intervals - durations - DWELL - window
    print(
        f"capture: {n} poses in {wall:.2f} s wall (incl. discovery and the first motion); per "
        f"pose after the first: motion {np.mean(durations) * 1e3:.0f} ms (mean), dwell "
        f"{DWELL * 1e3:.0f} ms, measurement window {window * 1e3:.0f} ms ({REPETITIONS} at "
        f"{RATE:g} Hz); overhead median {np.median(overhead) * 1e3:.1f} ms (min "
        f"{overhead.min() * 1e3:.1f}, max {overhead.max() * 1e3:.1f}), of which up to "
        f"{2e3 / RATE:.0f} ms is the {RATE:g} Hz granularity of the settle and match tests"
    )
    return folder / "data.csv"


class _Written(logging.Handler):
    """The times of the capture loop's ``pose ... written`` messages."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.times: list[float] = []

    def emit(self, record: logging.LogRecord) -> None:
        if "written" in record.msg:
            self.times.append(time.perf_counter())


def smooth_trajectory(robot, arm, seed: int) -> np.ndarray:  # noqa: ANN001
    """100 joint values (100, n) on a straight line between two random configurations that the
    geometric compensation can follow (no singularity on the way)."""
    qs = free_configurations(robot, 60, seed + 7)
    for a, b in zip(qs[::2], qs[1::2], strict=False):
        line = np.linspace(a, b, 100)
        if compensate_geometry(arm, line).ok.all():
            return angles_from_configuration(robot, line)
    raise RuntimeError("no singularity-free line among 30 random pairs")


def trajectory(robot, values: np.ndarray):  # noqa: ANN001, ANN201
    """A JointTrajectory of the joint values (K, n), 10 ms apart."""
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    msg = JointTrajectory(joint_names=list(robot.joint_names))
    msg.points = [
        JointTrajectoryPoint(
            positions=[float(v) for v in row], time_from_start=duration_message(0.01 * (k + 1))
        )
        for k, row in enumerate(values)
    ]
    return msg


def compensate_latency(robot, calibration: Path, count: int, seed: int) -> None:  # noqa: ANN001
    """Measure (2) in both modes."""
    from rclpy.executors import SingleThreadedExecutor
    from trajectory_msgs.msg import JointTrajectory

    arm = load_calibrated_arm(calibration)
    values = smooth_trajectory(robot, arm, seed)
    for mode in ("compliance", "geometry"):
        received: list[float] = []
        with ros_context() as context:
            node = CompensateNode(context, Compensator(arm, mode), "/in", "/out")
            sink = node.node.create_subscription(
                JointTrajectory, "/out", lambda _, r=received: r.append(time.perf_counter()), 10
            )
            source = node.node.create_publisher(JointTrajectory, "/in", 10)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node.node)
            while not (source.get_subscription_count() and node.publisher.get_subscription_count()):
                executor.spin_once(timeout_sec=0.01)
            latencies = []
            for _ in range(count):
                before = len(received)
                sent = time.perf_counter()
                source.publish(trajectory(robot, values))
                while len(received) == before:
                    executor.spin_once(timeout_sec=0.01)
                    if node.refused:
                        raise RuntimeError("the node refused the trajectory (see its log)")
                latencies.append(received[-1] - sent)
            compute = float(np.median(node.latencies))
            del sink
        print(
            f"compensate ({mode}): 100-point trajectory, publish to compensated receipt median "
            f"{np.median(latencies) * 1e3:.1f} ms (min {np.min(latencies) * 1e3:.1f}, max "
            f"{np.max(latencies) * 1e3:.1f}, {count} trajectories); compute {compute * 1e3:.1f} "
            f"ms = {100 / compute:,.0f} points/s"
        )


def main_(argv: list[str] | None = None) -> None:
    """Run both measures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=20)
    parser.add_argument("--trajectories", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    robot = load_robot("ur5")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        data = capture_overhead(robot, folder, args.poses, args.seed)
        calibrate = f"calibrate --robot ur5 --observation tool-in-tracker --data {data}"
        assert main([*calibrate.split(), "--compliance", "on", "--out", f"{tmp}/cal", "-q"]) == 0
        compensate_latency(robot, folder / "cal", args.trajectories, args.seed)


if __name__ == "__main__":
    main_()
