"""A calibration problem: error model + measurements + formulation + weights.

The unknowns ``x`` are the identified parameter errors (the error model's ``free`` subset) followed,
in the ``plate`` formulation, by the 6-D plate pose correction xi. The cost is the paper's Eq. 20,

    H = sum_k |dp_k|^2 + k_w |delta_k|^2      [m^2],

with ``k_w`` in m^2/rad^2. The default ``k_w = (sigma_p / sigma_theta)^2`` (0.21 m^2/rad^2 for the
paper's camera) whitens position and orientation by the measurement noise.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.model.batch import BatchCost
from pinocal.model.error_models.base import ErrorModel
from pinocal.model.kinematics import Kinematics
from pinocal.observations.measurements import Measurements
from pinocal.observations.target_in_camera import (
    FORMULATIONS,
    initial_plate_pose,
    pairs,
    plate_jacobian,
    plate_residuals,
    relative_jacobian,
    relative_measurements,
    relative_residuals,
)
from pinocal.simulation.camera import NoiseModel


def default_kw(noise: NoiseModel = NoiseModel()) -> float:
    """Weight of orientation against position that whitens by the noise, [m^2/rad^2]."""
    return (noise.sigma_position / noise.sigma_angle) ** 2


def check_formulation(formulation: str) -> str:
    """Return ``formulation`` if it is one of :data:`FORMULATIONS`."""
    if formulation not in FORMULATIONS:
        raise InvalidName("formulation", formulation, FORMULATIONS)
    return formulation


@dataclass(frozen=True)
class Problem:
    """Everything a solver needs; ``x`` is (identified errors, plate correction if any).

    Attributes:
        error_model: Maps parameter errors to the model.
        measurements: The calibration data.
        formulation: ``adjacent``, ``all-pairs`` or ``plate``.
        free: Indices of the estimated parameters in the error model (default: all).
        k_w: Orientation weight of the cost [m^2/rad^2].
        p0: Values of the parameters that are not estimated, and the starting point (default 0).
    """

    error_model: ErrorModel
    measurements: Measurements
    formulation: str = "adjacent"
    free: tuple[int, ...] | None = None
    k_w: float = field(default_factory=default_kw)
    p0: np.ndarray | None = None
    kinematics: Kinematics = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        check_formulation(self.formulation)
        if len(self.measurements) < 2:
            raise InvalidInput(
                f"need at least 2 calibration configurations, got {len(self.measurements)}"
            )
        free = tuple(range(self.error_model.size)) if self.free is None else tuple(self.free)
        object.__setattr__(self, "free", free)
        p0 = self.error_model.zeros() if self.p0 is None else self.error_model.check(self.p0)
        object.__setattr__(self, "p0", p0)
        object.__setattr__(self, "kinematics", Kinematics(self.error_model))
        if self.formulation != "plate":
            index = pairs(len(self.measurements), self.formulation)
            object.__setattr__(self, "_pairs", index)
            object.__setattr__(self, "_measured", relative_measurements(self.measurements, index))
        else:
            poses = self.kinematics.poses(p0, self.measurements.qs)
            object.__setattr__(self, "_oMc0", initial_plate_pose(poses, self.measurements))

    @property
    def n_nuisance(self) -> int:
        """Number of nuisance unknowns (6 for the plate pose, else 0)."""
        return 6 if self.formulation == "plate" else 0

    @property
    def size(self) -> int:
        """Number of unknowns in x."""
        return len(self.free) + self.n_nuisance

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the unknowns in x."""
        plate = tuple(f"plate.{c}" for c in ("tx", "ty", "tz", "rx", "ry", "rz"))
        return tuple(self.error_model.names[i] for i in self.free) + plate[: self.n_nuisance]

    def x0(self) -> np.ndarray:
        """Starting point: free parameters at p0, plate correction 0."""
        return np.concatenate([self.p0[list(self.free)], np.zeros(self.n_nuisance)])

    def parameters(self, x: npt.ArrayLike) -> np.ndarray:
        """The full error-model vector p for unknowns x."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.size,):
            raise InvalidInput(f"x must have shape ({self.size},), got {x.shape}")
        p = self.p0.copy()
        p[list(self.free)] = x[: len(self.free)]
        return p

    def plate_pose(self, x: npt.ArrayLike) -> pin.SE3 | None:
        """Estimated plate pose oMc in the ``plate`` formulation, else None."""
        if self.formulation != "plate":
            return None
        return self._oMc0 * pin.exp6(np.asarray(x, dtype=float)[len(self.free) :])

    def _weights(self, rows: int) -> np.ndarray:
        w = np.array([1.0, 1.0, 1.0, *[np.sqrt(self.k_w)] * 3])
        return np.tile(w, rows)

    def errors(self, x: npt.ArrayLike) -> np.ndarray:
        """Unweighted 6-D errors (dp [m], delta [rad]), shape (n_errors, 6)."""
        p = self.parameters(x)
        poses = self.kinematics.poses(p, self.measurements.qs)
        if self.formulation == "plate":
            return plate_residuals(poses, self.measurements, self.plate_pose(x))
        return relative_residuals(poses, self._measured, self._pairs)

    def residuals(self, x: npt.ArrayLike) -> np.ndarray:
        """Weighted residual vector r with cost H = r @ r, shape (6 n_errors,)."""
        e = self.errors(x)
        return e.ravel() * self._weights(len(e))

    def cost(self, x: npt.ArrayLike) -> float:
        """The paper's cost H [m^2]."""
        r = self.residuals(x)
        return float(r @ r)

    def costs(self, xs: npt.ArrayLike, batched: bool = True) -> np.ndarray:
        """H [m^2] for each row of xs (P, size), shape (P,).

        Args:
            xs: Unknown vectors, one per row.
            batched: Evaluate all rows at once in numpy (:class:`pinocal.model.batch.BatchCost`,
            equal
                to the reference to ~1e-13 relative); False calls :meth:`cost` row by row.
        """
        if not batched:
            return np.array([self.cost(x) for x in np.asarray(xs, dtype=float)])
        batch = self.__dict__.get("_batch_cost")
        if batch is None:  # built on first use, then kept: it depends only on the problem
            batch = BatchCost(self)
            object.__setattr__(self, "_batch_cost", batch)
        return batch(xs)

    def residuals_and_jacobian(self, x: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """r and dr/dx (analytic, from Pinocchio's kinematic regressor), shape (m,), (m, size)."""
        p = self.parameters(x)
        poses, J = self.kinematics.poses_and_jacobians(p, self.measurements.qs)
        free = list(self.free)
        if self.formulation == "plate":
            oMc = self.plate_pose(x)
            e = plate_residuals(poses, self.measurements, oMc)
            dp, dxi = plate_jacobian(poses, J, self.measurements, oMc)
            xi = np.asarray(x, dtype=float)[len(free) :]
            D = np.concatenate([dp[:, :, free], dxi @ pin.Jexp6(xi)], axis=2)
        else:
            e = relative_residuals(poses, self._measured, self._pairs)
            D = relative_jacobian(poses, J, self._measured, self._pairs)[:, :, free]
        w = self._weights(len(e))
        return e.ravel() * w, D.reshape(-1, self.size) * w[:, None]

    def with_free(self, free: npt.ArrayLike) -> Problem:
        """The same problem estimating only the parameters ``free``."""
        return Problem(
            self.error_model,
            self.measurements,
            self.formulation,
            tuple(int(i) for i in free),
            self.k_w,
            self.p0,
        )
