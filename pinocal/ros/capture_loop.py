"""The capture loop: move, wait until settled, record the repetitions, write the pose.

It runs over a :class:`Link` (what it needs of the arm and the sensors), so that it is the same
with rclpy (:class:`pinocal.ros.link.RosLink`) and without (the virtual-time
:class:`pinocal.ros.simulated_arm.SimulatedLink` of the tests). Per motion:

1. send the command (one ``JointTrajectory`` point, its duration from the speed cap);
2. wait until ``/joint_states`` has settled (:mod:`pinocal.ros.settle`) before the motion's
   duration plus the settle timeout, or fail: the arm did not arrive;
3. take measurements stamped after the settle time until each topic has ``repetitions`` accepted
   ones (:func:`pinocal.ros.matching.match`; refusals are logged), or fail: a topic silent or
   refused for the match timeout;
4. write the pose's rows, flushed (:class:`pinocal.ros.rows.RowWriter`).

Throughout, joint states older than the match timeout fail the run: the driver stopped. A
failure raises :class:`CaptureFailed` naming the pose, the topic and the age; every pose written
before it stays in the file and ``--resume`` carries on.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from pinocal.exceptions import PinocalError
from pinocal.model.chain import is_unbounded
from pinocal.model.robot import Robot
from pinocal.progress import Progress
from pinocal.ros.matching import JointHistory, MatchOptions, Refusal, match
from pinocal.ros.plan_order import Motion
from pinocal.ros.rows import PoseRows, RowWriter
from pinocal.ros.settle import SettleDetector, SettleOptions

log = logging.getLogger(__name__)
#: How long one wait for messages lasts [s]: the loop's time resolution.
TICK = 0.002


class CaptureFailed(PinocalError, RuntimeError):
    """The arm or a sensor failed during the capture (the poses before it are kept)."""


@dataclass(frozen=True)
class Measurement:
    """A message of a measurement topic.

    Attributes:
        topic: Its topic.
        stamp: Its header stamp: when the measured pose was true [s].
        received: When it arrived [s].
        marker: The marker id (point kind: the topic's index), None for a pose.
        values: x, y, z [m] (+ qx, qy, qz, qw); for an image, its pixels (H, W) or (H, W, 3).
    """

    topic: str
    stamp: float
    received: float
    marker: int | None
    values: np.ndarray


class Link(Protocol):
    """What the loop needs of the arm and its sensors."""

    history: JointHistory
    topics: tuple[str, ...]

    def now(self) -> float:
        """The current time [s], on the clock of the stamps."""
        ...

    def spin(self, seconds: float) -> None:
        """Receive messages for up to ``seconds``."""
        ...

    def send(self, angles: np.ndarray, duration: float) -> None:
        """Command the joints to ``angles`` (one per joint [rad or m]) in ``duration`` [s]."""
        ...

    def take(self) -> list[Measurement]:
        """The measurements received since the last call."""
        ...


@dataclass(frozen=True)
class LoopOptions:
    """Attributes:
    repetitions: Accepted measurements per topic and pose.
    settle: When the arm has arrived.
    match: Ages and gaps of the measurements; the sensors' timeout.
    detect: For images (pixels): a matched measurement's rows (point id, u v [px]) or why it
        is refused (:class:`pinocal.ros.images.ImageDetector`); None: one row per measurement.
    """

    repetitions: int = 1
    settle: SettleOptions = SettleOptions()
    match: MatchOptions = MatchOptions()
    detect: Callable[[Measurement], list[tuple[int | None, np.ndarray]] | Refusal] | None = None


def run_capture(
    link: Link,
    robot: Robot,
    motions: list[Motion],
    options: LoopOptions,
    writer: RowWriter,
    progress: bool = False,
) -> int:
    """Visit every motion, writing each pose as soon as it is complete; the poses written."""
    wrap = np.array([is_unbounded(j) for j in robot.model.joints[1:]])
    with Progress(len(motions), "capture", progress) as bar:
        for k, motion in enumerate(motions):
            _alive(link, options.match, f"before pose {motion.pose_id}")
            link.send(motion.angles, motion.duration)
            detector = SettleDetector(motion.angles, options.settle, wrap)
            settled_at = _wait_settled(link, robot, motion, detector, options)
            writer.write(_record(link, motion, detector, settled_at, options))
            log.info("pose %d (%d of %d) written", motion.pose_id, k + 1, len(motions))
            bar.update()
    return len(motions)


def _alive(link: Link, options: MatchOptions, where: str) -> None:
    last = link.history.last_received
    if last is None or link.now() - last > options.timeout:
        age = "never received" if last is None else f"none for {link.now() - last:.2f} s"
        raise CaptureFailed(
            f"/joint_states: {age} {where} (timeout {options.timeout:g} s): the joint state "
            "publisher (the driver, or the joint_state_broadcaster) stopped"
        )


def _wait_settled(
    link: Link, robot: Robot, motion: Motion, detector: SettleDetector, options: LoopOptions
) -> float:
    start = link.now()
    deadline = start + motion.duration + options.settle.timeout
    seen = link.history.latest()
    last = -np.inf if seen is None else seen[0]
    while True:
        link.spin(TICK)
        history = zip(link.history.times, link.history.values, strict=True)
        for t, values in [(t, v) for t, v in history if t > last]:
            last = t
            if detector.update(t, values):  # a reading from before the command is off target
                return t
        if link.now() > deadline:
            latest = link.history.latest()
            where = "" if latest is None else ": " + detector.worst(latest[1], robot.joint_names)
            raise CaptureFailed(
                f"the arm did not reach pose {motion.pose_id} within {deadline - start:.2f} s "
                f"(motion {motion.duration:.2f} s + settle timeout {options.settle.timeout:g} s)"
                f"{where}"
            )
        _alive(link, options.match, f"while moving to pose {motion.pose_id}")


def _record(
    link: Link, motion: Motion, detector: SettleDetector, settled_at: float, options: LoopOptions
) -> PoseRows:
    need = options.repetitions
    accepted: dict[str, list[tuple[list[tuple[int | None, np.ndarray]], np.ndarray]]] = {
        t: [] for t in link.topics
    }
    pending: list[Measurement] = []
    heard: dict[str, float] = {}
    refused: dict[str, Refusal] = {}
    start = link.now()
    while any(len(v) < need for v in accepted.values()):
        link.spin(TICK)
        now = link.now()
        keep = []
        for m in pending + link.take():
            if m.received >= settled_at:
                heard[m.topic] = m.received
            if m.stamp < settled_at or len(accepted[m.topic]) >= need:
                continue
            result = match(
                link.history, m.topic, m.stamp, now, detector.error, detector.options.tolerance,
                options.match,
            )  # fmt: skip
            if result is None:
                keep.append(m)
            elif isinstance(result, Refusal):
                refused[m.topic] = result
                log.warning("pose %d: %s", motion.pose_id, result)
            else:
                entries = [(m.marker, m.values)] if options.detect is None else options.detect(m)
                if isinstance(entries, Refusal):  # an image without the target
                    refused[m.topic] = entries
                    log.warning("pose %d: %s", motion.pose_id, entries)
                else:
                    accepted[m.topic].append((entries, result))
        pending = keep
        if now - start > options.match.timeout:
            raise CaptureFailed(_silent(accepted, heard, refused, motion, options, now))
        _alive(link, options.match, f"while measuring pose {motion.pose_id}")
    rows = [pair for topic in link.topics for pair in accepted[topic]]
    angles = np.mean([values for _, values in rows], axis=0)
    return PoseRows(motion.pose_id, angles, tuple(e for entries, _ in rows for e in entries))


def _silent(
    accepted: dict[str, list],
    heard: dict[str, float],
    refused: dict[str, Refusal],
    motion: Motion,
    options: LoopOptions,
    now: float,
) -> str:
    topic = next(t for t, v in accepted.items() if len(v) < options.repetitions)
    got = f"{len(accepted[topic])} of {options.repetitions} measurements"
    if topic not in heard:
        return (
            f"{topic}: no message for {options.match.timeout:g} s at pose {motion.pose_id} "
            f"({got}): the tracker or detector stopped, or the topic is wrong"
        )
    last = refused.get(topic)
    why = f"; last refused: {last.reason}" if last else ""
    return (
        f"{topic}: {got} accepted in {options.match.timeout:g} s at pose {motion.pose_id} (last "
        f"message {now - heard[topic]:.2f} s ago){why}"
    )
