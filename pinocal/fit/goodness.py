"""Goodness of fit: is the fitted residual what the assumed noise explains?

Under the assumed noise, the weighted residual r of a least-squares fit has the expected cost
``E|r|^2 = tr(P S)`` (:func:`pinocal.fit.uncertainty.covariance`). With ``s^2 = |r|^2 / tr(P S)``
(the ``residual_scale`` squared) and ``dof = m - size`` degrees of freedom, the statistic

    chi2 = dof * s^2

is chi-square with ``dof`` degrees of freedom when the errors are whitened by the noise (the plate
formulation, whose rows are independent; a good approximation for the adjacent pairs). A fit far
outside it (p < ``P_FAIL`` and s > ``SCALE_FAIL``) does not describe the data: the data, or what
pinocal was told about them, are wrong, and no corrected URDF should be written.

Each error row is also measured in *noise units*: ``u = sqrt(e^T S_rr^-1 e / dim)``, the RMS
of its components in standard deviations of the noise (about 1 for a clean row), the scale the
worst configurations and the robust loss (:mod:`pinocal.fit.robust`) use.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pinocal.fit.chi_square import survival
from pinocal.fit.noise import BEYOND, NoiseEstimate
from pinocal.fit.problem import Problem
from pinocal.fit.uncertainty import covariance, row_covariances
from pinocal.observations.noise import NoiseModel

log = logging.getLogger(__name__)

P_FAIL = 1e-6  # chi-square p-value below which the fit is rejected (with SCALE_FAIL)
SCALE_FAIL = 3.0  # residual / noise above which the fit is rejected (with P_FAIL)
N_WORST = 5  # configurations named in the message
MAX_OUTLIERS = 0.2  # fraction of rows a robust loss may down-weight before the fit is rejected
#: Position residual RMS over the RMS spread of the measured positions above which a fit with
#: the noise estimated from its own residual explains nothing (a frozen logger, wrong joints):
#: a large but real sensor noise (18 mm for positions spread over 0.3 m) stays well below it.
UNEXPLAINED_FAIL = 0.5


@dataclass(frozen=True)
class Configuration:
    """One configuration's residual.

    Attributes:
        index: Position of the configuration in the data (0-based).
        pose_id: Its ``pose`` id in the measurement file (the index if not from a file).
        noise_units: Its largest row residual in noise units (1 is clean noise).
    """

    index: int
    pose_id: int
    noise_units: float


@dataclass(frozen=True)
class GoodnessOfFit:
    """The fitted residual against the assumed (and, with repetitions, the estimated) noise.

    Attributes:
        chi2: ``dof * residual_scale^2``.
        dof: Degrees of freedom (residual components minus unknowns).
        p_value: P(chi-square(dof) >= chi2); NaN without degrees of freedom.
        residual_scale: sqrt(cost / expected cost) under the assumed noise (1 if it is right).
        noise: The assumed noise.
        estimated_noise: Noise estimated from repeated measurements (None without repetitions).
        estimated_scale: residual_scale under the estimated noise (None without repetitions).
        worst: The configurations with the largest residuals, worst first.
        passed: False when p_value < P_FAIL and residual_scale > SCALE_FAIL, or when more than
            MAX_OUTLIERS of the rows are outliers.
        n_rows: Error rows.
        n_outliers: Rows left out of the test as outliers (beyond a robust loss's threshold).
        unit: Unit of the errors that are not angles: ``m``, or ``px`` (pixels; the noise
            models' ``sigma_position`` is then in px and their angle unused).
        source: Where the noise comes from (:class:`pinocal.fit.noise.NoiseEstimate`).
        unexplained: Position residual RMS over the RMS spread of the measured positions about
            their mean (None where not computed: pixels, or a noise not estimated).
        warning: A large estimated noise, consistent with the fit, in words (the sensor class
            it suggests, :meth:`pinocal.fit.noise.NoiseEstimate.warning`); None otherwise.
    """

    chi2: float
    dof: int
    p_value: float
    residual_scale: float
    noise: NoiseModel
    estimated_noise: NoiseModel | None
    estimated_scale: float | None
    worst: tuple[Configuration, ...]
    passed: bool
    n_rows: int = 0
    n_outliers: int = 0
    unit: str = "m"
    source: str = "given"
    unexplained: float | None = None
    warning: str | None = None

    @property
    def explains_nothing(self) -> bool:
        """The residual of a fit whose noise it gave itself is not small against the measured
        motion (:data:`UNEXPLAINED_FAIL`): the model does not describe the data."""
        return self.unexplained is not None and self.unexplained > UNEXPLAINED_FAIL

    @property
    def too_many_outliers(self) -> bool:
        """More than MAX_OUTLIERS of the rows are outliers: a systematic error, not a few."""
        return self.n_outliers > MAX_OUTLIERS * self.n_rows

    def causes(self) -> list[str]:
        """Likely causes of a failed test, most likely first."""
        causes = [
            "joint columns in the wrong order or units (degrees instead of radians), or joints "
            "logged at the wrong time (a frozen or lagging logger)",
            "the wrong measured frame or mount (--frame, --offset), or poses of the wrong "
            "convention (camera in target instead of target in camera)",
            "the wrong observation kind (--observation: target-in-camera, tool-in-tracker, "
            "point-in-tracker)",
            f"the noise assumed too small ({self._noise_options()})",
        ]
        if self.estimated_scale is not None and self.estimated_scale <= SCALE_FAIL:
            causes.insert(0, causes.pop())  # the repetitions' noise explains the residual
        return causes

    def message(self) -> str:
        """Why the fit was rejected: the statistic, the likely causes, the worst configurations."""
        if self.source == "estimated":
            return self._estimated_message()
        kept = self.n_outliers and not self.too_many_outliers
        inliers = " on the measurements the robust loss kept" if kept else ""
        lines = [
            f"the fit does not explain the data: its residual{inliers} is "
            f"{self.residual_scale:.3g} times what the assumed noise gives (chi2 = {self.chi2:.4g} "
            f"with {self.dof} degrees of freedom, p = {self.p_value:.2g})."
        ]
        if self.too_many_outliers:
            lines.append(
                f"The robust loss down-weighted {self.n_outliers} of {self.n_rows} measurements, "
                f"more than {MAX_OUTLIERS:.0%}: the errors are systematic, not a few outliers."
            )
        if self.estimated_noise is not None and self.estimated_scale is not None:
            lines.append(
                f"The repeated measurements give a noise of {self._noise_text()}, against which "
                f"the residual is {self.estimated_scale:.3g} times the noise."
            )
        lines.append("Likely causes, most likely first:")
        lines += [f"  {i}. {cause}" for i, cause in enumerate(self.causes(), start=1)]
        worst = ", ".join(f"{c.pose_id} ({c.noise_units:.3g})" for c in self.worst)
        lines.append(f"Worst configurations (pose id, residual in noise units): {worst}.")
        return "\n".join(lines)

    @property
    def implausible_noise(self) -> bool:
        """An estimated noise beyond what any sensor has (:data:`pinocal.fit.noise.BEYOND`)."""
        return not NoiseEstimate(self.noise, self.source).plausible

    def _estimated_message(self) -> str:
        """Why a fit with the noise estimated from its residual was rejected."""
        n, limit = self.noise, BEYOND
        lines = []
        if self.implausible_noise:
            lines.append(
                f"the fit does not explain the data: its residual needs a noise of "
                f"{1e3 * n.sigma_position:.3g} mm, {np.rad2deg(n.sigma_angle):.3g} deg, more "
                f"than any calibration sensor has (at most {1e3 * limit.sigma_position:g} mm, "
                f"{np.rad2deg(limit.sigma_angle):g} deg)."
            )
        if self.explains_nothing:
            lines.append(
                f"{'T' if not lines else 'And t'}he fit leaves a position residual of "
                f"{self.unexplained:.0%} of the spread of the measured positions (more than "
                f"{UNEXPLAINED_FAIL:.0%}): the model does not explain the measured motion."
            )
        if self.too_many_outliers:
            lines.append(
                f"{'T' if not lines else 'And t'}he robust loss down-weighted {self.n_outliers} of "
                f"{self.n_rows} measurements, more than {MAX_OUTLIERS:.0%}, against the noise "
                "estimated from the others: the errors are systematic, not a few outliers."
            )
        lines.append("Likely causes, most likely first:")
        causes = self.causes()[:-1]  # not the noise: it was estimated
        lines += [f"  {i}. {cause}" for i, cause in enumerate(causes, start=1)]
        worst = ", ".join(f"{c.pose_id} ({c.noise_units:.3g})" for c in self.worst)
        lines.append(f"Worst configurations (pose id, residual in noise units): {worst}.")
        return "\n".join(lines)

    def _noise_options(self) -> str:
        """The command-line options that set the assumed noise, with its values."""
        if self.unit == "px":
            return f"--sigma-px {self.noise.sigma_position:g}"
        return (
            f"--noise-mm {1e3 * self.noise.sigma_position:g}, "
            f"--noise-deg {np.rad2deg(self.noise.sigma_angle):g}"
        )

    def _noise_text(self) -> str:
        """The estimated noise in words and units."""
        estimated = self.estimated_noise
        assert estimated is not None  # called with repetitions only
        if self.unit == "px":
            return f"{estimated.sigma_position:.3g} px"
        return (
            f"{1e3 * estimated.sigma_position:.3g} mm, {np.rad2deg(estimated.sigma_angle):.3g} deg"
        )

    def as_dict(self) -> dict:
        """The record of calibration.json."""
        estimated = self.estimated_noise
        return {
            "chi2": self.chi2,
            "dof": self.dof,
            "p_value": self.p_value,
            "residual_scale": self.residual_scale,
            "passed": self.passed,
            "thresholds": {"p_value": P_FAIL, "residual_scale": SCALE_FAIL},
            "assumed_noise": _noise_dict(self.noise, self.unit),
            "noise_source": self.source,
            "estimated_noise": None if estimated is None else _noise_dict(estimated, self.unit),
            "estimated_residual_scale": self.estimated_scale,
            "unexplained_fraction": self.unexplained,
            "warning": self.warning,
            "n_rows": self.n_rows,
            "n_outliers": self.n_outliers,
            "worst_configurations": [
                {"index": c.index, "pose_id": c.pose_id, "noise_units": c.noise_units}
                for c in self.worst
            ],
        }


def _noise_dict(noise: NoiseModel, unit: str) -> dict[str, float]:
    """The noise record: ``sigma_px`` for pixels, else ``sigma_position_mm, sigma_angle_deg``."""
    if unit == "px":
        return {"sigma_px": noise.sigma_position}
    return {
        "sigma_position_mm": 1e3 * noise.sigma_position,
        "sigma_angle_deg": float(np.rad2deg(noise.sigma_angle)),
    }


def noise_units(problem: Problem, x: npt.ArrayLike, noise: NoiseModel) -> np.ndarray:
    """Residual of each error row in noise units, shape (n_rows,) (row weights ignored)."""
    e = problem.errors(x)
    S = row_covariances(problem, x, noise)
    whitened = np.linalg.solve(S, e[:, :, None])[:, :, 0]
    return np.sqrt(np.einsum("ri,ri->r", e, whitened) / e.shape[1])


def configuration_ids(problem: Problem) -> np.ndarray:
    """The ``pose`` id of each configuration (its index when the data carry none)."""
    ids = getattr(problem.measurements, "pose_ids", None)
    return np.arange(len(problem.measurements)) if ids is None else np.asarray(ids)


def worst_configurations(
    problem: Problem, units: np.ndarray, n: int = N_WORST
) -> tuple[Configuration, ...]:
    """The n configurations whose rows have the largest residuals, worst first."""
    rows = problem.kind.row_configurations()
    per = np.zeros(len(problem.measurements))
    np.maximum.at(per, rows, units)
    ids = configuration_ids(problem)
    order = np.argsort(-per, kind="stable")[:n]
    return tuple(Configuration(int(k), int(ids[k]), float(per[k])) for k in order)


def estimate_noise(problem: Problem) -> NoiseModel | None:
    """The sensor noise from the spread of repeated measurements (pooled); None without any.

    The spread of a pose is of its local twist, whose angular part matches (roll, pitch, yaw)
    noise to first order away from pitch = ±90°.
    """
    m = problem.measurements
    if getattr(m, "spread", None) is None:
        return None
    spread = np.asarray(m.spread, dtype=float)
    dof = (np.asarray(m.repetitions) - 1).astype(float)
    valid = np.all(np.isfinite(spread), axis=1) & (dof > 0)
    if not np.any(valid):
        return None
    variance = np.sum(dof[valid, None] * spread[valid] ** 2, axis=0) / dof[valid].sum()
    position = float(np.sqrt(np.mean(variance[:3])))
    angle = float(np.sqrt(np.mean(variance[3:]))) if len(variance) > 3 else 0.0
    return NoiseModel(position, angle)


def assess(
    problem: Problem,
    x: npt.ArrayLike,
    noise: NoiseModel,
    residual_scale: float | None = None,
    outliers: np.ndarray | None = None,
    estimate: NoiseEstimate | None = None,
) -> GoodnessOfFit:
    """The goodness of fit of ``problem`` at its solution x under the assumed ``noise``.

    Args:
        problem: The fitted problem (with its robust row weights, if any).
        x: The solution.
        noise: The assumed sensor noise.
        residual_scale: Under ``noise``, if already computed (``Uncertainty.residual_scale``).
        outliers: Rows a robust loss down-weighted, shape (n_rows,) bool: the test is on the
            others (and fails if they are more than MAX_OUTLIERS of the rows).
        estimate: Where ``noise`` comes from; an ``estimated`` noise is not tested by chi-square
            (the fit's own residual gave it) but against what a sensor can be, and the robust
            loss's outliers are counted against it.
    """
    source = "given" if estimate is None else estimate.source
    n_rows = len(problem.kind.row_configurations())
    n_out = 0 if outliers is None else int(np.count_nonzero(outliers))
    unit = problem.kind.length_unit
    dof = (n_rows - n_out) * problem.kind.dim - problem.size
    if not _positive(noise, problem.kind.dim):  # no noise assumed: nothing to test against
        nan = float("nan")
        return GoodnessOfFit(nan, dof, nan, nan, noise, None, None, (), True, n_rows, n_out, unit)
    tested = problem
    too_many = n_out > MAX_OUTLIERS * n_rows
    if outliers is not None and n_out and not too_many and dof > 0:
        tested = problem.with_row_weights(np.where(outliers, 0.0, 1.0))
        residual_scale = None
    elif too_many:  # rejected anyway: test the robust fit's own weighted residual
        dof = n_rows * problem.kind.dim - problem.size
    if residual_scale is None:
        residual_scale = covariance(tested, x, noise).residual_scale
    scale = residual_scale
    chi2 = dof * scale**2 if dof > 0 else float("nan")
    # chi2.sf without scipy.special's import (pinocal.fit.chi_square; scipy's chdtrc to ~1e-9)
    p = survival(dof, chi2) if dof > 0 else float("nan")
    estimated = estimate_noise(problem)
    estimated_scale = None
    if estimated is not None and _positive(estimated, problem.kind.dim):
        estimated_scale = covariance(tested, x, estimated).residual_scale
    units = noise_units(problem, x, noise)
    inconsistent = dof > 0 and p < P_FAIL and scale > SCALE_FAIL
    unexplained, warning = None, None
    if source == "estimated":
        unexplained = unexplained_fraction(problem, x)
        explained = unexplained is None or unexplained <= UNEXPLAINED_FAIL
        inconsistent = not (NoiseEstimate(noise, source).plausible and explained)
        warning = NoiseEstimate(noise, source).warning() if not inconsistent else None
    passed = not (inconsistent or too_many)
    if passed and warning:
        log.warning("%s", warning)
    worst = worst_configurations(problem, units)
    return GoodnessOfFit(
        chi2,
        dof,
        p,
        scale,
        noise,
        estimated,
        estimated_scale,
        worst,
        passed,
        n_rows,
        n_out,
        unit,
        source,
        unexplained,
        warning if passed else None,
    )


def unexplained_fraction(problem: Problem, x: npt.ArrayLike) -> float | None:
    """Position residual RMS over the RMS spread of the measured positions about their mean
    (target in camera, measured frame or markers in the tracker); None for pixels."""
    m = problem.measurements
    measured = getattr(m, "xyz", None)
    if measured is None and hasattr(m, "tMc"):
        measured = np.asarray(m.tMc)[:, :3, 3]
    if measured is None or problem.kind.length_unit != "m":
        return None
    spread = float(np.sqrt(np.mean(np.sum((measured - measured.mean(axis=0)) ** 2, axis=1))))
    e = problem.with_row_weights(None).errors(x)
    linear = ~np.asarray(problem.kind.angular, dtype=bool)
    residual = float(np.sqrt(np.mean(np.sum(e[:, linear] ** 2, axis=1))))
    return residual / spread if spread > 0 else None


def _positive(noise: NoiseModel, dim: int) -> bool:
    """Whether ``noise`` whitens errors of ``dim`` components (no zero sigma in use)."""
    return noise.sigma_position > 0 and (dim != 6 or noise.sigma_angle > 0)
