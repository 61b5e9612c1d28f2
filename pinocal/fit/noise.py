"""Where the noise comes from: given, assumed, or estimated from the fit's own residual.

A user who gives ``--noise-mm/--noise-deg`` (or whose data repeat each configuration) has the
fit judged against that noise (:mod:`pinocal.fit.goodness`). Without either, nobody measured the
noise, and a default judged as a fact refuses good data from a sensor noisier than the default.
The noise is then estimated from the residual of the fit, by the method of moments: the
covariance of each unweighted error row is linear in the two variances,

    E[e_r e_r^T] = sigma_p^2 S_p,r + sigma_theta^2 S_theta,r      (S of unit noise),

so the sums of squares of the position and the angle components over the kept rows, divided by
``1 - size / m`` (the unknowns take that share of the residual), give a 2 x 2 linear system for
(sigma_p^2, sigma_theta^2). The estimate is then checked against what a sensor can be:
:data:`PLAUSIBLE` bounds the noise of the trackers and calibration cameras a calibration would
usually use; an estimate beyond it is reported with a warning naming the sensor class it
suggests (:func:`sensor_class`: a consumer depth camera's PnP at 1-2 m has 10-30 mm, 1-3 deg),
not refused, when the fit is otherwise consistent (:mod:`pinocal.fit.goodness` refuses fits that
explain little of the measured motion, too many outliers, and clusters of relabelled rows).
Beyond :data:`BEYOND` no sensor is that noisy: the residual is the data or the set-up being
wrong, and the fit is refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pinocal.fit.problem import Problem
from pinocal.fit.uncertainty import noise_blocks, row_covariances
from pinocal.observations.noise import NoiseModel

#: The largest noise a calibration sensor plausibly has (10 mm, 2 deg per axis): beyond it the
#: residual is a set-up or data error. Motion capture is ~0.1 mm, laser trackers ~0.05 mm, a
#: camera tracker or hand-eye PnP 1-5 mm and 0.1-1 deg.
PLAUSIBLE = NoiseModel(10e-3, float(np.deg2rad(2.0)))
#: Beyond this (50 mm, 10 deg per axis) no sensor is that noisy: a set-up or data error, refused.
BEYOND = NoiseModel(50e-3, float(np.deg2rad(10.0)))
#: (position [m], angle [rad], the sensor class a noise up to them suggests), smallest first.
SENSOR_CLASSES = (
    (0.2e-3, float(np.deg2rad(0.05)), "a motion-capture system or a laser tracker"),
    (5e-3, float(np.deg2rad(1.0)), "a camera tracker or a hand-eye camera's PnP"),
    (PLAUSIBLE.sigma_position, PLAUSIBLE.sigma_angle, "a camera's PnP of a small or far target"),
    (
        BEYOND.sigma_position,
        BEYOND.sigma_angle,
        "a consumer depth (RGB-D) camera's PnP at 1-2 m, or a target seen small in the image",
    ),
)


def sensor_class(noise: NoiseModel) -> str:
    """The sensor class a noise per axis suggests (:data:`SENSOR_CLASSES`), in words."""
    for position, angle, words in SENSOR_CLASSES:
        if noise.sigma_position <= position and noise.sigma_angle <= angle:
            return words
    return "no sensor: a set-up or data error"
#: The smallest estimate kept (a noise-free simulation gives rounding-level residuals).
FLOOR = NoiseModel(1e-9, 1e-9)


@dataclass(frozen=True)
class NoiseEstimate:
    """The noise a fit used and where it came from.

    Attributes:
        noise: The noise [m, rad] (px in sigma_position for pixels).
        source: ``given`` (by the user), ``assumed`` (the default, for data with repetitions,
            judged by the chi-square test) or ``estimated`` (from the fit's residual).
        n_rows: Error rows the estimate used (estimated only).
    """

    noise: NoiseModel
    source: str
    n_rows: int = 0

    @property
    def plausible(self) -> bool:
        """Whether a sensor can be this noisy (within :data:`BEYOND`; always for a given or
        assumed noise)."""
        return self.source != "estimated" or _within(self.noise, BEYOND)

    @property
    def large(self) -> bool:
        """An estimated noise beyond a calibration sensor's usual (:data:`PLAUSIBLE`) but one a
        sensor can have: reported with a warning (:meth:`warning`), not refused."""
        return self.plausible and not _within(self.noise, PLAUSIBLE)

    def warning(self) -> str | None:
        """Why a large estimated noise deserves attention, and the sensor it suggests."""
        if not self.large:
            return None
        n = self.noise
        return (
            f"the noise estimated from the residual, {1e3 * n.sigma_position:.3g} mm, "
            f"{np.rad2deg(n.sigma_angle):.3g} deg per axis, is larger than a calibration "
            f"sensor's usual (at most {1e3 * PLAUSIBLE.sigma_position:g} mm, "
            f"{np.rad2deg(PLAUSIBLE.sigma_angle):g} deg): it suggests {sensor_class(n)}. The "
            "fit is consistent with it and its standard errors are at that noise; a closer or "
            "larger target, or repeated measurements, would determine more"
        )

    def as_dict(self, unit: str = "m") -> dict:
        """The record of calibration.json."""
        out: dict = {"source": self.source}
        if unit == "px":
            out["sigma_px"] = self.noise.sigma_position
        else:
            out["sigma_position_mm"] = 1e3 * self.noise.sigma_position
            out["sigma_angle_deg"] = float(np.rad2deg(self.noise.sigma_angle))
        if self.source == "estimated":
            out["n_rows"] = self.n_rows
            out["method"] = "method of moments on the fit's residual, dof-corrected"
        return out

    def words(self, unit: str = "m") -> str:
        """``0.8 mm, 0.1 deg (given)``."""
        n = self.noise
        if unit == "px":
            text = f"{n.sigma_position:.3g} px"
        elif unit == "m" and self.noise.sigma_angle == 0:
            text = f"{1e3 * n.sigma_position:.3g} mm"
        else:
            text = f"{1e3 * n.sigma_position:.3g} mm, {np.rad2deg(n.sigma_angle):.3g} deg"
        how = {
            "given": "given",
            "assumed": "assumed: the default, not measured",
            "estimated": "estimated from the fit's residual",
        }[self.source]
        return f"{text} ({how})"


def _within(noise: NoiseModel, limit: NoiseModel) -> bool:
    return bool(
        noise.sigma_position <= limit.sigma_position and noise.sigma_angle <= limit.sigma_angle
    )


def residual_noise(
    problem: Problem, x: np.ndarray, rows: np.ndarray | None = None, robust: bool = False
) -> NoiseEstimate:
    """The noise that explains the residual of ``problem`` at its solution x.

    Args:
        problem: The fitted problem (its row weights are ignored).
        x: The solution.
        rows: Error rows to use (e.g. not the robust loss's outliers); None for all.
        robust: Sums of squares from the median row (times the number of rows, over the
            chi-square median of its components): up to half the rows may be gross errors.
    """
    unweighted = problem.with_row_weights(None)
    e = unweighted.errors(x)
    keep = np.arange(len(e)) if rows is None else np.asarray(rows)
    angular = np.asarray(problem.kind.angular, dtype=bool)
    blocks = noise_blocks(unweighted, x)  # the same for both unit noises: computed once
    S_p = row_covariances(unweighted, x, NoiseModel(1.0, 0.0), blocks)[keep]
    e = e[keep]
    m = e.size
    dof = max(m - problem.size, 1) / m
    if not angular.any():  # marker positions, pixels: one variance
        sp2 = _squares(e, robust) / (dof * np.trace(S_p, axis1=1, axis2=2).sum())
        position = max(float(np.sqrt(sp2)), FLOOR.sigma_position)
        angle = position / np.sqrt(problem.k_w)  # unused by these kinds: keeps their k_w
        return NoiseEstimate(NoiseModel(position, float(angle)), "estimated", len(keep))
    S_t = row_covariances(unweighted, x, NoiseModel(0.0, 1.0), blocks)[keep]
    lin, ang = ~angular, angular
    A = np.array(
        [
            [_trace(S_p, lin), _trace(S_t, lin)],
            [_trace(S_p, ang), _trace(S_t, ang)],
        ]
    )
    b = np.array([_squares(e[:, lin], robust), _squares(e[:, ang], robust)]) / dof
    variances = np.linalg.lstsq(A, b, rcond=None)[0]
    if np.any(variances <= 0):  # one component explains the other: the diagonal alone
        variances = b / np.diag(A)
    position, angle = np.sqrt(np.clip(variances, 0.0, None))
    noise = NoiseModel(
        max(float(position), FLOOR.sigma_position), max(float(angle), FLOOR.sigma_angle)
    )
    return NoiseEstimate(noise, "estimated", len(keep))


def _trace(S: np.ndarray, components: np.ndarray) -> float:
    """Sum over rows of the trace of S restricted to ``components``."""
    return float(np.einsum("rii->", S[:, components][:, :, components]))


def _squares(e: np.ndarray, robust: bool) -> float:
    """Sum of squares of rows e (n, k); robust: n times the median row's over the chi-square(k)
    median (Wilson-Hilferty), i.e. the sum clean Gaussian rows of that median would give."""
    squares = np.sum(e**2, axis=1)
    if not robust:
        return float(squares.sum())
    k = e.shape[1]
    chi2_median = k * (1.0 - 2.0 / (9.0 * k)) ** 3
    return float(len(squares) * np.median(squares) * k / chi2_median)
