"""The ``point-in-tracker`` kind: a fixed tracker reports marker positions on the tool.

Markers (mocap markers, laser-tracker reflectors) are fixed at unknown positions ``p_i`` in the
measured frame f; the tracker reports each one's position ``x`` in its own frame w. Nuisance: the
tracker pose ``oMw`` (6) and every marker position (3 each). The error of an entry (k, i) is

    e = oMw^-1 · oMf(q_k) · p_i - x_ki    [m], in the tracker frame,

whitened by the tracker's per-coordinate noise. The markers absorb the measured frame's own mount
(any mount change moves every p_i the same way), and one marker carries no orientation: the
identifiability analysis finds and names what this leaves unobservable.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import ClassVar

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import NotIdentifiable
from pinocal.model.engine import check_engine, compiled_module, use_compiled
from pinocal.model.kinematics import PoseStack
from pinocal.model.lie import skew
from pinocal.observations.base import (
    AXES,
    NoiseBlocks,
    Nuisance,
    ObservationKind,
    absolute_only,
    frame_correction,
)
from pinocal.observations.measurements import PointMeasurements
from pinocal.observations.words import WORDS, Words


@dataclass(frozen=True)
class PointInTracker(ObservationKind):
    """Marker positions in a fixed tracker frame (CSV ``point, x, y, z``).

    Attributes:
        measurements: The measured marker positions.
        engine: Compiled or numpy errors (:mod:`pinocal.model.engine`; the same values).
    """

    name: ClassVar[str] = "point-in-tracker"
    words: ClassVar[Words] = WORDS["point-in-tracker"]
    dim: ClassVar[int] = 3
    angular: ClassVar[tuple[bool, ...]] = (False,) * 3
    measurements: PointMeasurements
    engine: str = "auto"

    @classmethod
    def from_measurements(
        cls, measurements: PointMeasurements, formulation: str = "plate", engine: str = "auto"
    ) -> PointInTracker:
        absolute_only(cls.name, formulation)
        return cls(measurements, engine)

    def __post_init__(self) -> None:
        check_engine(self.engine)

    @property
    def nuisance_names(self) -> tuple[str, ...]:
        tracker = tuple(f"tracker.{c}" for c in AXES)
        ids = self.measurements.point_ids
        return tracker + tuple(f"marker_{i}.{c}" for i in ids for c in ("x", "y", "z"))

    def reference(self, poses: Sequence[pin.SE3]) -> Nuisance:
        return register_points(self.measurements, poses)

    def nuisance(self, xi: npt.ArrayLike, reference: Nuisance) -> Nuisance:
        xi = np.asarray(xi, dtype=float)
        frame = frame_correction(reference.frame, xi[:6])
        return Nuisance(frame, reference.points + xi[6:].reshape(-1, 3))

    def errors(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> np.ndarray:
        m = self.measurements
        kernels = self._kernels()
        if kernels is not None:
            assert nuisance.frame is not None  # the absolute formulation estimates the frame
            e = np.empty((len(m.config), 3))
            T, W = _stacked(poses, nuisance.frame)
            kernels.point_errors(T, W, m.config, m.point, _points(nuisance), m.xyz, e)
            return e
        return model_points(poses, nuisance, m.config, m.point) - m.xyz

    def _kernels(self) -> ModuleType | None:
        """The compiled kernels when the engine takes them for these rows, else None."""
        if not use_compiled(self.engine, len(self.measurements.config)):
            return None
        return compiled_module("pinocal.model.points_numba")

    def _compiled_linearise(
        self, kernels: ModuleType, poses: Sequence[pin.SE3], J: np.ndarray, xi: np.ndarray,
        nuisance: Nuisance,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
        m, (M, K) = self.measurements, (len(self.measurements.config), len(nuisance.points))
        assert nuisance.frame is not None  # the absolute formulation estimates the frame
        T, W = _stacked(poses, nuisance.frame)
        J = np.ascontiguousarray(J, dtype=float)
        e, dp, dxi = np.empty((M, 3)), np.empty((M, 3, J.shape[2])), np.empty((M, 3, 6 + 3 * K))
        Jx = pin.Jexp6(xi[:6])
        points = _points(nuisance)
        kernels.point_linearise(T, W, m.config, m.point, points, m.xyz, J, Jx, e, dp, dxi)
        return e, dp, dxi

    def linearise(
        self, poses: Sequence[pin.SE3], jacobians: np.ndarray, xi: np.ndarray, reference: Nuisance
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        xi = np.asarray(xi, dtype=float)
        nuisance = self.nuisance(xi, reference)
        kernels = self._kernels()
        if kernels is not None:
            return self._compiled_linearise(kernels, poses, jacobians, xi, nuisance)
        m, W = self.measurements, nuisance.frame
        assert W is not None  # the absolute formulation estimates the fixed frame
        R, t = _tracker_poses(PoseStack.of(poses), W)
        R, p = R[m.config], nuisance.points[m.point]  # wMf's rotation, marker of each row
        y = (R @ p[..., None])[..., 0] + t[m.config]
        M, K = len(m.config), len(nuisance.points)
        # Per entry r = (k, i): d(oMw^-1 oMf_k p_i) = R_r (v - p_i x w), R_r = R_w^T R_k; a
        # change oMw exp6(dw) moves it by -dv + y x dw; d y / d p_i = R_r.
        dp = np.concatenate([R, -R @ skew(p)], axis=2) @ jacobians[m.config]
        frame = np.concatenate([np.broadcast_to(-np.eye(3), (M, 3, 3)), skew(y)], axis=2)
        markers = np.zeros((M, 3, K, 3))
        markers[np.arange(M), :, m.point] = R
        dxi = np.concatenate([frame @ pin.Jexp6(xi[:6]), markers.reshape(M, 3, 3 * K)], axis=2)
        return y - m.xyz, dp, dxi

    def _errors_loop(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> np.ndarray:
        """:meth:`errors`, one measurement row at a time (the reference)."""
        m = self.measurements
        return _model_points_loop(poses, nuisance, m.config, m.point) - m.xyz

    def _linearise_loop(
        self, poses: Sequence[pin.SE3], jacobians: np.ndarray, xi: np.ndarray, reference: Nuisance
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`linearise`, one measurement row at a time (the reference)."""
        xi = np.asarray(xi, dtype=float)
        nuisance = self.nuisance(xi, reference)
        m, W = self.measurements, nuisance.frame
        assert W is not None  # the absolute formulation estimates the fixed frame
        y = _model_points_loop(poses, nuisance, m.config, m.point)
        M = len(m.config)
        dp = np.empty((M, 3, jacobians.shape[2]))
        dxi = np.zeros((M, 3, self.n_nuisance))
        frame_jac = pin.Jexp6(xi[:6])
        for r, (k, i) in enumerate(zip(m.config, m.point, strict=True)):
            R = W.rotation.T @ poses[k].rotation
            dp[r] = R @ np.hstack([np.eye(3), -pin.skew(nuisance.points[i])]) @ jacobians[k]
            dxi[r, :, :6] = np.hstack([-np.eye(3), pin.skew(y[r])]) @ frame_jac
            dxi[r, :, 6 + 3 * i : 9 + 3 * i] = R
        return y - m.xyz, dp, dxi

    def measure(
        self, qs: np.ndarray | None, poses: Sequence[pin.SE3], nuisance: Nuisance
    ) -> PointMeasurements:
        m = self.measurements
        if qs is None:
            qs, config, point = m.qs, m.config, m.point
        else:  # every marker seen at every configuration
            K = len(nuisance.points)
            config, point = np.repeat(np.arange(len(qs)), K), np.tile(np.arange(K), len(qs))
        xyz = model_points(poses, nuisance, config, point)
        ones = np.ones(len(xyz), dtype=int)
        ids = m.point_ids if len(m.point_ids) == len(nuisance.points) else tuple(range(K))
        return PointMeasurements(np.asarray(qs), config, point, xyz, ones, m.joint_names, ids)

    def noise_jacobian(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> np.ndarray:
        return self.noise_blocks(poses, nuisance).dense()

    def noise_blocks(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> NoiseBlocks:
        return NoiseBlocks.per_row(len(self.measurements.config), 3)

    def noise_variances(self, sigma_position: float, sigma_angle: float) -> np.ndarray:
        return np.repeat(sigma_position**2 / self.measurements.repetitions, 3)

    def subset(self, index: npt.ArrayLike) -> PointInTracker:
        return PointInTracker(self.measurements.subset(index), self.engine)

    def row_configurations(self) -> np.ndarray:
        return np.asarray(self.measurements.config, dtype=int)


def model_points(
    poses: Sequence[pin.SE3], nuisance: Nuisance, config: np.ndarray, point: np.ndarray
) -> np.ndarray:
    """Marker positions ``oMw^-1 oMf_k p_i`` in the tracker frame of entries (k, i), (M, 3) [m]."""
    W = nuisance.frame
    assert W is not None  # the absolute formulation estimates the fixed frame
    R, t = _tracker_poses(PoseStack.of(poses), W)
    return (R[config] @ nuisance.points[point][..., None])[..., 0] + t[config]


def _stacked(poses: Sequence[pin.SE3], oMw: pin.SE3) -> tuple[np.ndarray, np.ndarray]:
    """The kernels' layout of the poses (N, 4, 4) and of the tracker pose (1, 4, 4) [m]."""
    T = np.ascontiguousarray(PoseStack.of(poses).homogeneous, dtype=float)
    return T, oMw.homogeneous.reshape(1, 4, 4)


def _points(nuisance: Nuisance) -> np.ndarray:
    """The marker positions as the kernels read them, (K, 3) [m]."""
    return np.ascontiguousarray(nuisance.points, dtype=float)


def _tracker_poses(poses: PoseStack, oMw: pin.SE3) -> tuple[np.ndarray, np.ndarray]:
    """The measured frame in the tracker ``wMf = oMw^-1 oMf_k``: rotations (N, 3, 3),
    translations (N, 3) [m]."""
    RwT = oMw.rotation.T
    return RwT @ poses.rotations, (poses.translations - oMw.translation) @ RwT.T


def _model_points_loop(
    poses: Sequence[pin.SE3], nuisance: Nuisance, config: np.ndarray, point: np.ndarray
) -> np.ndarray:
    """:func:`model_points`, one entry at a time (the reference)."""
    W, p = nuisance.frame, nuisance.points
    assert W is not None  # the absolute formulation estimates the fixed frame
    out = [W.actInv(poses[k].act(p[i])) for k, i in zip(config, point, strict=True)]
    return np.array(out).reshape(-1, 3)


def register_points(m: PointMeasurements, poses: Sequence[pin.SE3]) -> Nuisance:
    """Tracker pose and marker positions by linear least squares, given measured-frame poses.

    Solves ``R_w x_ki + t_w - R_k p_i = t_k`` for (R_w, t_w, p_i) linearly, projects R_w onto
    SO(3), then solves again for (t_w, p_i) with R_w fixed.

    Raises:
        NotIdentifiable: Too few entries to register the tracker.
    """
    K, M = m.n_points, len(m.config)
    if 3 * M < 12 + 3 * K:
        raise NotIdentifiable(
            f"{M} marker measurements cannot place the tracker and {K} marker(s); "
            f"at least {(12 + 3 * K + 2) // 3} are needed"
        )
    A = np.zeros((3 * M, 12 + 3 * K))
    b = np.zeros(3 * M)
    for r, (k, i) in enumerate(zip(m.config, m.point, strict=True)):
        rows = slice(3 * r, 3 * r + 3)
        A[rows, :9] = np.kron(np.eye(3), m.xyz[r])  # R_w x, R_w row-major
        A[rows, 9:12] = np.eye(3)
        A[rows, 12 + 3 * i : 15 + 3 * i] = -poses[k].rotation
        b[rows] = poses[k].translation
    solution = np.linalg.lstsq(A, b, rcond=None)[0]
    U, _, Vt = np.linalg.svd(solution[:9].reshape(3, 3))
    R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    b_fixed = b - A[:, :9] @ R.ravel()
    rest = np.linalg.lstsq(A[:, 9:], b_fixed, rcond=None)[0]
    return Nuisance(pin.SE3(R, rest[:3]), rest[3:].reshape(K, 3))
