"""What ``pinocal ros capture`` visits and in which order, all refused before the arm moves.

The plan file (``pinocal plan``'s CSV, or any measurement file: ``pose`` and the joint columns) is
read with its pose ids; every row must be within the URDF limits and free of self-collision (the
robot's collision geometry, :class:`pinocal.plan.self_collision.SelfCollision`), or nothing moves.
The poses still to visit are ordered for short joint motions from the arm's current state
(:func:`pinocal.plan.tour.tour`); each motion's duration comes from the speed cap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pinocal.exceptions import InvalidInput
from pinocal.model.chain import is_unbounded
from pinocal.model.robot import (
    Robot,
    angles_from_configuration,
    configuration_from_angles,
)
from pinocal.plan.planfile import parse_plan_poses
from pinocal.plan.tour import tour


@dataclass(frozen=True)
class Plan:
    """The configurations to capture.

    Attributes:
        ids: The plan's pose ids, (N,) int (written as the measurement file's ``pose``).
        qs: Their configurations, (N, nq) [rad or m].
    """

    ids: np.ndarray
    qs: np.ndarray


@dataclass(frozen=True)
class Motion:
    """One move of the capture: to pose ``pose_id``, joint values ``angles`` [rad or m] (one per
    joint), the largest joint move ``distance`` [rad or m] and its ``duration`` [s]."""

    pose_id: int
    angles: np.ndarray
    distance: float
    duration: float


def parse_plan_ids(text: str, robot: Robot, source: str = "<text>") -> Plan:
    """The plan's pose ids and configurations
    (:func:`pinocal.plan.planfile.parse_plan_poses`, which says what it refuses)."""
    return Plan(*parse_plan_poses(text, robot, source))


def check_collisions(plan: Plan, free: object, source: str = "plan") -> None:
    """Refuse a plan with any pose in collision.

    Args:
        plan: The plan.
        free: A callable ``free(q) -> bool`` (e.g. ``SelfCollision(robot, rng).free``).
        source: The plan's name, for the message.

    Raises:
        InvalidInput: Naming every pose in collision.
    """
    bad = [int(i) for i, q in zip(plan.ids, plan.qs, strict=True) if not free(q)]  # type: ignore[operator]
    if bad:
        raise InvalidInput(
            f"{source}: pose(s) {', '.join(map(str, bad))} in self-collision; nothing was "
            "moved (remove them from the plan, or re-plan)"
        )


def joint_steps(robot: Robot, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """b - a per joint [rad or m], one value per joint, continuous ones wrapped to [-pi, pi]."""
    d = np.atleast_1d(np.asarray(b, dtype=float) - np.asarray(a, dtype=float))
    wrap = np.array([is_unbounded(j) for j in robot.model.joints[1:]])
    d[..., wrap] = (d[..., wrap] + np.pi) % (2 * np.pi) - np.pi
    return d


def motions(
    robot: Robot,
    plan: Plan,
    start: np.ndarray,
    max_speed: float,
    min_duration: float = 0.0,
    skip: frozenset[int] = frozenset(),
) -> list[Motion]:
    """The moves through the plan's poses not in ``skip``, ordered from ``start``.

    Args:
        robot: The arm.
        plan: The plan.
        start: Where the arm is: one value per joint [rad or m] (a ``/joint_states`` reading).
        max_speed: Speed cap of every joint [rad/s or m/s], > 0.
        min_duration: Shortest motion [s].
        skip: Pose ids already captured (``--resume``).
    """
    if not max_speed > 0:
        raise InvalidInput(f"the speed cap must be > 0 rad/s, got {max_speed}")
    keep = np.array([int(i) not in skip for i in plan.ids], dtype=bool)
    ids, qs = plan.ids[keep], plan.qs[keep]
    if len(ids) == 0:
        return []
    start_q = configuration_from_angles(robot, np.asarray(start, dtype=float)[None])[0]
    order = tour(robot, qs, start_q)
    angles = angles_from_configuration(robot, qs[order])
    out, here = [], np.asarray(start, dtype=float)
    for pose_id, there in zip(ids[order], angles, strict=True):
        distance = float(np.abs(joint_steps(robot, here, there)).max(initial=0.0))
        out.append(Motion(int(pose_id), there, distance, max(distance / max_speed, min_duration)))
        here = there
    return out


def describe(motions_: list[Motion], robot: Robot) -> str:
    """``--dry-run``'s text: one line per motion."""
    lines = [f"{len(motions_)} motions (pose id, largest joint move, duration):"]
    for k, m in enumerate(motions_, start=1):
        lines.append(
            f"{k:4d}. pose {m.pose_id}: {m.distance:.3f} rad in {m.duration:.2f} s -> "
            + ", ".join(f"{n}={v:.4f}" for n, v in zip(robot.joint_names, m.angles, strict=True))
        )
    lines.append(f"total motion time {sum(m.duration for m in motions_):.1f} s")
    return "\n".join(lines)
