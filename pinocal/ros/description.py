"""``pinocal ros description``: the corrected URDF on ``/robot_description``, transient local.

robot_state_publisher and MoveIt read the robot's URDF from a ``std_msgs/String`` on
``/robot_description`` published with a transient-local, reliable QoS of depth 1: a node that
starts later still gets the last message. This publishes the corrected URDF of a ``pinocal
calibrate`` folder once and keeps the node alive until Ctrl-C.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pinocal.exceptions import InvalidInput
from pinocal.io import read_text_file
from pinocal.ros import import_rclpy
from pinocal.ros.context import serve_node


@dataclass(frozen=True)
class DescriptionOptions:
    """Attributes:
    calibration: A ``pinocal calibrate`` folder.
    topic: Where to publish.
    domain_id: The ROS domain id (None: ``ROS_DOMAIN_ID``).
    """

    calibration: Path
    topic: str = "/robot_description"
    domain_id: int | None = None


def corrected_urdf_text(folder: str | Path) -> tuple[Path, str]:
    """The corrected URDF's path and text of a calibrate folder.

    Raises:
        InvalidInput: No calibration.json, or no corrected URDF (the fit failed).
    """
    folder = Path(folder)
    if folder.suffix == ".json":
        folder = folder.parent
    record = json.loads(read_text_file(folder / "calibration.json", "calibration file"))
    if "corrected_urdf" not in record:
        raise InvalidInput(f"{folder}: no corrected URDF: the calibration did not succeed")
    path = folder / record["corrected_urdf"]
    return path, read_text_file(path, "corrected URDF")


def description_qos() -> Any:
    """Transient local, reliable, depth 1: what robot_state_publisher publishes with."""
    import_rclpy()
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
    )


class DescriptionNode:
    """Publishes ``text`` once on ``topic`` (latched)."""

    def __init__(self, context: Any, text: str, topic: str = "/robot_description"):
        rclpy = import_rclpy()
        from std_msgs.msg import String

        self.node = rclpy.create_node("pinocal_description", context=context)
        self.publisher = self.node.create_publisher(String, topic, description_qos())
        self.publisher.publish(String(data=text))

    def destroy(self) -> None:
        """Destroy the node."""
        self.node.destroy_node()


def serve(options: DescriptionOptions, ready: Any = None) -> None:
    """Publish and keep the node alive until Ctrl-C (``KeyboardInterrupt``)."""
    _, text = corrected_urdf_text(options.calibration)
    serve_node(
        options.domain_id, lambda context: DescriptionNode(context, text, options.topic), ready
    )
