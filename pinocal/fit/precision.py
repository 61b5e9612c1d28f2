"""Identifiability against the noise: keep a parameter only if the data determine it, in physical
units, to better than what it could plausibly be off by.

The algebraic analysis (:mod:`pinocal.fit.identifiability`) keeps every column that is linearly
independent after unit-norm scaling, whatever its effect: a direction that moves the measured
frame by a micrometre per metre of parameter survives it, and is then estimated with a standard
error of metres (a near-gauge with the fixed frame, say). Here each parameter is judged by its
standard error at the assumed (or estimated) noise, with every nuisance unknown (fixed frame,
markers) and every other kept parameter estimated alongside it: the marginal standard error
``sqrt(C_ii)`` of the sandwich covariance (:func:`pinocal.fit.uncertainty.covariance`), at the
data's configurations and zero residual.

A parameter whose standard error exceeds its :class:`Tolerance` (a length in metres, an angle in
radians) would be estimated worse than leaving it at nominal if its error is of the order of the
tolerance: so, while any does, the parameter with the largest ``standard error / tolerance`` is
dropped (held at its starting value) and the others are judged again. That removes one parameter
of each weak combination, the one the data see least, and leaves the rest well determined. The
decision is dimensionless, so a length and an angle compare by how far each is from its tolerance.

:func:`implausible` is the final guard of a fit: an estimate (other than the measured frame's
mount, which may be anything) or a standard error beyond :data:`BOUND_FACTOR` tolerances is an
error of the analysis, never a geometry to write to a URDF.

A joint compliance c_j (:mod:`pinocal.model.error_models.compliance`, [rad/(N m)], or [m/N]
for a prismatic joint) has the tolerance whose deflection at the joint's largest gravity torque
over the data's configurations is the angle tolerance (the length tolerance for a prismatic
joint): ``angle / max_q |tau_g,j(q)|`` (:func:`limits`). With the defaults (0.5 deg) and a
shoulder carrying 100 N m that is 8.7e-5 rad/(N m): a compliance the data determine worse than
that leaves the joint's deflection uncertain by more than the angle tolerance where it is most
loaded. (Per joint, not at the arm's largest torque: a wrist carries a hundred times less than
a shoulder, and its compliance is that much larger for the same deflection.)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from pinocal.exceptions import InvalidInput
from pinocal.fit.identifiability import consistent_problem
from pinocal.fit.problem import Problem
from pinocal.fit.uncertainty import covariance
from pinocal.model.error_models.compliance import PRISMATIC_UNIT, REVOLUTE_UNIT, CompliantErrorModel
from pinocal.observations.noise import NoiseModel

#: Estimates or standard errors beyond this many tolerances are physically implausible.
BOUND_FACTOR = 10.0
#: A revolute joint's zero offset this many standard errors from zero is determined by the data
#: and kept whatever its size (an encoder can be zeroed anywhere: 8 deg seen at 15 mm noise).
DETERMINED_SE = 5.0


@dataclass(frozen=True)
class Tolerance:
    """What a parameter error could plausibly be: a standard error above it is not identified.

    Attributes:
        length: Of a length parameter [m] (``--tolerance-mm``).
        angle: Of an angle parameter [rad] (``--tolerance-deg``).
    """

    length: float = 5e-3
    angle: float = float(np.deg2rad(0.5))

    def __post_init__(self) -> None:
        for value in (self.length, self.angle):
            if not (np.isfinite(value) and value > 0):
                raise InvalidInput(
                    f"tolerances must be positive numbers, got {self.length} m, {self.angle} rad"
                )

    def of(self, units: Sequence[str]) -> np.ndarray:
        """The tolerance of parameters with these units (``m`` or ``rad``), shape (n,); a
        compliance's is the deflection's: the length for ``m/N``, the angle for ``rad/(N m)``
        (divide by the torque, :func:`limits`)."""
        return np.array([self.length if u in ("m", PRISMATIC_UNIT) else self.angle for u in units])

    @property
    def label(self) -> str:
        """``5 mm, 0.5 deg``."""
        return f"{1e3 * self.length:g} mm, {np.rad2deg(self.angle):g} deg"


def limits(tolerance: Tolerance, problem: Problem) -> np.ndarray:
    """The tolerance of each of the problem's model parameters [their units], shape (size,):
    a joint compliance's is its deflection tolerance over the joint's largest gravity torque at
    the problem's configurations (module docstring)."""
    model = problem.error_model
    out = tolerance.of(model.units)
    if isinstance(model, CompliantErrorModel):
        torques = model.gravity_torques(problem.measurements.qs)
        v = [jmodel.idx_v for jmodel in model.robot.model.joints[1:]]
        largest = np.abs(torques[:, v]).max(axis=0, initial=0.0)
        columns = list(model.compliance_columns)
        out[columns] = out[columns] / np.maximum(largest, 1e-12)  # no torque: no effect anyway
    return out


@dataclass(frozen=True)
class Precision:
    """The parameters the data determine at the noise, and why the others are dropped.

    Attributes:
        free: Kept parameter indices (of the error model), sorted.
        dropped: Dropped indices, in the order they were dropped.
        reasons: For each dropped parameter name, its standard error and partners, in words.
    """

    free: tuple[int, ...]
    dropped: tuple[int, ...]
    reasons: dict[str, str] = field(default_factory=dict)


def precise(
    problem: Problem,
    free: Sequence[int],
    noise: NoiseModel,
    tolerance: Tolerance = Tolerance(),
    keep: Sequence[int] = (),
) -> Precision:
    """Drop, one at a time, the parameter of ``free`` the data determine least against its
    tolerance, until every kept one has a standard error within it.

    Args:
        problem: The problem at zero residual (:func:`~pinocal.fit.identifiability.
            consistent_problem`): the covariance then depends on the configurations only.
        free: The algebraically identified parameters (plus any a prior holds).
        noise: The sensor noise the standard errors are for.
        tolerance: What a parameter could plausibly be off by.
        keep: Parameters never dropped (those a prior holds: their standard error is bounded).
    """
    model = problem.error_model
    limit = limits(tolerance, problem)
    kept, dropped, reasons = sorted(int(i) for i in free), [], {}
    while kept:
        sub = problem.with_free(kept)
        C = covariance(sub, sub.x0(), noise).covariance
        se = np.sqrt(np.clip(np.diag(C), 0.0, None))
        ratio = se[: len(kept)] / limit[kept]
        ratio[[k in keep for k in kept]] = 0.0
        worst = int(np.argmax(ratio))
        if not ratio[worst] > 1.0:
            break
        i = kept[worst]
        reasons[model.names[i]] = _reason(sub, C, worst, se[worst], model.units[i], limit[i])
        dropped.append(i)
        kept.pop(worst)
    return Precision(tuple(kept), tuple(dropped), reasons)


def precise_set(
    problem: Problem, free: Sequence[int], noise: NoiseModel, tolerance: Tolerance = Tolerance()
) -> Precision:
    """:func:`precise` of the calibration ``problem`` (any data): judged at zero residual at its
    configurations, with its prior, whose parameters are never dropped (their standard error is
    bounded by the prior)."""
    prior = problem.prior
    held = () if prior is None else np.flatnonzero(np.isfinite(prior.sigmas)).tolist()
    return precise(consistent_problem(problem, prior=True), free, noise, tolerance, held)


def _reason(problem: Problem, C: np.ndarray, k: int, se: float, unit: str, limit: float) -> str:
    """Why unknown k of ``problem`` is dropped: its standard error and its strongest partners."""
    d = np.sqrt(np.clip(np.diag(C), 1e-300, None))
    correlation = C[k] / (d[k] * d)
    correlation[k] = 0.0
    partners = [j for j in np.argsort(-np.abs(correlation))[:3] if abs(correlation[j]) > 0.5]
    names = problem.names
    with_ = ""
    if partners:
        with_ = " with " + ", ".join(
            f"{_short(names[j])} (correlation {correlation[j]:+.2f})" for j in partners
        )
    return (
        f"standard error {_quantity(se, unit)} at this noise{with_}, beyond the tolerance "
        f"{_quantity(limit, unit)}: not identifiable from these configurations"
    )


def _short(name: str) -> str:
    """A nuisance unknown in words (``plate.tx`` is the fixed frame's)."""
    return name.replace("plate.", "the fixed frame's ")


def _quantity(value: float, unit: str) -> str:
    """A length in mm (m beyond a metre), an angle in deg, or a compliance in its unit, with
    three significant figures."""
    if unit == "m":
        return f"{value:.3g} m" if value >= 1.0 else f"{1e3 * value:.3g} mm"
    if unit in (REVOLUTE_UNIT, PRISMATIC_UNIT):
        return f"{value:.3g} {unit}"
    return f"{np.rad2deg(value):.3g} deg"


def implausible(
    names: Sequence[str],
    units: Sequence[str],
    values: np.ndarray,
    errors: np.ndarray,
    tolerance: Tolerance,
    free_values: Sequence[str] = (),
    tolerances: np.ndarray | None = None,
    zero_offsets: Sequence[str] = (),
) -> dict[str, str]:
    """The estimated parameters physically implausible: ``{name: why}``.

    Args:
        names, units: Of the estimated parameters.
        values: Their estimates [m or rad].
        errors: Their standard errors [m or rad].
        tolerance: The tolerance; the bound is :data:`BOUND_FACTOR` times it.
        free_values: Names whose value may be anything (the measured frame's mount): only
            their standard error is bounded.
        tolerances: Of each parameter (:func:`limits`), instead of ``tolerance.of(units)``.
        zero_offsets: Names of revolute joints' zero offsets [rad]: an estimate beyond the
            bound is kept where the data determine it (:data:`DETERMINED_SE` standard errors
            from zero, within half a turn), since a joint's zero may be off by any angle.
    """
    bounds = BOUND_FACTOR * (tolerance.of(units) if tolerances is None else tolerances)
    out = {}
    for name, unit, value, error, limit in zip(names, units, values, errors, bounds, strict=True):
        if not error <= limit:
            out[name] = f"standard error {_quantity(error, unit)} beyond {_quantity(limit, unit)}"
        elif name in free_values or abs(value) <= limit:
            continue
        elif name in zero_offsets and DETERMINED_SE * error <= abs(value) <= np.pi:
            continue  # a large zero offset the data determine: a real one, kept
        else:
            out[name] = f"estimate {_quantity(value, unit)} beyond {_quantity(limit, unit)}"
    return out
