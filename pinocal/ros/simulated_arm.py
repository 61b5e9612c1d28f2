"""A simulated arm and its sensors, for the tests, the benchmark and trying the loop without one.

:class:`ArmTruth` is the real arm: the nominal robot with placement errors and joint compliance
(an :class:`~pinocal.model.error_models.base.ErrorModel` and its true parameters), the fixed frame
(tracker or target) and the sensor noise. :class:`ArmSimulation` moves it: a command (joint
values and a duration) is followed along a straight line in joint space through a first-order lag
of time constant ``lag``; the encoders read the joint values, the measured frame is where the
deflected arm puts it, measured as :func:`pinocal.simulation.sensors.simulate_sensor` does and
delivered ``latency`` later with the stamp of the instant it was true; for the ``pixels`` kind the
measurement is the camera's image of the target (:func:`pinocal.vision.render.render`, as
``pinocal simulate --observation pixels --images`` renders it), taken every ``every``-th tick.
Faults for the tests:
``tracker_alive``, ``joints_alive``, ``stuck`` (the arm never arrives).

:class:`SimulatedLink` is a :class:`~pinocal.ros.capture_loop.Link` over it on a virtual clock
(no ROS, no waiting); :mod:`pinocal.ros.simulated_arm_node` puts it on ROS topics.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.model.error_models.base import ErrorModel
from pinocal.model.error_models.compliance import CompliantErrorModel
from pinocal.model.error_models.generic import GenericErrorModel
from pinocal.model.robot import (
    Robot,
    angles_from_configuration,
    camera_pose,
    configuration_from_angles,
)
from pinocal.ros.capture_loop import Measurement
from pinocal.ros.matching import JointHistory
from pinocal.simulation.camera import NoiseModel
from pinocal.simulation.compliance import inject_compliance
from pinocal.simulation.sensors import default_tracker, random_markers, simulate_sensor
from pinocal.vision.intrinsics import Intrinsics
from pinocal.vision.render import Texture, render, texture
from pinocal.vision.targets import Target


@dataclass(frozen=True)
class ArmTruth:
    """The real arm and its sensor.

    Attributes:
        model: The error model of the truth (compliant for an arm that bends under gravity).
        p: Its true parameters.
        frame: The fixed frame in the base: tracker oMw or target oMt [m].
        kind: The observation kind.
        noise: The sensor noise.
        markers: Marker positions in the measured frame (point kind), (K, 3) [m].
        target: The target the camera sees (pixels; ``frame`` is then its pose oMt).
        intrinsics: The camera (pixels; its image size is the rendered one).
        every: The sensor measures every ``every``-th tick of the joint states (a camera slower
            than the encoders).
    """

    model: ErrorModel
    p: np.ndarray
    frame: pin.SE3
    kind: str = "tool-in-tracker"
    noise: NoiseModel = field(default_factory=NoiseModel)
    markers: np.ndarray | None = None
    target: Target | None = None
    intrinsics: Intrinsics | None = None
    every: int = 1

    @cached_property
    def robot(self) -> Robot:
        """The true geometry."""
        return self.model.apply(self.p)

    def seen(self, qs: np.ndarray) -> np.ndarray:
        """The configurations the links take at joint readings qs (N, nq) (deflected)."""
        if isinstance(self.model, CompliantErrorModel):
            return self.model.deflect(self.p, qs)
        return np.atleast_2d(qs)

    def measure(
        self, q: np.ndarray, rng: np.random.Generator
    ) -> list[tuple[int | None, np.ndarray]]:
        """One noisy measurement at reading q (nq,): (marker or None, xyz (+ quaternion)), or
        for pixels (None, the grey image (H, W) uint8)."""
        if self.kind == "pixels":
            return [(None, self._image(q, rng))]
        raw = simulate_sensor(
            self.kind, self.robot, self.seen(q[None]), self.frame, rng, self.noise, 1, self.markers
        )[0]
        if self.kind == "point-in-tracker":
            return [(int(i), np.asarray(x)) for i, x in raw]
        return [(None, pin.SE3ToXYZQUAT(T)) for T in raw]

    @cached_property
    def _board(self) -> Texture:
        if self.target is None or self.intrinsics is None:
            raise InvalidInput("the pixels kind needs the target and the intrinsics")
        return texture(self.target)

    def _image(self, q: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        board = self._board
        robot = self.robot
        cMt = camera_pose(robot, robot.model.createData(), self.seen(q[None])[0]).actInv(self.frame)
        return render(self.target, self.intrinsics, cMt, rng, board=board)  # type: ignore[arg-type]


class ArmSimulation:
    """The arm in time (see the module docstring).

    Args:
        truth: The arm.
        start: Its first joint values, one per joint [rad or m].
        rng: The sensor noise.
        lag: Time constant of the joints' first-order lag [s].
        latency: Delay of a measurement's delivery after its stamp [s].
        step: Integration step [s].
    """

    def __init__(
        self,
        truth: ArmTruth,
        start: np.ndarray,
        rng: np.random.Generator,
        lag: float = 0.01,
        latency: float = 0.01,
        step: float = 5e-4,
    ):
        self.truth, self.rng, self.lag, self.latency, self.step = truth, rng, lag, latency, step
        self.angles = np.asarray(start, dtype=float).copy()
        self.t = 0.0
        self._from, self._to, self._t0, self._duration = self.angles, self.angles, 0.0, 0.0
        self.tracker_alive = True
        self.joints_alive = True
        self.stuck = False

    def command(self, angles: np.ndarray, duration: float, t: float) -> None:
        """Move to ``angles`` in ``duration`` [s], starting at time t."""
        self.advance(t)
        self._from, self._to = self.angles.copy(), np.asarray(angles, dtype=float).copy()
        self._t0, self._duration = t, max(float(duration), 0.0)

    def reference(self, t: float) -> np.ndarray:
        """The commanded joint values at time t (the straight line)."""
        if self._duration <= 0 or t >= self._t0 + self._duration:
            return self._to
        w = max(t - self._t0, 0.0) / self._duration
        return (1 - w) * self._from + w * self._to

    def arrived(self, tolerance: float = 1e-9) -> bool:
        """Whether the motion is over and every joint within ``tolerance`` of its command."""
        done = self.t >= self._t0 + self._duration
        return done and float(np.abs(self.angles - self._to).max(initial=0.0)) <= tolerance

    def advance(self, t: float) -> None:
        """Integrate the lag up to time t."""
        while self.t < t:
            if self.t >= self._t0 + self._duration:  # a constant reference: the exact decay
                dt, self.t = t - self.t, t
            else:
                dt = min(self.step, t - self.t)
                self.t += dt
            if not self.stuck:
                self.angles = self.angles + (self.reference(self.t) - self.angles) * (
                    1 - np.exp(-dt / self.lag)
                )

    def configuration(self) -> np.ndarray:
        """The joint readings as a configuration (nq,)."""
        if self.truth.robot.model.nq == len(self.angles):  # no continuous joint
            return self.angles.copy()
        return configuration_from_angles(self.truth.robot, self.angles[None])[0]

    def true_pose(self) -> pin.SE3:
        """Where the measured frame is now, noise-free: oMt [m] in the base."""
        robot = self.truth.robot
        return camera_pose(
            robot, robot.model.createData(), self.truth.seen(self.configuration()[None])[0]
        )

    def measure(self) -> list[tuple[int | None, np.ndarray]]:
        """A noisy measurement of the current state."""
        return self.truth.measure(self.configuration(), self.rng)


class SimulatedLink:
    """A :class:`~pinocal.ros.capture_loop.Link` to an :class:`ArmSimulation` on a virtual clock.

    Args:
        arm: The simulation.
        rate: Joint states and measurements per second [Hz].
        topics: The measurement topic names (one per marker for the point kind).
    """

    def __init__(
        self, arm: ArmSimulation, rate: float = 100.0, topics: tuple[str, ...] = ("/pose",)
    ):
        self.arm, self.period, self.topics = arm, 1.0 / rate, topics
        self.history = JointHistory()
        self._clock = 0.0
        self._next = 0.0
        self._in_flight: deque[Measurement] = deque()
        self._inbox: list[Measurement] = []
        self._ticks = 0

    def now(self) -> float:
        return self._clock

    def spin(self, seconds: float) -> None:
        end = self._clock + seconds
        while self._next <= end:
            self._tick(self._next)
            self._next += self.period
        self._clock = end
        while self._in_flight and self._in_flight[0].received <= end:
            self._inbox.append(self._in_flight.popleft())

    def _tick(self, t: float) -> None:
        self.arm.advance(t)
        if self.arm.joints_alive:
            self.history.add(t, self.arm.angles, t)
        self._ticks += 1
        if self.arm.tracker_alive and (self._ticks - 1) % self.arm.truth.every == 0:
            for marker, values in self.arm.measure():
                topic = self.topics[0 if marker is None else marker]
                self._in_flight.append(Measurement(topic, t, t + self.arm.latency, marker, values))

    def send(self, angles: np.ndarray, duration: float) -> None:
        self.arm.command(angles, duration, self._clock)

    def take(self) -> list[Measurement]:
        out, self._inbox = self._inbox, []
        return out


def angles_of(robot: Robot, q: np.ndarray) -> np.ndarray:
    """One value per joint of configuration q (nq,)."""
    return angles_from_configuration(robot, np.asarray(q, dtype=float)[None])[0]


def make_truth(
    robot: Robot,
    rng: np.random.Generator,
    kind: str = "tool-in-tracker",
    sigma_length: float = 1e-3,
    sigma_angle: float = 1e-3,
    compliance_scale: float = 1.0,
    noise: NoiseModel | None = None,
    n_markers: int = 3,
) -> ArmTruth:
    """A random real arm seen by a tracker in front of it.

    Args:
        robot: The nominal robot.
        rng: Draws the errors, the compliance, the tracker and the markers.
        kind: ``tool-in-tracker`` or ``point-in-tracker``.
        sigma_length: Placement errors' standard deviation on lengths [m].
        sigma_angle: ... on angles [rad].
        compliance_scale: RMS deflection per joint [mrad]; 0 for a rigid arm.
        noise: The tracker's noise (default 0.1 mm, 0.1 mrad).
        n_markers: Markers (point kind).
    """
    geometric = GenericErrorModel(robot)
    sigma = np.array([sigma_length if u == "m" else sigma_angle for u in geometric.units])
    p_geometric = rng.normal(0.0, 1.0, geometric.size) * sigma
    model, p = inject_compliance(geometric, p_geometric, rng, compliance_scale)
    markers = random_markers(n_markers, rng) if kind == "point-in-tracker" else None
    return ArmTruth(
        model, p, default_tracker(robot, rng, 200), kind, noise or NoiseModel(1e-4, 1e-4), markers
    )
