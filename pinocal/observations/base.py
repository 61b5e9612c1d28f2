"""What every observation kind is: a measurement model with one contract.

A kind holds its measurements and knows, given the poses ``oMf(q_k)`` of the measured frame
(camera, flange, marker carrier) and their LOCAL Jacobians ``J_k = d oMf / dp`` (from
:class:`pinocal.model.kinematics.Kinematics`):

- its errors ``e`` (rows of ``dim`` components, [m] then [rad]) and their derivatives with respect
  to the parameter errors p and to its nuisance unknowns ``xi`` (:meth:`ObservationKind.linearise`);
- its nuisance unknowns (the fixed frame: target or tracker pose, and marker positions), expressed
  as corrections ``xi`` around a reference :class:`Nuisance` found from the data
  (:meth:`ObservationKind.reference`), so ``xi = 0`` is the initial guess;
- the exact measurements of a model (:meth:`ObservationKind.measure`), which simulation and the
  zero-residual identifiability analysis both use;
- how its errors respond to its sensor's noise (:meth:`ObservationKind.noise_jacobian`),
  expressed in the sensor's own frame, for the uncertainty.

The solver sees only this contract through :class:`pinocal.fit.problem.Problem`; a new kind is a new
module here and an entry in :data:`pinocal.observations.KINDS`, and builds itself from its
measurements (:meth:`ObservationKind.from_measurements`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, cast

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.observations.words import Words

AXES = ("tx", "ty", "tz", "rx", "ry", "rz")


@dataclass(frozen=True)
class Nuisance:
    """The nuisance frames of an observation kind.

    Attributes:
        frame: The fixed frame in the URDF root: target pose ``oMt`` or tracker pose ``oMw`` [m]
            (None in the relative formulations, where it cancels).
        points: Marker positions in the measured frame, shape (K, 3) [m] (empty for pose kinds).
    """

    frame: pin.SE3 | None
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))


@dataclass(frozen=True)
class NoiseBlocks:
    """Block-sparse d(unweighted errors) / d(sensor noise).

    The sensor noise is ``n_groups`` groups of ``group`` components (one pose's (x, y, z, roll,
    pitch, yaw), one marker's (x, y, z)); error row i depends on the groups ``columns[i]`` only,
    through the blocks ``blocks[i]``. An absolute formulation has one block per row (block
    diagonal), adjacent pairs two (banded): storage is O(N), never the dense (rows * dim,
    n_noise) matrix.

    Attributes:
        blocks: Shape (n_rows, b, dim, group) [m or rad per m or rad].
        columns: Noise group of each block, shape (n_rows, b), int.
        n_groups: Number of noise groups.
    """

    blocks: np.ndarray
    columns: np.ndarray
    n_groups: int

    @property
    def group(self) -> int:
        """Components of one noise group."""
        return int(self.blocks.shape[3])

    @classmethod
    def per_row(cls, n_rows: int, dim: int) -> NoiseBlocks:
        """Errors ``model - measured`` of kinds whose every row is one measured point: row i is
        minus its own measurement's noise (marker positions, pixel coordinates)."""
        blocks = np.broadcast_to(-np.eye(dim), (n_rows, 1, dim, dim)).copy()
        return cls(blocks, np.arange(n_rows)[:, None], n_rows)

    def dense(self) -> np.ndarray:
        """The dense Jacobian, shape (n_rows * dim, n_groups * group) (tests, small data)."""
        n_rows, b, dim, g = self.blocks.shape
        D = np.zeros((n_rows, dim, self.n_groups, g))
        rows = np.arange(n_rows)
        for j in range(b):  # D[r, :, columns[r, j], :] += blocks[r, j]
            np.add.at(D.transpose(0, 2, 1, 3), (rows, self.columns[:, j]), self.blocks[:, j])
        return D.reshape(n_rows * dim, self.n_groups * g)


def frame_correction(reference: pin.SE3, xi: np.ndarray) -> pin.SE3:
    """``reference · exp6(xi)``: the fixed frame for the correction xi (v [m], w [rad])."""
    return reference * pin.exp6(np.asarray(xi, dtype=float))


def local_noise_map(T: pin.SE3) -> np.ndarray:
    """d(local twist of T) / d(x, y, z, roll, pitch, yaw) of T, shape (6, 6).

    A pose sensor reports (x, y, z, roll, pitch, yaw) of T in its own frame; its noise is Gaussian
    on those six numbers.
    """
    rpy = pin.rpy.matrixToRpy(T.rotation)
    out = np.zeros((6, 6))
    out[:3, :3] = T.rotation.T
    out[3:, 3:] = pin.rpy.computeRpyJacobian(rpy, pin.LOCAL)
    return out


#: Pitch [rad] within which of +-pi/2 :func:`local_noise_maps` leaves roll and yaw to Pinocchio
#: (its gimbal-lock branch).
GIMBAL_MARGIN = 1e-3


def local_noise_maps(T: np.ndarray) -> np.ndarray:
    """:func:`local_noise_map` of a stack of poses T, shape (N, 4, 4) -> (N, 6, 6).

    Roll, pitch and yaw as ``pin.rpy.matrixToRpy`` gives them (to ~1e-15; rows within
    :data:`GIMBAL_MARGIN` of gimbal lock are computed by it), then the LOCAL Jacobian of
    ``pin.rpy.computeRpyJacobian``: ``[[1, 0, -sp], [0, cr, sr cp], [0, -sr, cr cp]]``.
    """
    R = np.asarray(T, dtype=float)[:, :3, :3]
    roll = np.arctan2(R[:, 2, 1], R[:, 2, 2])
    pitch = np.arctan2(-R[:, 2, 0], np.sqrt(R[:, 2, 1] ** 2 + R[:, 2, 2] ** 2))
    for k in np.flatnonzero(np.abs(np.abs(pitch) - np.pi / 2) < GIMBAL_MARGIN):
        roll[k], pitch[k], _ = pin.rpy.matrixToRpy(R[k])
    sr, cr, sp, cp = np.sin(roll), np.cos(roll), np.sin(pitch), np.cos(pitch)
    out = np.zeros((len(R), 6, 6))
    out[:, :3, :3] = np.swapaxes(R, 1, 2)
    out[:, 3, 3] = 1.0
    out[:, 3, 5] = -sp
    out[:, 4, 4], out[:, 4, 5] = cr, sr * cp
    out[:, 5, 4], out[:, 5, 5] = -sr, cr * cp
    return out


class ObservationKind(ABC):
    """A measurement model and its data (see the module docstring).

    Attributes:
        name: The kind's name on the command line (``target-in-camera``, ...).
        dim: Components of one error row (6 for poses, 3 for points).
        angular: Which components of an error row are angles [rad] (the rest are lengths).
        length_unit: Unit of the other components: ``m``, or ``px`` for image coordinates (the
            noise model's ``sigma_position`` is then in px).
        words: What its frames, sensor and units are called (:mod:`pinocal.observations.words`).
    """

    name: ClassVar[str]
    words: ClassVar[Words]
    dim: ClassVar[int]
    angular: ClassVar[tuple[bool, ...]]
    length_unit: ClassVar[str] = "m"
    measurements: Any

    @classmethod
    def from_measurements(
        cls, measurements: Any, formulation: str = "plate", engine: str = "auto"
    ) -> ObservationKind:
        """The kind over ``measurements`` (its own measurement type), fitted in ``formulation``.

        This default serves the kinds fitted with their fixed frame estimated and evaluated in
        numpy; a kind with relative formulations or a compiled path (``engine``,
        :mod:`pinocal.model.engine`) overrides it.

        Raises:
            InvalidInput: A relative formulation (the kind has the ``plate`` one only).
        """
        absolute_only(cls.name, formulation)
        return cast(Any, cls)(measurements)

    @property
    def qs(self) -> np.ndarray:
        """Configurations of the measurements, shape (N, nq)."""
        return self.measurements.qs

    def __len__(self) -> int:
        return len(self.measurements)

    @property
    @abstractmethod
    def nuisance_names(self) -> tuple[str, ...]:
        """Names of the nuisance unknowns xi, in vector order."""

    @property
    def n_nuisance(self) -> int:
        """Number of nuisance unknowns."""
        return len(self.nuisance_names)

    @abstractmethod
    def reference(self, poses: Sequence[pin.SE3]) -> Nuisance:
        """The nuisance frames that best explain the data for measured-frame poses ``poses``."""

    @abstractmethod
    def nuisance(self, xi: npt.ArrayLike, reference: Nuisance) -> Nuisance:
        """The nuisance frames for the correction xi around ``reference``."""

    @abstractmethod
    def errors(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> np.ndarray:
        """Unweighted errors, shape (n_rows, dim) [m, rad]."""

    @abstractmethod
    def linearise(
        self, poses: Sequence[pin.SE3], jacobians: np.ndarray, xi: np.ndarray, reference: Nuisance
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Errors and their derivatives.

        Args:
            poses: Measured-frame poses oMf, one per configuration.
            jacobians: Their LOCAL Jacobians d oMf / dp, shape (N, 6, n).
            xi: Nuisance corrections, shape (n_nuisance,).
            reference: The nuisance reference.

        Returns:
            Errors (n_rows, dim), d errors / dp (n_rows, dim, n), d errors / dxi
            (n_rows, dim, n_nuisance).
        """

    @abstractmethod
    def measure(self, qs: np.ndarray | None, poses: Sequence[pin.SE3], nuisance: Nuisance) -> Any:
        """Exact (noise-free) measurements of a model whose measured-frame poses are ``poses``.

        Args:
            qs: The configurations of ``poses``, shape (N, nq); None for the kind's own (then the
                measurements have the same entries as the kind's, e.g. the same markers seen).
            poses: Measured-frame poses oMf at those configurations.
            nuisance: The fixed frame (and markers) to measure with.
        """

    @abstractmethod
    def noise_jacobian(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> np.ndarray:
        """d(unweighted errors) / d(sensor noise), shape (n_rows * dim, n_noise)."""

    def noise_blocks(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> NoiseBlocks:
        """:meth:`noise_jacobian` in block-sparse form (this default wraps the dense one)."""
        D = self.noise_jacobian(poses, nuisance)
        n_rows = D.shape[0] // self.dim
        blocks = D.reshape(n_rows, 1, self.dim, D.shape[1])
        return NoiseBlocks(blocks, np.zeros((n_rows, 1), dtype=int), 1)

    @abstractmethod
    def noise_variances(self, sigma_position: float, sigma_angle: float) -> np.ndarray:
        """Variance of each sensor-noise component after averaging repetitions, (n_noise,)."""

    @abstractmethod
    def subset(self, index: npt.ArrayLike) -> ObservationKind:
        """The same kind restricted to the configurations ``index`` (positions in ``qs``)."""

    def weights(self, k_w: float) -> np.ndarray:
        """Weight of each error component, shape (dim,): 1 on lengths, sqrt(k_w) on angles."""
        return np.array([np.sqrt(k_w) if a else 1.0 for a in self.angular])

    def row_configurations(self) -> np.ndarray:
        """Index of the configuration of each error row, shape (n_rows,)."""
        return np.arange(len(self))


def absolute_only(observation: str, formulation: str) -> None:
    """Refuse a relative formulation for a kind fitted with its fixed frame estimated.

    Raises:
        InvalidInput: ``formulation`` is not ``plate``.
    """
    if formulation != "plate":
        raise InvalidInput(
            f"the {formulation!r} formulation applies to target-in-camera data only; "
            f"{observation} is fitted with its fixed frame estimated (formulation 'plate')"
        )


def absolute_pose_linearisation(
    E: pin.SE3, dX_dT: np.ndarray, dX_dF: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Error ``log6(E)``, ``E = M^-1 X``, and its derivatives through the model pose X.

    Args:
        E: The residual transform.
        dX_dT: d(local twist of X) / d(local twist of the measured frame), (6, 6).
        dX_dF: d(local twist of X) / d(local twist of the fixed frame), (6, 6).

    Returns:
        log6(E) (6,), ``Jlog6(E) dX_dT`` (6, 6), ``Jlog6(E) dX_dF`` (6, 6).
    """
    Jlog = pin.Jlog6(E)
    return pin.log6(E).vector, Jlog @ dX_dT, Jlog @ dX_dF


def pose_noise_block(E: pin.SE3, M: pin.SE3) -> np.ndarray:
    """d log6(M^-1 X) / d(x, y, z, roll, pitch, yaw) of the measurement M, shape (6, 6)."""
    return -pin.Jlog6(E) @ E.toActionMatrixInverse() @ local_noise_map(M)
