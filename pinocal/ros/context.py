"""An rclpy context for one job: its own domain id if asked, Python's Ctrl-C, shut down after.

rclpy's own signal handler would turn Ctrl-C into a shutdown of every context; pinocal's jobs
want the ``KeyboardInterrupt`` instead (the capture keeps its complete poses and exits 130), so
it is not installed. ``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE`` are read from the
environment as by any ROS 2 process.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from pinocal.ros import import_rclpy


@contextmanager
def ros_context(domain_id: int | None = None) -> Iterator[Any]:
    """An initialised ``rclpy.context.Context``, shut down on exit."""
    rclpy = import_rclpy()
    from rclpy.signals import SignalHandlerOptions

    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    try:
        yield context
    finally:
        context.try_shutdown()


def seconds(stamp: Any) -> float:
    """A ``builtin_interfaces/Time`` in seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


def duration_message(t: float) -> Any:
    """A ``builtin_interfaces/Duration`` of t seconds."""
    from builtin_interfaces.msg import Duration

    whole = int(t)
    return Duration(sec=whole, nanosec=int(round((t - whole) * 1e9)) % 1_000_000_000)


def now(node: Any) -> float:
    """The node's clock, in seconds."""
    return node.get_clock().now().nanoseconds * 1e-9
