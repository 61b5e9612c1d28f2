"""The simulated arm on ROS topics: a stand-in for a driver and a tracker (tests, benchmark).

An :class:`~pinocal.ros.simulated_arm.ArmSimulation` advanced on the node's clock by a timer at
``rate``: each tick publishes ``/joint_states`` (``sensor_msgs/JointState``) and, unless the
tracker is stopped, a measurement per topic (``geometry_msgs/PoseStamped`` in the tracker frame,
or one ``PointStamped`` per marker) stamped with the instant it was true and published once its
``latency`` has passed; for the ``pixels`` kind a ``sensor_msgs/Image`` (mono8, the rendered
target) every ``truth.every``-th tick, with the camera's ``sensor_msgs/CameraInfo`` on
``camera_info``. ``JointTrajectory`` messages on the command topic move it to their last
point in that point's ``time_from_start``.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from pinocal.ros import COMMAND_TOPIC, import_rclpy
from pinocal.ros.context import now, seconds
from pinocal.ros.simulated_arm import ArmSimulation


class SimulatedArmNode:
    """See the module docstring.

    Args:
        context: The rclpy context.
        arm: The simulation (its time 0 is the node's start).
        joint_names: The robot's joints, in order.
        topics: Measurement topics (one per marker for the point kind).
        joint_states: The joint state topic.
        command: The trajectory topic.
        rate: Ticks per second [Hz].
        frame_id: The measurements' frame.
        camera_info: The ``CameraInfo`` topic (pixels).
    """

    def __init__(
        self,
        context: Any,
        arm: ArmSimulation,
        joint_names: tuple[str, ...],
        topics: tuple[str, ...] = ("/pose",),
        joint_states: str = "/joint_states",
        command: str = COMMAND_TOPIC,
        rate: float = 100.0,
        frame_id: str = "tracker",
        camera_info: str = "/camera_info",
    ):
        rclpy = import_rclpy()
        from geometry_msgs.msg import PointStamped, PoseStamped
        from sensor_msgs.msg import CameraInfo, Image, JointState
        from trajectory_msgs.msg import JointTrajectory

        self.arm, self.joint_names, self.frame_id = arm, joint_names, frame_id
        self.node = rclpy.create_node("pinocal_simulated_arm", context=context)
        self.origin = now(self.node) - arm.t  # the arm's clock carries on
        kind = {"point-in-tracker": PointStamped, "pixels": Image}.get(arm.truth.kind, PoseStamped)
        self.info = None
        if arm.truth.kind == "pixels" and arm.truth.intrinsics is not None:
            self.info = self.node.create_publisher(CameraInfo, camera_info, 10)
            self._info = _camera_info(CameraInfo, arm.truth.intrinsics)
        self.measured = [self.node.create_publisher(kind, t, 10) for t in topics]
        self.states = self.node.create_publisher(JointState, joint_states, 10)
        self.node.create_subscription(JointTrajectory, command, self._on_command, 10)
        self._in_flight: deque[tuple[float, int, Any]] = deque()
        self._types = (JointState, kind)
        self.commands = 0
        self._ticks = 0
        self.node.create_timer(1.0 / rate, self._tick)

    def _stamp(self, t: float) -> Any:
        from builtin_interfaces.msg import Time

        whole = int(t)
        return Time(sec=whole, nanosec=int((t - whole) * 1e9))

    def _on_command(self, msg: Any) -> None:
        if not msg.points:
            return
        index = {name: k for k, name in enumerate(msg.joint_names)}
        point = msg.points[-1]
        angles = np.array([point.positions[index[n]] for n in self.joint_names])
        self.arm.command(angles, seconds(point.time_from_start), now(self.node) - self.origin)
        self.commands += 1

    def _tick(self) -> None:
        JointState, kind = self._types
        t = now(self.node)
        self.arm.advance(t - self.origin)
        stamp = self._stamp(t)
        if self.arm.joints_alive:
            state = JointState(name=list(self.joint_names), position=self.arm.angles.tolist())
            state.header.stamp = stamp
            self.states.publish(state)
        self._ticks += 1
        if self.arm.tracker_alive and (self._ticks - 1) % self.arm.truth.every == 0:
            for marker, values in self.arm.measure():
                msg = kind()
                msg.header.stamp, msg.header.frame_id = stamp, self.frame_id
                if self.arm.truth.kind == "pixels":
                    image = np.ascontiguousarray(values, dtype=np.uint8)
                    msg.height, msg.width = image.shape
                    msg.encoding, msg.step, msg.data = "mono8", image.shape[1], image.tobytes()
                    if self.info is not None:
                        self._info.header.stamp = stamp
                        self.info.publish(self._info)
                elif marker is None:
                    p, o = msg.pose.position, msg.pose.orientation
                    p.x, p.y, p.z, o.x, o.y, o.z, o.w = (float(v) for v in values)
                else:
                    msg.point.x, msg.point.y, msg.point.z = (float(v) for v in values)
                self._in_flight.append((t + self.arm.latency, marker or 0, msg))
        while self._in_flight and self._in_flight[0][0] <= t + 1e-4:
            _, k, msg = self._in_flight.popleft()
            self.measured[k].publish(msg)

    def destroy(self) -> None:
        """Destroy the node."""
        self.node.destroy_node()


def _camera_info(message: Any, intrinsics: Any) -> Any:
    """A ``CameraInfo`` of the intrinsics."""
    from pinocal.vision.intrinsics import camera_info_dict

    data = camera_info_dict(intrinsics)
    info = message(width=int(intrinsics.width), height=int(intrinsics.height))
    info.k = [float(v) for v in data["camera_matrix"]["data"]]
    info.d = [float(v) for v in data["distortion_coefficients"]["data"]]
    info.distortion_model = str(data["distortion_model"])
    return info
