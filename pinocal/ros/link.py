"""The capture's :class:`~pinocal.ros.capture_loop.Link` over rclpy: a node that listens to
``/joint_states`` and the measurement topics and publishes ``JointTrajectory`` commands.

- joint states: ``sensor_msgs/JointState`` (the robot's joints looked up by name; other joints
  ignored), stamped by the driver;
- measurements: ``geometry_msgs/PoseStamped`` (pose kinds) or ``geometry_msgs/PointStamped``
  (``point-in-tracker``: one topic per marker, marker id = the topic's index), sensor-data QoS
  (best effort: it also hears reliable publishers);
- images (``pixels``): ``sensor_msgs/Image`` (mono8, bgr8, rgb8, mono16), sensor-data QoS, and
  the camera's ``sensor_msgs/CameraInfo`` (the latest intrinsics in :attr:`RosLink.intrinsics`);
- commands: ``trajectory_msgs/JointTrajectory`` of one point (ros2_control's
  joint_trajectory_controller listens on ``~/joint_trajectory``).
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from pinocal.ros import COMMAND_TOPIC, import_rclpy
from pinocal.ros.capture_loop import Measurement
from pinocal.ros.context import duration_message, now, seconds
from pinocal.ros.matching import JointHistory
from pinocal.vision.intrinsics import Intrinsics

log = logging.getLogger(__name__)


class RosLink:
    """See the module docstring.

    Args:
        context: The rclpy context.
        joint_names: The robot's joints, in order.
        kind: The observation kind.
        topics: The measurement topics.
        joint_states: The joint state topic.
        command: The trajectory topic.
        camera_info: The ``CameraInfo`` topic (pixels; None: not listened to).
    """

    def __init__(
        self,
        context: Any,
        joint_names: tuple[str, ...],
        kind: str,
        topics: tuple[str, ...],
        joint_states: str = "/joint_states",
        command: str = COMMAND_TOPIC,
        camera_info: str | None = None,
    ):
        rclpy = import_rclpy()
        from geometry_msgs.msg import PointStamped, PoseStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import CameraInfo, Image, JointState
        from trajectory_msgs.msg import JointTrajectory

        self.intrinsics: Intrinsics | None = None
        self.joint_names, self.topics, self.history = joint_names, topics, JointHistory()
        self.node = rclpy.create_node("pinocal_capture", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._inbox: list[Measurement] = []
        self._warned = False
        self.node.create_subscription(
            JointState, joint_states, self._joint_state, qos_profile_sensor_data
        )
        points = kind == "point-in-tracker"
        message = {"point-in-tracker": PointStamped, "pixels": Image}.get(kind, PoseStamped)
        for k, topic in enumerate(topics):
            self.node.create_subscription(
                message,
                topic,
                lambda msg, t=topic, m=(k if points else None): self._measured(t, m, msg),
                qos_profile_sensor_data,
            )
        if kind == "pixels" and camera_info is not None:
            self.node.create_subscription(CameraInfo, camera_info, self._camera_info, 10)
        self._trajectory = JointTrajectory
        self.publisher = self.node.create_publisher(JointTrajectory, command, 10)

    def _joint_state(self, msg: Any) -> None:
        index = {name: k for k, name in enumerate(msg.name)}
        if any(name not in index for name in self.joint_names) or len(msg.position) < len(index):
            if not self._warned:
                missing = [n for n in self.joint_names if n not in index]
                log.warning("/joint_states without joint(s) %s: ignored", ", ".join(missing))
                self._warned = True
            return
        values = np.array([msg.position[index[name]] for name in self.joint_names])
        self.history.add(seconds(msg.header.stamp), values, self.now())

    def _camera_info(self, msg: Any) -> None:
        from pinocal.vision.intrinsics import from_camera_info

        self.intrinsics = from_camera_info(msg)

    def _measured(self, topic: str, marker: int | None, msg: Any) -> None:
        if hasattr(msg, "encoding"):  # sensor_msgs/Image
            values = image_array(msg)
        elif marker is None:
            p, o = msg.pose.position, msg.pose.orientation
            values = np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w])
        else:
            values = np.array([msg.point.x, msg.point.y, msg.point.z])
        self._inbox.append(
            Measurement(topic, seconds(msg.header.stamp), self.now(), marker, values)
        )

    def now(self) -> float:
        return now(self.node)

    def spin(self, seconds_: float) -> None:
        self.executor.spin_once(timeout_sec=seconds_)

    def send(self, angles: np.ndarray, duration: float) -> None:
        from trajectory_msgs.msg import JointTrajectoryPoint

        msg = self._trajectory()
        msg.joint_names = list(self.joint_names)
        msg.points = [
            JointTrajectoryPoint(
                positions=[float(v) for v in angles], time_from_start=duration_message(duration)
            )
        ]
        self.publisher.publish(msg)

    def take(self) -> list[Measurement]:
        out, self._inbox = self._inbox, []
        return out

    def close(self) -> None:
        """Destroy the node."""
        self.executor.shutdown()
        self.node.destroy_node()


def image_array(msg: Any) -> np.ndarray:
    """The pixels of a ``sensor_msgs/Image``: (H, W) grey or (H, W, 3) BGR."""
    from pinocal.exceptions import InvalidInput

    channels = {"mono8": (1, np.uint8), "mono16": (1, np.uint16), "bgr8": (3, np.uint8),
                "rgb8": (3, np.uint8)}  # fmt: skip
    if msg.encoding not in channels:
        raise InvalidInput(
            f"image encoding {msg.encoding!r} not supported; valid: {', '.join(channels)}"
        )
    n, dtype = channels[msg.encoding]
    raw = np.frombuffer(bytes(msg.data), dtype=dtype)
    if msg.is_bigendian != (raw.dtype.byteorder == ">") and raw.itemsize > 1:
        raw = raw.byteswap()
    rows = raw.reshape(msg.height, msg.step // raw.itemsize)[:, : msg.width * n]
    image = rows.reshape(msg.height, msg.width, n) if n > 1 else rows.copy()
    return image[..., ::-1].copy() if msg.encoding == "rgb8" else image
