"""Hand-eye measurements: joint configurations and the plate pose seen by the camera."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput


@dataclass(frozen=True)
class Measurements:
    """Calibration data, one entry per configuration (repetitions already averaged).

    Attributes:
        qs: Joint configurations, shape (N, nq) [rad or m].
        tMc: Measured plate poses in the camera frame, shape (N, 4, 4) [m].
        repetitions: Number of averaged measurements per configuration, shape (N,).
        joint_names: Names of the joints, in the column order of ``qs``.
        spread: Standard deviation of the repetitions about their mean, as the local twist
            ``log6(mean^-1 T)`` (v [m], w [rad]), shape (N, 6); NaN where a configuration has one
            measurement; None if unknown (simulated or synthetic data).
        pose_ids: The ``pose`` id of each configuration in the measurement file, shape (N,);
            None if the data did not come from a file.
    """

    qs: np.ndarray
    tMc: np.ndarray
    repetitions: np.ndarray
    joint_names: tuple[str, ...] = ()
    spread: np.ndarray | None = None
    pose_ids: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.qs)
        if self.tMc.shape != (n, 4, 4) or self.repetitions.shape != (n,):
            raise InvalidInput(
                f"measurements: {n} configurations but tMc {self.tMc.shape}, "
                f"repetitions {self.repetitions.shape}"
            )

    def __len__(self) -> int:
        return len(self.qs)

    def pose(self, k: int) -> pin.SE3:
        """Measured plate pose tMc of configuration k."""
        return pin.SE3(self.tMc[k])

    def subset(self, index: npt.ArrayLike) -> Measurements:
        """The measurements of the configurations ``index`` (in that order)."""
        index = np.asarray(index, dtype=int)
        return Measurements(
            self.qs[index],
            self.tMc[index],
            self.repetitions[index],
            self.joint_names,
            None if self.spread is None else self.spread[index],
            None if self.pose_ids is None else self.pose_ids[index],
        )


def average_poses(poses: list[pin.SE3], iterations: int = 20, tol: float = 1e-14) -> pin.SE3:
    """The Karcher mean of poses on SE(3): the M minimising sum |log6(M^-1 T_i)|^2."""
    mean = poses[0].copy()
    for _ in range(iterations):
        step = np.mean([pin.log6(mean.actInv(T)).vector for T in poses], axis=0)
        mean = mean * pin.exp6(step)
        if np.linalg.norm(step) < tol:
            break
    return mean


@dataclass(frozen=True)
class PointMeasurements:
    """Marker positions measured by a tracker, one entry per (configuration, marker).

    Attributes:
        qs: Joint configurations, shape (N, nq) [rad or m].
        config: Configuration index of each entry, shape (M,).
        point: Marker index (0..K-1) of each entry, shape (M,).
        xyz: Measured marker positions in the tracker frame, shape (M, 3) [m] (repetitions
            averaged).
        repetitions: Number of averaged measurements of each entry, shape (M,).
        joint_names: Names of the joints, in the column order of ``qs``.
        point_ids: The marker id of each marker index, as written in the file.
        spread: Standard deviation of each entry's repetitions, shape (M, 3) [m]; NaN for a
            single measurement; None if unknown.
        pose_ids: The ``pose`` id of each configuration in the file, shape (N,); None if unknown.
    """

    qs: np.ndarray
    config: np.ndarray
    point: np.ndarray
    xyz: np.ndarray
    repetitions: np.ndarray
    joint_names: tuple[str, ...] = ()
    point_ids: tuple[int, ...] = (0,)
    spread: np.ndarray | None = None
    pose_ids: np.ndarray | None = None

    def __post_init__(self) -> None:
        m = len(self.config)
        if self.point.shape != (m,) or self.xyz.shape != (m, 3) or self.repetitions.shape != (m,):
            raise InvalidInput(
                f"point measurements: {m} entries but point {self.point.shape}, xyz "
                f"{self.xyz.shape}, repetitions {self.repetitions.shape}"
            )

    def __len__(self) -> int:
        return len(self.qs)

    @property
    def n_points(self) -> int:
        """Number of markers K."""
        return len(self.point_ids)

    def subset(self, index: npt.ArrayLike) -> PointMeasurements:
        """The entries of the configurations ``index``, renumbered in that order."""
        index = np.asarray(index, dtype=int)
        new = {int(k): i for i, k in enumerate(index)}
        rows = [r for k in index for r in np.flatnonzero(self.config == k)]
        return PointMeasurements(
            self.qs[index],
            np.array([new[int(self.config[r])] for r in rows], dtype=int),
            self.point[rows],
            self.xyz[rows],
            self.repetitions[rows],
            self.joint_names,
            self.point_ids,
            None if self.spread is None else self.spread[rows],
            None if self.pose_ids is None else self.pose_ids[index],
        )
