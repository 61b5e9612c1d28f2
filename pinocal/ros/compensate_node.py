"""``pinocal ros compensate``: a node that republishes every ``JointTrajectory`` compensated.

It takes the trajectories on ``input`` (what a planner sends), compensates every point's positions
(:class:`pinocal.ros.trajectory.Compensator`) and publishes them on ``output`` (the controller's
topic), with the same header, joint names, velocities, accelerations and times. A trajectory it
refuses (a point unreachable or beyond the limits, a joint missing) is not published; the error is
logged with the reason.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pinocal.exceptions import PinocalError
from pinocal.geometric_compensation import IkOptions, load_calibrated_arm
from pinocal.ros import COMMAND_TOPIC, import_rclpy
from pinocal.ros.context import serve_node
from pinocal.ros.trajectory import Compensator

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CompensateOptions:
    """Everything ``pinocal ros compensate`` takes.

    Attributes:
        calibration: A ``pinocal calibrate`` folder (or its calibration.json).
        mode: ``compliance`` or ``geometry`` (:mod:`pinocal.ros.trajectory`).
        input: The topic the planner publishes on.
        output: The controller's topic.
        ik: The geometric IK's tolerances.
        domain_id: The ROS domain id (None: ``ROS_DOMAIN_ID``).
    """

    calibration: Path
    mode: str = "compliance"
    input: str = "/pinocal/joint_trajectory"
    output: str = COMMAND_TOPIC
    ik: IkOptions = field(default_factory=IkOptions)
    domain_id: int | None = None


class CompensateNode:
    """The node (see the module docstring); ``handled``/``refused`` count trajectories and
    ``latencies`` hold each one's compute time [s]."""

    def __init__(self, context: Any, compensator: Compensator, input: str, output: str):
        rclpy = import_rclpy()
        from trajectory_msgs.msg import JointTrajectory

        self.compensator = compensator
        self.node = rclpy.create_node("pinocal_compensate", context=context)
        self.publisher = self.node.create_publisher(JointTrajectory, output, 10)
        self.node.create_subscription(JointTrajectory, input, self._on_trajectory, 10)
        self.handled, self.refused = 0, 0
        self.latencies: list[float] = []

    def _on_trajectory(self, msg: Any) -> None:
        start = time.perf_counter()
        try:
            positions = self.compensator.points(msg.joint_names, [p.positions for p in msg.points])
        except PinocalError as exc:
            self.refused += 1
            log.error("trajectory of %d points not sent: %s", len(msg.points), exc)
            return
        for point, values in zip(msg.points, positions, strict=True):
            point.positions = [float(v) for v in values]
        self.publisher.publish(msg)
        self.handled += 1
        self.latencies.append(time.perf_counter() - start)

    def destroy(self) -> None:
        """Destroy the node."""
        self.node.destroy_node()


def compensator_of(options: CompensateOptions) -> Compensator:
    """The compensator of the options' calibration (checked before any ROS)."""
    return Compensator(load_calibrated_arm(options.calibration), options.mode, options.ik)


def serve(options: CompensateOptions, ready: Any = None) -> None:
    """Run the node until Ctrl-C (``KeyboardInterrupt``); ``ready(node)`` is called once up."""
    compensator = compensator_of(options)
    serve_node(
        options.domain_id,
        lambda context: CompensateNode(context, compensator, options.input, options.output),
        ready,
    )
