"""Rows measured in another frame: symmetric relabellings and mid-run redefinitions, named.

A motion-capture body whose markers get relabelled, or a symmetric board seen turned by 180°,
reports the measured frame ``M F`` instead of ``M``, with one transform ``F`` common to all the
rows it affects. Such rows are gross errors for the fit, but not a logger fault: in each of them
the residual transform ``F_k = P_k⁻¹ M_k`` (predicted ``P_k``, measured ``M_k``, in the measured
frame) is the same. So the outlier rows are clustered by ``F_k`` (:data:`ANGLE_TOLERANCE`,
:data:`OFFSET_TOLERANCE`); a cluster of two rows or more is a relabelling.

A body redefined mid-run (its origin moved in the mocap software) makes the rows after the change
consistent among themselves and with the rows before it but for one common ``F``: not outliers,
but a step in the time series of ``F_k``. :func:`mid_run_change` finds the split of the rows, in
file order, whose two sides' mean residuals differ most against their scatter.

With ``--repair-flips`` each cluster gets its own measured-frame transform, estimated from its
rows (:func:`repaired`): its measurements are expressed back in the common frame and count again.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pinocal.fit.goodness import configuration_ids
from pinocal.fit.problem import Problem
from pinocal.observations.measurements import Measurements, average_poses

#: Rows whose residual transforms differ by less than this belong to one cluster.
ANGLE_TOLERANCE = float(np.deg2rad(10.0))
OFFSET_TOLERANCE = 10e-3  # [m]
#: A step in the residuals this many times its standard error is a mid-run change.
STEP_SIGNIFICANCE = 8.0


@dataclass(frozen=True)
class Cluster:
    """Rows measured in one other frame.

    Attributes:
        rows: Their configuration indices (0-based, file order).
        pose_ids: Their ``pose`` ids.
        transform: The common ``F`` (measured = predicted · F), in the measured frame.
        kind: ``relabelling`` (outlier rows turned alike) or ``mid-run change``.
    """

    rows: tuple[int, ...]
    pose_ids: tuple[int, ...]
    transform: pin.SE3
    kind: str = "relabelling"

    @property
    def angle_deg(self) -> float:
        """Rotation of F [deg]."""
        return float(np.rad2deg(np.linalg.norm(pin.log3(self.transform.rotation))))

    @property
    def offset_mm(self) -> float:
        """Translation of F [mm]."""
        return float(1e3 * np.linalg.norm(self.transform.translation))

    def words(self) -> str:
        """What the cluster is, in a line."""
        axis = pin.log3(self.transform.rotation)
        norm = np.linalg.norm(axis)
        about = f" about {np.round(axis / norm, 2).tolist()}" if norm > 1e-9 else ""
        ids = ", ".join(str(i) for i in self.pose_ids)
        what = (
            "the measured frame relabelled (a symmetric marker body or board)"
            if self.kind == "relabelling"
            else "the measured frame redefined mid-run"
        )
        return (
            f"{self.kind}: {len(self.rows)} rows (pose ids {ids}) measured in one other frame, "
            f"turned {self.angle_deg:.1f} deg{about} and moved {self.offset_mm:.1f} mm: {what}"
        )

    def as_dict(self) -> dict:
        """The record of calibration.json."""
        return {
            "kind": self.kind,
            "rows": list(self.rows),
            "pose_ids": list(self.pose_ids),
            "angle_deg": self.angle_deg,
            "offset_mm": self.offset_mm,
            "transform": {
                "xyz": [float(v) for v in self.transform.translation],
                "quat_xyzw": [float(v) for v in pin.SE3ToXYZQUAT(self.transform)[3:]],
            },
        }


def residual_transforms(problem: Problem, x: np.ndarray) -> list[pin.SE3]:
    """``F_k = P_k⁻¹ M_k`` of each configuration of a pose kind (absolute formulation)."""
    return [pin.SE3(F) for F in residual_stack(problem, x)]


def residual_stack(problem: Problem, x: np.ndarray) -> np.ndarray:
    """:func:`residual_transforms` as one array, shape (N, 4, 4) (the kind's own prediction)."""
    poses = problem.poses(x)
    predicted = problem.kind.measure(None, poses, problem.nuisance(x))
    measured = problem.measurements
    return np.linalg.inv(predicted.tMc) @ measured.tMc  # type: ignore[union-attr]


def _close(a: pin.SE3, b: pin.SE3) -> bool:
    d = a.inverse() * b
    angle = np.linalg.norm(pin.log3(d.rotation))
    return bool(angle <= ANGLE_TOLERANCE and np.linalg.norm(d.translation) <= OFFSET_TOLERANCE)


def relabellings(
    problem: Problem, x: np.ndarray, outliers: np.ndarray, min_rows: int = 2
) -> tuple[Cluster, ...]:
    """Clusters of outlier configurations whose residual transforms agree (largest first).

    Args:
        problem: A fitted pose-kind problem with its fixed frame estimated.
        x: Its solution.
        outliers: Per configuration, whether the robust loss treats it as an outlier, (N,).
        min_rows: Smallest cluster reported.
    """
    if problem.kind.dim != 6 or problem.formulation != "plate":
        return ()
    F = residual_transforms(problem, x)
    ids = [int(i) for i in configuration_ids(problem)]
    left = [int(k) for k in np.flatnonzero(outliers)]
    clusters = []
    while left:
        seed = left.pop(0)
        members = [seed] + [k for k in left if _close(F[seed], F[k])]
        left = [k for k in left if k not in members]
        if len(members) >= min_rows:
            common = average_poses([F[k] for k in members])
            clusters.append(Cluster(tuple(members), tuple(ids[k] for k in members), common))
    return tuple(sorted(clusters, key=lambda c: -len(c.rows)))


def mid_run_change(problem: Problem, x: np.ndarray, outliers: np.ndarray) -> Cluster | None:
    """The split of the inlier rows (file order) into a first and a second part whose mean
    residual positions differ by more than :data:`STEP_SIGNIFICANCE` standard errors of the
    difference; the shorter part as a cluster, None without such a step."""
    if problem.kind.dim != 6 or problem.formulation != "plate":
        return None
    rows = [int(k) for k in np.flatnonzero(~np.asarray(outliers))]
    if len(rows) < 6:
        return None
    F = residual_stack(problem, x)
    best, split = _largest_step(F[rows, :3, 3])
    if best < STEP_SIGNIFICANCE:
        return None
    part = rows[:split] if split <= len(rows) - split else rows[split:]
    rest = sorted(set(rows) - set(part))
    ids = [int(i) for i in configuration_ids(problem)]
    step = average_poses([pin.SE3(F[k]) for k in rest]).inverse() * average_poses(
        [pin.SE3(F[k]) for k in part]
    )
    return Cluster(tuple(part), tuple(ids[k] for k in part), step, "mid-run change")


def _largest_step(t: np.ndarray) -> tuple[float, int]:
    """The split s (3 <= s <= n - 3) of the rows t, shape (n, 3) [m], whose two parts' mean
    positions differ most against their pooled scatter, and that difference in its standard
    errors (the first split of the largest); all splits at once, from cumulative sums."""
    n = len(t)
    t = t - t.mean(axis=0)  # centred: the sums of squares keep their digits
    s = np.arange(3, n - 2)
    first, squares = np.cumsum(t, axis=0), np.cumsum(np.sum(t * t, axis=1))
    sum_a, sum_b = first[s - 1], first[-1] - first[s - 1]  # (splits, 3)
    sq_a, sq_b = squares[s - 1], squares[-1] - squares[s - 1]
    n_a, n_b = s.astype(float), (n - s).astype(float)
    # n var summed over the axes = sum of squares less n |mean|^2, for each part
    spread_a = sq_a - np.sum(sum_a * sum_a, axis=1) / n_a
    spread_b = sq_b - np.sum(sum_b * sum_b, axis=1) / n_b
    scatter = np.sqrt(np.clip(spread_a + spread_b, 0.0, None) / n)
    error = scatter * np.sqrt(1 / n_a + 1 / n_b) + 1e-12
    z = np.linalg.norm(sum_a / n_a[:, None] - sum_b / n_b[:, None], axis=1) / error
    if not len(z):
        return 0.0, 0
    k = int(np.argmax(z))
    return float(z[k]), int(s[k])


def repaired(measurements: Measurements, clusters: tuple[Cluster, ...]) -> Measurements:
    """The measurements with each cluster's rows expressed back in the common frame
    (``M_k F_c⁻¹``): each cluster's transform is a nuisance estimated from its rows."""
    tMc = np.array(measurements.tMc, copy=True)
    for cluster in clusters:
        back = cluster.transform.inverse().homogeneous
        for k in cluster.rows:
            tMc[k] = tMc[k] @ back
    return dataclasses.replace(measurements, tMc=tMc)
