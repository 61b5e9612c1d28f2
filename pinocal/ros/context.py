"""An rclpy context for one job: its own domain id if asked, Python's Ctrl-C, shut down after.

rclpy's own signal handler would turn Ctrl-C into a shutdown of every context; pinocal's jobs
want the ``KeyboardInterrupt`` instead (the capture keeps its complete poses and exits 130), so
it is not installed. ``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE`` are read from the
environment as by any ROS 2 process.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, Protocol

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


class Served(Protocol):
    """A node object :func:`serve_node` runs: the rclpy node, and how to destroy it."""

    node: Any

    def destroy(self) -> None: ...


def serve_node(
    domain_id: int | None, make: Callable[[Any], Served], ready: Callable[[Any], object] | None
) -> None:
    """Run one node in its own context until Ctrl-C (``KeyboardInterrupt``) or a shutdown.

    Args:
        domain_id: The ROS domain id (None: ``ROS_DOMAIN_ID``).
        make: Builds the node object from the context.
        ready: Called once with the node object, when it spins (None: nothing).
    """
    import_rclpy()  # RosUnavailable, naming the extra, before rclpy's own modules
    from rclpy.executors import SingleThreadedExecutor

    with ros_context(domain_id) as context:
        node = make(context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node.node)
        if ready is not None:
            ready(node)
        try:
            while context.ok():
                executor.spin_once(timeout_sec=0.1)
        finally:
            executor.shutdown()
            node.destroy()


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
