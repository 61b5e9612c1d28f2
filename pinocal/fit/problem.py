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
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.fit.batch_cost import BatchCost
from pinocal.fit.memo import Evaluations, key
from pinocal.fit.prior import Prior, prior_jacobian, prior_residuals
from pinocal.model.error_models.base import ErrorModel
from pinocal.model.kinematics import Kinematics, PoseStack
from pinocal.observations import (
    DEFAULT_KIND,
    KINDS,
    Nuisance,
    ObservationKind,
    check_formulation,
)
from pinocal.observations.base import NoiseBlocks
from pinocal.observations.measurements import Measurements, PointMeasurements
from pinocal.observations.noise import NoiseModel


def default_kw(noise: NoiseModel = NoiseModel()) -> float:
    """Weight of orientation against position that whitens by the noise, [m^2/rad^2]."""
    return (noise.sigma_position / noise.sigma_angle) ** 2


def make_kind(
    observation: str, measurements: object, formulation: str, engine: str = "auto"
) -> ObservationKind:
    """The observation kind ``observation`` over ``measurements``.

    ``engine`` (:mod:`pinocal.model.engine`) goes to the kinds that have a compiled path (the
    pose kinds and the point kind).

    Raises:
        InvalidName: Unknown kind (the message lists the valid ones).
        InvalidInput: A relative formulation asked for a kind it does not apply to.
    """
    if observation not in KINDS:
        raise InvalidName("observation kind", observation, KINDS)
    check_formulation(formulation)
    return KINDS[observation].from_measurements(measurements, formulation, engine)


MAX_ALL_PAIRS = 400  # configurations: the all-pairs Jacobian has 3 N (N - 1) rows


def check_size(formulation: str, n: int) -> None:
    """Refuse an ``all-pairs`` problem too large for memory and time (O(N^2) residuals).

    Raises:
        InvalidInput: More than :data:`MAX_ALL_PAIRS` configurations with ``all-pairs``.
    """
    if formulation == "all-pairs" and n > MAX_ALL_PAIRS:
        raise InvalidInput(
            f"the all-pairs formulation compares every pair of configurations: {n} give "
            f"{n * (n - 1) // 2} pairs, more than it can handle (at most {MAX_ALL_PAIRS} "
            "configurations); use --formulation plate or adjacent, whose cost grows as N"
        )


@dataclass(frozen=True, init=False)
class Problem:
    """Everything a solver needs; ``x`` is (identified errors, nuisance corrections if any).

    Attributes:
        error_model: Maps parameter errors to the model.
        measurements: The calibration data (:class:`Measurements` of poses, or
            :class:`PointMeasurements` of markers).
        formulation: ``adjacent``, ``all-pairs`` or ``plate`` (absolute, fixed frame estimated;
            the only one for kinds other than target-in-camera).
        free: Indices of the estimated parameters in the error model.
        k_w: Orientation weight of the cost [m^2/rad^2].
        p0: Values of the parameters that are not estimated, and the starting point.
        observation: The observation kind's name.
        row_weights: Weight of each error row (a robust loss's), shape (n_rows,); None for 1.
        prior: Tolerances of the parameter errors (:class:`pinocal.fit.prior.Prior`), appended
            as residual rows ``scale · p_i / s_i`` [m] after the measurement rows; None for none.
        engine: What evaluates the kinematics and pose errors (:mod:`pinocal.model.engine`:
            ``auto``, ``numba`` or ``pinocchio``; the same values, different costs).
        kinematics: Forward kinematics of the error model.
        kind: The observation kind over the measurements.
    """

    error_model: ErrorModel
    measurements: Measurements | PointMeasurements
    formulation: str
    free: tuple[int, ...]
    k_w: float
    p0: np.ndarray
    observation: str
    row_weights: np.ndarray | None
    prior: Prior | None
    engine: str
    kinematics: Kinematics = field(init=False, repr=False, compare=False)
    kind: ObservationKind = field(init=False, repr=False, compare=False)
    _reference: Nuisance = field(init=False, repr=False, compare=False)
    _w: np.ndarray = field(init=False, repr=False, compare=False)
    _free_index: np.ndarray = field(init=False, repr=False, compare=False)
    _memo: Evaluations = field(init=False, repr=False, compare=False)

    def __init__(
        self,
        error_model: ErrorModel,
        measurements: Measurements | PointMeasurements,
        formulation: str = "adjacent",
        free: npt.ArrayLike | None = None,
        k_w: float | None = None,
        p0: npt.ArrayLike | None = None,
        observation: str = DEFAULT_KIND,
        row_weights: npt.ArrayLike | None = None,
        prior: Prior | None = None,
        engine: str = "auto",
    ) -> None:
        """Validate and normalise the arguments (see the attributes); None means the default:
        every parameter free, the noise-whitening k_w, p0 = 0, unit row weights.

        Raises:
            InvalidInput: Fewer than 2 configurations, an all-pairs problem too large, or row
                weights of the wrong shape.
            InvalidName: Unknown observation kind or formulation.
        """
        check_size(formulation, len(measurements))  # before the kind builds its pairs
        kind = make_kind(observation, measurements, formulation, engine)
        if len(measurements) < 2:
            raise InvalidInput(
                f"need at least 2 calibration configurations, got {len(measurements)}"
            )
        p0_checked = error_model.zeros() if p0 is None else error_model.check(p0)
        kinematics = Kinematics(error_model, engine)
        poses = kinematics.poses(p0_checked, measurements.qs)
        free_checked = _check_free(error_model, free)
        k_w_checked = default_kw() if k_w is None else float(k_w)
        row_weights_checked = _check_row_weights(kind, row_weights)
        rows = len(kind.row_configurations())
        self._init(
            error_model=error_model,
            measurements=measurements,
            formulation=formulation,
            free=free_checked,
            k_w=k_w_checked,
            p0=p0_checked,
            observation=observation,
            row_weights=row_weights_checked,
            prior=_check_prior(error_model, prior),
            engine=engine,
            kinematics=kinematics,
            kind=kind,
            _reference=kind.reference(poses),
            _w=_component_weights(kind, k_w_checked, row_weights_checked, rows),
            _free_index=np.array(free_checked, dtype=np.int64),
            _memo=Evaluations(),
        )
        self._memo.poses.get(key("poses", p0_checked), lambda: poses)  # the start is asked again

    def _init(self, **values: object) -> None:
        # The one place a frozen instance is written: once, by __init__, with checked values.
        for name, value in values.items():
            object.__setattr__(self, name, value)

    @property
    def memo(self) -> Evaluations:
        """The evaluations kept for this problem and those made from it
        (:mod:`pinocal.fit.memo`)."""
        return self._memo

    @property
    def _oMc0(self) -> pin.SE3 | None:
        """The reference fixed frame (the batched plate cost starts from it)."""
        return self._reference.frame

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
        p[self._free_index] = x[: len(self.free)]
        return p

    def nuisance(self, x: npt.ArrayLike) -> Nuisance:
        """The nuisance frames (fixed frame, markers) for unknowns x."""
        xi = np.asarray(x, dtype=float)[len(self.free) :]
        return self.kind.nuisance(xi, self._reference)

    def plate_pose(self, x: npt.ArrayLike) -> pin.SE3 | None:
        """The estimated fixed frame (target or tracker pose in the base), None if relative."""
        return self.nuisance(x).frame

    def _weights(self, rows: int) -> np.ndarray:
        """The weight of each error component, shape (rows * dim,) (read-only)."""
        if len(self._w) == rows * self.kind.dim:
            return self._w
        return _component_weights(self.kind, self.k_w, self.row_weights, rows)

    def _split(self, x: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """The error-model vector p and the nuisance corrections xi of unknowns x."""
        return self.parameters(x), np.asarray(x, dtype=float)[len(self.free) :]

    def poses(self, x: npt.ArrayLike) -> PoseStack:
        """Poses of the measured frame at the configurations, for unknowns x (read-only: the
        last few are kept, :mod:`pinocal.fit.memo`)."""
        p = self.parameters(x)
        return self._memo.poses.get(
            key("poses", p), lambda: self.kinematics.poses(p, self.measurements.qs)
        )

    def errors(self, x: npt.ArrayLike) -> np.ndarray:
        """Unweighted errors (lengths [m], then angles [rad]), shape (n_errors, kind.dim)."""
        found = self._memo.errors.get(
            key("errors", *self._split(x)),
            lambda: self.kind.errors(self.poses(x), self.nuisance(x)),
        )
        return found.copy(order="K")  # a copy (callers may write to it), in the same layout

    def noise_blocks(self, x: npt.ArrayLike) -> NoiseBlocks:
        """The errors' response to the sensor noise at unknowns x, block-sparse
        (:meth:`ObservationKind.noise_blocks`; read-only, the last few kept)."""
        return self._memo.noise_blocks.get(
            key("noise blocks", *self._split(x)),
            lambda: self.kind.noise_blocks(self.poses(x), self.nuisance(x)),
        )

    def residuals(self, x: npt.ArrayLike) -> np.ndarray:
        """Weighted residual vector r with cost H = r @ r, shape (6 n_errors,)."""
        e = self.errors(x)
        r = e.ravel() * self._weights(len(e))
        if self.prior is None:
            return r
        return np.concatenate([r, prior_residuals(self.prior, self.free, x)])

    def cost(self, x: npt.ArrayLike) -> float:
        """The paper's cost H [m^2]."""
        r = self.residuals(x)
        return float(r @ r)

    def costs(self, xs: npt.ArrayLike, batched: bool = True) -> np.ndarray:
        """H [m^2] for each row of xs (P, size), shape (P,).

        Args:
            xs: Unknown vectors, one per row.
            batched: Evaluate all rows at once (:class:`pinocal.fit.batch_cost.BatchCost`,
                equal to the reference to ~1e-13 relative); False calls :meth:`cost` row by row.
        """
        if not batched or not BatchCost.serves(self):
            return np.array([self.cost(x) for x in np.asarray(xs, dtype=float)])
        batch = self.__dict__.get("_batch_cost")
        if batch is None:  # built on first use, then kept: it depends only on the problem
            batch = BatchCost(self)
            object.__setattr__(self, "_batch_cost", batch)
        return batch(xs)

    def residuals_and_jacobian(self, x: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """r and dr/dx (analytic, from Pinocchio's kinematic regressor), shape (m,), (m, size)."""
        p, xi = self._split(x)

        def linearised() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            qs = self.measurements.qs
            poses, J = self.kinematics.poses_and_jacobians(p, qs, self.free)  # free columns
            return self.kind.linearise(poses, J, xi, self._reference)

        found = self._memo.linearised.get(key("linearised", p, xi, self.free), linearised)
        e, dp, dxi = found  # unweighted: the weights are this problem's own
        w = self._weights(len(e))
        D = np.concatenate([dp, dxi], axis=2).reshape(-1, self.size)
        D *= w[:, None]  # in place: one pass less than a weighted copy
        r, J = e.ravel() * w, D
        if self.prior is None:
            return r, J
        r_prior = prior_residuals(self.prior, self.free, x)
        J_prior = prior_jacobian(self.prior, self.free, self.size)
        return np.concatenate([r, r_prior]), np.vstack([J, J_prior])

    def with_free(self, free: npt.ArrayLike) -> Problem:
        """The same problem estimating only the parameters ``free``."""
        return self._with(free=_check_free(self.error_model, free))

    def with_prior(self, prior: Prior | None) -> Problem:
        """The same problem with the prior ``prior`` (None for none)."""
        return self._with(prior=prior)

    def with_engine(self, engine: str) -> Problem:
        """The same problem evaluated by ``engine`` (:mod:`pinocal.model.engine`)."""
        return self._with(engine=engine)

    def with_row_weights(self, row_weights: npt.ArrayLike | None) -> Problem:
        """The same problem with each error row weighted (None: unit weights)."""
        return self._with(row_weights=row_weights)

    def _with(self, **changes: Any) -> Problem:
        """A new problem with these constructor arguments changed (the others as here)."""
        if set(changes) <= _REWEIGHTINGS:
            return self._reweighted(**changes)
        arguments: dict[str, Any] = {
            "error_model": self.error_model,
            "measurements": self.measurements,
            "formulation": self.formulation,
            "free": self.free,
            "k_w": self.k_w,
            "p0": self.p0,
            "observation": self.observation,
            "row_weights": self.row_weights,
            "prior": self.prior,
            "engine": self.engine,
        }
        return Problem(**{**arguments, **changes})

    def _reweighted(self, **changes: Any) -> Problem:
        """:meth:`_with` for changes of :data:`_REWEIGHTINGS` only: the kind, the kinematics
        and the reference frame depend on none of them, and are shared (the data are not read
        again, nor the kinematics evaluated at p0)."""
        free = _check_free(self.error_model, changes.get("free", self.free))
        k_w = float(changes.get("k_w", self.k_w))
        row_weights = _check_row_weights(self.kind, changes.get("row_weights", self.row_weights))
        out = object.__new__(Problem)
        out._init(
            error_model=self.error_model,
            measurements=self.measurements,
            formulation=self.formulation,
            free=free,
            k_w=k_w,
            p0=self.p0,
            observation=self.observation,
            row_weights=row_weights,
            prior=_check_prior(self.error_model, changes.get("prior", self.prior)),
            engine=self.engine,
            kinematics=self.kinematics,
            kind=self.kind,
            _reference=self._reference,
            _w=_component_weights(self.kind, k_w, row_weights, len(self._w) // self.kind.dim),
            _free_index=np.array(free, dtype=np.int64),
            _memo=self._memo,  # the same kinematics, kind and reference: the same evaluations
        )
        return out


#: The arguments of :meth:`Problem._with` that leave the kind, kinematics and reference alone.
_REWEIGHTINGS = frozenset({"free", "k_w", "row_weights", "prior"})


def _component_weights(
    kind: ObservationKind, k_w: float, row_weights: np.ndarray | None, rows: int
) -> np.ndarray:
    """Weight of each error component of ``rows`` error rows, shape (rows * dim,), read-only."""
    w = np.tile(kind.weights(k_w), rows)
    if row_weights is not None:
        w = w * np.repeat(np.sqrt(row_weights), kind.dim)
    w.setflags(write=False)  # shared by every evaluation
    return w


def _check_prior(error_model: ErrorModel, prior: Prior | None) -> Prior | None:
    if prior is not None and prior.sigmas.shape != (error_model.size,):
        raise InvalidInput(
            f"prior has {len(prior.sigmas)} tolerances for {error_model.size} parameters"
        )
    return prior


def _check_free(error_model: ErrorModel, free: npt.ArrayLike | None) -> tuple[int, ...]:
    if free is None:
        return tuple(range(error_model.size))
    return tuple(int(i) for i in np.asarray(free, dtype=int).ravel().tolist())


def _check_row_weights(kind: ObservationKind, w: npt.ArrayLike | None) -> np.ndarray | None:
    if w is None:
        return None
    w = np.asarray(w, dtype=float)
    n_rows = len(kind.row_configurations())
    if w.shape != (n_rows,) or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise InvalidInput(
            f"row weights must be {n_rows} finite values >= 0 (one per error row), got shape "
            f"{w.shape}"
        )
    return w
