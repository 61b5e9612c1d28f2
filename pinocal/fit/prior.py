"""Gaussian priors on the parameter errors: tolerances as extra (Tikhonov / MAP) residual rows.

A prior says each parameter error p_i is N(0, s_i²) around the nominal geometry: a machining or
assembly tolerance s_i [m or rad]. The problem's cost (:mod:`pinocal.fit.problem`) is in m²: with
the default ``k_w = (sigma_p / sigma_theta)²`` it is ``sigma_p² χ²`` of the measurements, sigma_p
being the position noise of one averaged error row. The prior therefore enters as the rows

    r_i = sigma_p · p_i / s_i      [m],

so that ``H + |r_prior|² = sigma_p² (χ²_measurements + χ²_prior)``: minimising it is the MAP
estimate, and the covariance of :func:`pinocal.fit.uncertainty.covariance` (whose noise on these
rows is sigma_p²) is the posterior one, ``sigma_p² (JᵀJ)⁻¹`` with the prior's information in JᵀJ.
Parameters without a tolerance (s_i = inf) get no row; nor do the parameters that are not
estimated.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.model.error_models.base import ErrorModel


@dataclass(frozen=True)
class Prior:
    """Tolerances of the parameter errors of one error model.

    Attributes:
        sigmas: Tolerance of each error-model parameter, shape (n,) [m or rad]; inf for none.
        scale: Position noise sigma of one averaged error row [m] (the cost's unit, see above).
        label: Short description for tables, e.g. ``"1 mm, 0.1 deg"``.
    """

    sigmas: np.ndarray
    scale: float
    label: str = "prior"

    def __post_init__(self) -> None:
        sigmas = np.asarray(self.sigmas, dtype=float)
        if sigmas.ndim != 1 or np.any(~(sigmas > 0)):
            raise InvalidInput("prior tolerances must be a vector of positive numbers (inf: none)")
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise InvalidInput(f"prior scale must be a positive length [m], got {self.scale}")
        object.__setattr__(self, "sigmas", sigmas)

    def weights(self, free: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """(positions in ``free`` with a tolerance, their row weights scale / s_i [m/unit])."""
        s = self.sigmas[list(free)]
        rows = np.flatnonzero(np.isfinite(s))
        return rows, self.scale / s[rows]


def uniform_prior(
    model: ErrorModel,
    sigma_length: float | None,
    sigma_angle: float | None,
    scale: float,
    frames: bool = False,
) -> Prior | None:
    """The same tolerance on every length [m] and every angle [rad] of ``model``.

    Args:
        model: The error model.
        sigma_length: Tolerance of the lengths [m], None for none.
        sigma_angle: Tolerance of the angles [rad], None for none.
        scale: Position noise sigma of one averaged error row [m].
        frames: Also on the measured frame's mount (``*_mount.*``); by default a mount is
            estimated freely, since it is often known only roughly.

    Returns:
        The prior, or None if neither tolerance is given.
    """
    if sigma_length is None and sigma_angle is None:
        return None
    by_unit = {"m": sigma_length, "rad": sigma_angle}  # a joint compliance has none
    sigmas = np.array(
        [
            np.inf if by_unit.get(u) is None or (not frames and "_mount." in name) else by_unit[u]
            for name, u in zip(model.names, model.units, strict=True)
        ]
    )
    parts = [f"{1e3 * sigma_length:g} mm"] if sigma_length is not None else []
    parts += [f"{np.rad2deg(sigma_angle):g} deg"] if sigma_angle is not None else []
    return Prior(sigmas, scale, ", ".join(parts))


def read_prior(path: str | Path, model: ErrorModel, scale: float) -> Prior:
    """A per-parameter prior from a JSON file ``{"<parameter>": tolerance, ...}``.

    Tolerances are in millimetres for lengths and degrees for angles (the units of
    ``--prior-mm`` / ``--prior-deg``), a joint compliance's in its own unit (rad/(N m) or m/N);
    unnamed parameters get none.

    Raises:
        InvalidInput: Unreadable file or a non-positive tolerance.
        InvalidName: A name that is not a parameter of the model (the message lists them).
    """
    path = Path(path)
    try:
        values = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise InvalidInput(f"{path}: not a readable JSON prior file ({exc})") from exc
    if not isinstance(values, dict):
        raise InvalidInput(f"{path}: expected an object {{parameter: tolerance}}")
    units = dict(zip(model.names, model.units, strict=True))
    sigmas = np.full(model.size, np.inf)
    for name, value in values.items():
        if name not in units:
            raise InvalidName("parameter", name, model.names)
        if not isinstance(value, (int, float)) or not value > 0:
            raise InvalidInput(f"{path}: tolerance of {name} must be a positive number")
        sigmas[model.names.index(name)] = _si(value, units[name])
    return Prior(sigmas, scale, f"{path.name} ({len(values)} parameters)")


def prior_residuals(prior: Prior, free: tuple[int, ...], x: npt.ArrayLike) -> np.ndarray:
    """The prior rows ``scale · p_i / s_i`` [m] of the free parameters x[:len(free)]."""
    rows, w = prior.weights(free)
    return np.asarray(x, dtype=float)[rows] * w


def prior_jacobian(prior: Prior, free: tuple[int, ...], size: int) -> np.ndarray:
    """d(prior rows) / dx, shape (n_rows, size) (zero on the nuisance unknowns)."""
    rows, w = prior.weights(free)
    J = np.zeros((len(rows), size))
    J[np.arange(len(rows)), rows] = w
    return J


def prior_scale(sigma_position: float, repetitions: npt.ArrayLike) -> float:
    """Position noise sigma of one averaged error row [m]: sigma_p sqrt(mean(1 / repetitions))."""
    return float(sigma_position * np.sqrt(np.mean(1.0 / np.asarray(repetitions, dtype=float))))


def free_with_prior(identified: tuple[int, ...], prior: Prior | None) -> tuple[int, ...]:
    """The estimated set: the identified parameters and every one the prior gives a tolerance.

    The prior's rows make the others determinate (near nominal where the data say nothing), so
    no parameter needs to be dropped to a representative of its combination.
    """
    if prior is None:
        return tuple(identified)
    return tuple(
        sorted(set(identified) | {int(i) for i in np.flatnonzero(np.isfinite(prior.sigmas))})
    )


@dataclass(frozen=True)
class PriorSpec:
    """A prior as the user gives it, built for any error model (levels differ in parameters).

    Attributes:
        sigma_length: Tolerance of every length [m] (``--prior-mm``), None for none.
        sigma_angle: Tolerance of every angle [rad] (``--prior-deg``), None for none.
        path: A per-parameter JSON file (``--prior FILE``), used instead of the two above.
        sigma_position: The sensor's position noise sigma per axis [m] (the rows' scale).
    """

    sigma_length: float | None = None
    sigma_angle: float | None = None
    path: Path | None = None
    sigma_position: float = 0.8e-3

    def build(self, model: ErrorModel, repetitions: npt.ArrayLike) -> Prior | None:
        """The prior of ``model`` for measurements averaged over ``repetitions``."""
        scale = prior_scale(self.sigma_position, repetitions)
        if self.path is not None:
            return read_prior(self.path, model, scale)
        return uniform_prior(model, self.sigma_length, self.sigma_angle, scale)

    @property
    def label(self) -> str:
        """Short description for tables."""
        if self.path is not None:
            return Path(self.path).name
        parts = [f"{1e3 * self.sigma_length:g} mm"] if self.sigma_length is not None else []
        parts += [f"{np.rad2deg(self.sigma_angle):g} deg"] if self.sigma_angle is not None else []
        return ", ".join(parts) or "none"


def _si(value: float, unit: str) -> float:
    """A prior file's tolerance in SI: mm -> m, deg -> rad, a compliance as it is."""
    if unit == "m":
        return value * 1e-3
    return float(np.deg2rad(value)) if unit == "rad" else float(value)
