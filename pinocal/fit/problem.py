"""A calibration problem: error model + observation kind + measurements + formulation + weights.

The unknowns ``x`` are the identified parameter errors (the error model's ``free`` subset) followed
by the observation kind's nuisance corrections xi (the 6-D plate or tracker pose correction, then
marker positions; none in the relative formulations). The kind (:mod:`pinocal.observations`) gives
the errors and their Jacobians; this class only assembles them. The cost is the paper's Eq. 20,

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
from pinocal.observations import KINDS, Nuisance, ObservationKind
from pinocal.observations.measurements import Measurements, PointMeasurements
from pinocal.observations.target_in_camera import (
    TargetInCamera,
    check_formulation,
)
from pinocal.simulation.camera import NoiseModel


def default_kw(noise: NoiseModel = NoiseModel()) -> float:
    """Weight of orientation against position that whitens by the noise, [m^2/rad^2]."""
    return (noise.sigma_position / noise.sigma_angle) ** 2


def make_kind(observation: str, measurements: object, formulation: str) -> ObservationKind:
    """The observation kind ``observation`` over ``measurements``.

    Raises:
        InvalidName: Unknown kind (the message lists the valid ones).
        InvalidInput: A relative formulation asked for a kind it does not apply to.
    """
    if observation not in KINDS:
        raise InvalidName("observation kind", observation, KINDS)
    check_formulation(formulation)
    if observation == TargetInCamera.name:
        return TargetInCamera(measurements, formulation)
    if formulation != "plate":
        raise InvalidInput(
            f"the {formulation!r} formulation applies to target-in-camera data only; "
            f"{observation} is fitted with its fixed frame estimated (formulation 'plate')"
        )
    return KINDS[observation](measurements)


@dataclass(frozen=True)
class Problem:
    """Everything a solver needs; ``x`` is (identified errors, nuisance corrections if any).

    Attributes:
        error_model: Maps parameter errors to the model.
        measurements: The calibration data (:class:`Measurements` of poses, or
            :class:`PointMeasurements` of markers).
        formulation: ``adjacent``, ``all-pairs`` or ``plate`` (absolute, fixed frame estimated;
            the only one for kinds other than target-in-camera).
        free: Indices of the estimated parameters in the error model (default: all).
        k_w: Orientation weight of the cost [m^2/rad^2].
        p0: Values of the parameters that are not estimated, and the starting point (default 0).
    """

    error_model: ErrorModel
    measurements: Measurements | PointMeasurements
    formulation: str = "adjacent"
    free: tuple[int, ...] | None = None
    k_w: float = field(default_factory=default_kw)
    p0: np.ndarray | None = None
    observation: str = TargetInCamera.name
    kinematics: Kinematics = field(init=False, repr=False, compare=False)
    kind: ObservationKind = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "kind", make_kind(self.observation, self.measurements, self.formulation)
        )
        if len(self.measurements) < 2:
            raise InvalidInput(
                f"need at least 2 calibration configurations, got {len(self.measurements)}"
            )
        free = tuple(range(self.error_model.size)) if self.free is None else tuple(self.free)
        object.__setattr__(self, "free", free)
        p0 = self.error_model.zeros() if self.p0 is None else self.error_model.check(self.p0)
        object.__setattr__(self, "p0", p0)
        object.__setattr__(self, "kinematics", Kinematics(self.error_model))
        poses = self.kinematics.poses(p0, self.measurements.qs)
        object.__setattr__(self, "_reference", self.kind.reference(poses))
        object.__setattr__(self, "_oMc0", self._reference.frame)  # the batched plate cost

    @property
    def n_nuisance(self) -> int:
        """Number of nuisance unknowns (the fixed frame and markers; 0 if relative)."""
        return self.kind.n_nuisance

    @property
    def size(self) -> int:
        """Number of unknowns in x."""
        return len(self.free) + self.n_nuisance

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the unknowns in x."""
        return tuple(self.error_model.names[i] for i in self.free) + self.kind.nuisance_names

    def x0(self) -> np.ndarray:
        """Starting point: free parameters at p0, nuisance correction 0."""
        return np.concatenate([self.p0[list(self.free)], np.zeros(self.n_nuisance)])

    def parameters(self, x: npt.ArrayLike) -> np.ndarray:
        """The full error-model vector p for unknowns x."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.size,):
            raise InvalidInput(f"x must have shape ({self.size},), got {x.shape}")
        p = self.p0.copy()
        p[list(self.free)] = x[: len(self.free)]
        return p

    def nuisance(self, x: npt.ArrayLike) -> Nuisance:
        """The nuisance frames (fixed frame, markers) for unknowns x."""
        xi = np.asarray(x, dtype=float)[len(self.free) :]
        return self.kind.nuisance(xi, self._reference)

    def plate_pose(self, x: npt.ArrayLike) -> pin.SE3 | None:
        """The estimated fixed frame (target or tracker pose in the base), None if relative."""
        return self.nuisance(x).frame

    def _weights(self, rows: int) -> np.ndarray:
        return np.tile(self.kind.weights(self.k_w), rows)

    def errors(self, x: npt.ArrayLike) -> np.ndarray:
        """Unweighted errors (lengths [m], then angles [rad]), shape (n_errors, kind.dim)."""
        p = self.parameters(x)
        poses = self.kinematics.poses(p, self.measurements.qs)
        return self.kind.errors(poses, self.nuisance(x))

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
        if not batched or self.observation != TargetInCamera.name:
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
        xi = np.asarray(x, dtype=float)[len(self.free) :]
        e, dp, dxi = self.kind.linearise(poses, J, xi, self._reference)
        D = np.concatenate([dp[:, :, list(self.free)], dxi], axis=2)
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
            self.observation,
        )
