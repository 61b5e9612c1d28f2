"""The order to visit the planned configurations: short joint motion between neighbours.

An open path through the configurations, from a start configuration, in joint space: a
nearest-neighbour tour, then 2-opt (reverse any segment that shortens the path) until no reversal
helps. The distance between two configurations is the Euclidean norm of their joint differences
[rad or m], a continuous joint's difference wrapped to [-pi, pi].
"""

from __future__ import annotations

import numpy as np

from pinocal.model.chain import is_unbounded
from pinocal.model.robot import Robot, angles_from_configuration


def joint_distances(robot: Robot, qs: np.ndarray) -> np.ndarray:
    """Pairwise joint-space distances of configurations qs (N, nq), shape (N, N)."""
    angles = angles_from_configuration(robot, qs)
    diff = angles[:, None, :] - angles[None, :, :]
    wrap = np.array([is_unbounded(j) for j in robot.model.joints[1:]])
    diff[:, :, wrap] = (diff[:, :, wrap] + np.pi) % (2 * np.pi) - np.pi
    return np.linalg.norm(diff, axis=2)


def path_length(D: np.ndarray, order: np.ndarray) -> float:
    """Length of the open path visiting ``order`` through the distance matrix D."""
    order = np.asarray(order, dtype=int)
    return float(np.sum(D[order[:-1], order[1:]]))


def nearest_neighbour(D: np.ndarray, start: int) -> np.ndarray:
    """A path from ``start`` that always moves to the closest unvisited node."""
    n = len(D)
    order, seen = [start], np.zeros(n, dtype=bool)
    seen[start] = True
    for _ in range(n - 1):
        row = np.where(seen, np.inf, D[order[-1]])
        order.append(int(np.argmin(row)))
        seen[order[-1]] = True
    return np.array(order, dtype=int)


def two_opt(D: np.ndarray, order: np.ndarray, fixed_start: bool = True) -> np.ndarray:
    """Reverse segments of the open path while that shortens it (the first node stays first)."""
    order = np.array(order, dtype=int)
    n, first = len(order), 1 if fixed_start else 0
    improved = True
    while improved:
        improved = False
        for i in range(first, n - 1):
            for j in range(i + 1, n):
                before = D[order[i - 1], order[i]] if i > 0 else 0.0
                after = D[order[j], order[j + 1]] if j < n - 1 else 0.0
                new_before = D[order[i - 1], order[j]] if i > 0 else 0.0
                new_after = D[order[i], order[j + 1]] if j < n - 1 else 0.0
                if new_before + new_after < before + after - 1e-12:
                    order[i : j + 1] = order[i : j + 1][::-1]
                    improved = True
    return order


def tour(robot: Robot, qs: np.ndarray, start: np.ndarray | None = None) -> np.ndarray:
    """The visiting order of qs (N, nq): a permutation of range(N).

    Args:
        robot: The arm (for continuous joints).
        qs: Configurations to visit.
        start: Where the robot is before the first one (default: the first of qs).
    """
    qs = np.asarray(qs, dtype=float)
    if len(qs) < 2:
        return np.arange(len(qs))
    if start is None:
        return two_opt(joint_distances(robot, qs), nearest_neighbour(joint_distances(robot, qs), 0))
    everything = np.vstack([np.asarray(start, dtype=float)[None], qs])
    D = joint_distances(robot, everything)
    order = two_opt(D, nearest_neighbour(D, 0))
    return order[1:] - 1
