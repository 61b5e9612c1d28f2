"""New data against the calibrated arm: the nuisance-only re-fit, each pose's band, the χ² test.

The calibrated robot is held fixed (geometry and compliance); only the observation kind's
nuisance ``xi`` (the tracker or target pose, which may have moved; the markers) is re-fitted.
To first order the errors of the new data are

    e = A dxi + J_c dp + D n,

``A`` their Jacobian in the nuisance, ``J_c`` in the calibration's estimated parameters, whose
error ``dp ~ N(0, C)`` (the calibration's covariance), and ``D n`` the sensor noise in its own
frame. Their covariance is ``Σ = D Σ_n Dᵀ + J_c C J_cᵀ``; the nuisance is fitted by generalised
least squares with it, and the minimum

    T = min_xi (e - A dxi)ᵀ Σ⁻¹ (e - A dxi)  ~  χ²(m - rank A)

if the arm is as calibrated. The residual's own covariance ``V = Σ - A (Aᵀ Σ⁻¹ A)⁻¹ Aᵀ`` gives
each pose's band: the RMS position [mm] (and angle [mrad]) error the calibration predicts there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pinocal.check.folder import CalibratedArm
from pinocal.exceptions import InvalidInput
from pinocal.fit.problem import Problem
from pinocal.fit.solvers import calibrate
from pinocal.fit.uncertainty import noise_blocks
from pinocal.model.error_models.base import ErrorModel
from pinocal.observations.measurements import Measurements, PointMeasurements

GLS_STEPS = 3  # Gauss-Newton steps of the nuisance with Σ (from the weighted LM fit's point)


@dataclass(frozen=True)
class Whitened:
    """The linearised check problem at the fitted nuisance, whitened by ``Σ = L Lᵀ``.

    Attributes:
        e: Unweighted errors at the fit, shape (m,) [m, rad].
        r: ``L⁻¹ e`` (unitless), shape (m,).
        A: ``L⁻¹ de/dxi``, shape (m, n_nuisance).
        L: Cholesky factor of Σ, shape (m, m).
        V: Covariance of the fitted errors e, shape (m, m) [m, rad]^2.
        problem: The problem of the drift model (all its parameters free) at the fitted nuisance.
        x: Its unknowns at the fit (drift parameters at the calibration, then xi).
        dim: Components of one error row.
        rows: The configuration of each error row.
    """

    e: np.ndarray
    r: np.ndarray
    A: np.ndarray
    L: np.ndarray
    V: np.ndarray
    problem: Problem
    x: np.ndarray
    dim: int
    rows: np.ndarray

    @property
    def statistic(self) -> float:
        """T = rᵀ r of the GLS fit (χ² under 'still as calibrated')."""
        return float(self.r @ self.r)

    @property
    def dof(self) -> int:
        """Degrees of freedom of T: error components less the nuisance's rank."""
        rank = np.linalg.matrix_rank(self.A) if self.A.size else 0
        return int(len(self.r) - rank)

    def whiten(self, J: np.ndarray) -> np.ndarray:
        """``L⁻¹ J`` for columns J of the errors' Jacobian."""
        return np.linalg.solve(self.L, J)


def fit_nuisance(
    arm: CalibratedArm,
    drift: ErrorModel,
    p_drift: np.ndarray,
    measurements: Measurements | PointMeasurements,
) -> Whitened:
    """Re-fit the nuisance of ``measurements`` with the calibrated arm fixed (module docstring).

    Args:
        arm: The calibration.
        drift: An error model whose parameters at ``p_drift`` are the calibrated arm (the drift
            groups of :mod:`pinocal.check.drift` are its columns).
        p_drift: Those parameters.
        measurements: The new data, of the calibration's kind.

    Raises:
        InvalidInput: Too few data to place the nuisance.
    """
    frames = Problem(drift, measurements, "plate", (), arm.k_w, p_drift, arm.observation)
    x = calibrate(frames, "lm").x if frames.size else frames.x0()  # weighted LS: the start
    xi = x[len(frames.free) :]
    full = Problem(drift, measurements, "plate", None, 1.0, p_drift, arm.observation)
    calibrated = Problem(arm.model, measurements, "plate", arm.free, 1.0, arm.p, arm.observation)
    n = drift.size
    for _ in range(GLS_STEPS + 1):
        z = np.concatenate([p_drift, xi])
        e, J = full.residuals_and_jacobian(z)
        _, Jc = calibrated.residuals_and_jacobian(np.concatenate([arm.p[list(arm.free)], xi]))
        Jc = Jc[:, : len(arm.free)]
        S = _noise_covariance(full, z, arm)
        Sigma = S + Jc @ arm.covariance @ Jc.T
        L = np.linalg.cholesky(Sigma + 1e-30 * np.eye(len(Sigma)))
        r, A = np.linalg.solve(L, e), np.linalg.solve(L, J[:, n:])
        if not A.size:
            break
        step = np.linalg.lstsq(A, -r, rcond=None)[0]
        r, e, xi = r + A @ step, e + L @ (A @ step), xi + step  # linearly at the new xi
        if np.linalg.norm(step) < 1e-12:
            break
    info = A.T @ A if A.size else np.zeros((0, 0))
    B = L @ A if A.size else np.zeros((len(e), 0))
    V = Sigma - B @ np.linalg.pinv(info) @ B.T if A.size else Sigma
    z = np.concatenate([p_drift, xi])
    return Whitened(e, r, A, L, V, full, z, full.kind.dim, full.kind.row_configurations())


def _noise_covariance(problem: Problem, x: np.ndarray, arm: CalibratedArm) -> np.ndarray:
    """``D Σ_n Dᵀ``: the covariance of the unweighted errors from the sensor noise (dense)."""
    D = noise_blocks(problem, x).dense()
    variances = problem.kind.noise_variances(arm.noise.sigma_position, arm.noise.sigma_angle)
    return (D * variances) @ D.T


def check_size(arm: CalibratedArm, measurements: Measurements | PointMeasurements) -> None:
    """Refuse data too few to re-fit the nuisance and still test anything.

    Raises:
        InvalidInput: Fewer than 2 configurations.
    """
    if len(measurements) < 2:
        raise InvalidInput(
            f"a check needs at least 2 configurations of {arm.observation} data (the "
            f"{'tracker' if 'tracker' in arm.observation else 'target'} pose is re-fitted); "
            f"got {len(measurements)}; 8 planned ones (pinocal plan --for check) are enough"
        )


@dataclass(frozen=True)
class PoseBand:
    """One configuration of the new data against the band the calibration predicts.

    Attributes:
        pose: The configuration's index in the data file order.
        position_mm: Its position error after the nuisance re-fit [mm].
        angle_mrad: Its angle error [mrad] (None for marker positions).
        band_position_mm: The RMS position error the calibration predicts there [mm].
        band_angle_mrad: The RMS angle error predicted [mrad] (None for markers).
        chi2: Its own share of T (its rows' whitened residual), unitless.
        nominal_position_mm: The nominal robot's position error, its nuisance re-fitted [mm].
        nominal_angle_mrad: The nominal robot's angle error [mrad] (None for markers).
    """

    pose: int
    position_mm: float
    angle_mrad: float | None
    band_position_mm: float
    band_angle_mrad: float | None
    chi2: float
    nominal_position_mm: float
    nominal_angle_mrad: float | None

    def as_dict(self) -> dict:
        """The record of one pose."""
        return dict(self.__dict__)


def pose_bands(fit: Whitened, nominal_errors: np.ndarray) -> tuple[PoseBand, ...]:
    """Each configuration's errors against its band (the rows of one configuration pooled).

    Its ``chi2`` is ``e_kᵀ V_kk⁺ e_k``, its errors against their own predicted covariance
    (about χ² with its components' degrees of freedom, less its share of the nuisance).

    Args:
        fit: The check fit.
        nominal_errors: The nominal robot's errors, shape (n_rows, dim) [m, rad].
    """
    dim = fit.dim
    E = fit.e.reshape(-1, dim)
    out = []
    for k in np.unique(fit.rows):
        sel = np.flatnonzero(fit.rows == k)
        components = (sel[:, None] * dim + np.arange(dim)).ravel()
        Vk = fit.V[np.ix_(components, components)]
        ek = fit.e[components]
        chi2 = float(ek @ np.linalg.pinv(Vk, rcond=1e-10, hermitian=True) @ ek)
        blocks = [Vk[i * dim : (i + 1) * dim, i * dim : (i + 1) * dim] for i in range(len(sel))]
        band = np.sqrt([np.trace(b[:3, :3]) for b in blocks])
        angle = band_angle = nominal_angle = None
        if dim == 6:
            angle = _rms_mm(np.linalg.norm(E[sel, 3:], axis=1))
            band_angle = _rms_mm(np.sqrt([np.trace(b[3:, 3:]) for b in blocks]))
            nominal_angle = _rms_mm(np.linalg.norm(nominal_errors[sel, 3:], axis=1))
        out.append(
            PoseBand(
                int(k),
                _rms_mm(np.linalg.norm(E[sel, :3], axis=1)),
                angle,
                _rms_mm(band),
                band_angle,
                chi2,
                _rms_mm(np.linalg.norm(nominal_errors[sel, :3], axis=1)),
                nominal_angle,
            )
        )
    return tuple(out)


def _rms_mm(values: np.ndarray) -> float:
    """RMS of values [m or rad] in mm or mrad."""
    return float(1e3 * np.sqrt(np.mean(np.square(values))))


def nominal_errors(
    arm: CalibratedArm, measurements: Measurements | PointMeasurements
) -> np.ndarray:
    """The nominal robot's errors (the fit's start: nominal geometry, hand-eye mount), its
    nuisance fitted alone on the new data, shape (n_rows, dim) [m, rad]."""
    frames = Problem(arm.model, measurements, "plate", (), arm.k_w, arm.p_start, arm.observation)
    x = calibrate(frames, "lm").x if frames.size else frames.x0()
    return frames.errors(x)
