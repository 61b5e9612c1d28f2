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
import pinocchio as pin

from pinocal.check.folder import CalibratedArm
from pinocal.exceptions import InvalidInput
from pinocal.fit.problem import Problem
from pinocal.fit.solvers import calibrate
from pinocal.fit.uncertainty import noise_blocks
from pinocal.model.error_models.base import ErrorModel
from pinocal.observations import POSE_KINDS
from pinocal.observations.measurements import Measurements, PointMeasurements

GLS_STEPS = 3  # Gauss-Newton steps with Σ, from the robust (Cauchy) fit's point


#: A configuration whose robust-fit residual exceeds this [noise units] is a gross error (a
#: relabelled body, a flipped pose): named, kept out of the fit and the group tests, and enough
#: on its own for "drifted" (impossible under the noise).
GROSS_UNITS = 20.0


@dataclass(frozen=True)
class Whitened:
    """The linearised check problem at the fit, whitened by ``Σ = L Lᵀ`` (kept rows only).

    Attributes:
        e: Unweighted errors of every row at the fit, shape (n_rows * dim,) [m, rad].
        r: ``L⁻¹ e`` of the kept components (unitless).
        A: ``L⁻¹ de/dz`` of the kept components, z the fitted unknowns (``free`` drift
            parameters, then the nuisance), shape (m, len(z)).
        L: Cholesky factor of Σ over the kept components, shape (m, m).
        V: Covariance of the fitted errors e over every row, shape (n_rows * dim,)^2 [m, rad]^2
            (the gross rows' too, predicted from the fit of the others).
        problem: The problem of the drift model (all its parameters free) at the fit.
        x: Its unknowns at the fit (drift parameters, then xi).
        dim: Components of one error row.
        rows: The configuration of each error row.
        kept: Which components enter the fit and the test, boolean (n_rows * dim,).
        gross: Configurations left out as gross errors (indices in the data).
        free: Drift parameters fitted with the nuisance (none for the check itself).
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
    kept: np.ndarray
    gross: tuple[int, ...]
    free: tuple[int, ...]

    @property
    def statistic(self) -> float:
        """T = rᵀ r of the GLS fit (χ² under 'still as calibrated')."""
        return float(self.r @ self.r)

    @property
    def dof(self) -> int:
        """Degrees of freedom of T: kept error components less the fitted unknowns' rank."""
        rank = np.linalg.matrix_rank(self.A) if self.A.size else 0
        return int(len(self.r) - rank)

    @property
    def nuisance_columns(self) -> np.ndarray:
        """``A``'s nuisance columns (after the fitted drift parameters)."""
        return self.A[:, len(self.free) :]

    def whiten(self, J: np.ndarray) -> np.ndarray:
        """``L⁻¹ J`` for the kept rows of columns J of the errors' Jacobian (all rows)."""
        return np.linalg.solve(self.L, J[self.kept])


def fit_nuisance(
    arm: CalibratedArm,
    drift: ErrorModel,
    p_drift: np.ndarray,
    measurements: Measurements | PointMeasurements,
    free: tuple[int, ...] = (),
    gross: tuple[int, ...] | None = None,
    start: np.ndarray | None = None,
) -> Whitened:
    """Re-fit the nuisance of ``measurements`` with the calibrated arm fixed (module docstring).

    A robust (Cauchy) fit places the nuisance first, so that a gross error (a flipped pose)
    cannot drag it; configurations beyond :data:`GROSS_UNITS` there are left out (if fewer than
    half), then generalised least squares with Σ on the rest.

    Args:
        arm: The calibration.
        drift: An error model whose parameters at ``p_drift`` are the calibrated arm (the drift
            groups of :mod:`pinocal.check.drift` are its columns).
        p_drift: Those parameters.
        measurements: The new data, of the calibration's kind.
        free: Drift parameters to fit with the nuisance (a group's re-fit); () for the check.
        gross: The configurations to leave out (None: found here).
        start: The nuisance correction to start from (that of another fit of these data,
            whose frame reference is the same); None for the robust consensus start.
    """
    from pinocal.fit.goodness import noise_units

    frames = Problem(drift, measurements, "plate", free, arm.k_w, p_drift, arm.observation)
    x = robust_start(frames, arm, start)
    rows = frames.kind.row_configurations()
    if gross is None:
        units = noise_units(frames, x, arm.noise)
        bad = np.unique(rows[units > GROSS_UNITS])
        few = 2 * len(bad) < len(measurements) and len(measurements) - len(bad) >= 3
        gross = tuple(int(k) for k in bad) if few else ()
    full = Problem(drift, measurements, "plate", None, 1.0, p_drift, arm.observation)
    calibrated = Problem(arm.model, measurements, "plate", arm.free, 1.0, arm.p, arm.observation)
    dim = full.kind.dim
    kept = np.repeat(~np.isin(rows, gross), dim)
    columns = np.r_[np.asarray(free, dtype=int), drift.size + np.arange(full.n_nuisance)]
    z = x.copy()  # (free drift parameters, nuisance)
    n_free = len(free)
    for _ in range(GLS_STEPS + 1):
        p = p_drift.copy()
        p[list(free)] = z[:n_free]
        point = np.concatenate([p, z[n_free:]])
        e, J = full.residuals_and_jacobian(point)
        xc = np.concatenate([arm.p[list(arm.free)], z[n_free:]])
        Jc = calibrated.residuals_and_jacobian(xc)[1][:, : len(arm.free)]
        Sigma_all = _noise_covariance(full, point, arm) + Jc @ arm.covariance @ Jc.T
        Sigma = Sigma_all[np.ix_(kept, kept)]
        L = np.linalg.cholesky(Sigma + 1e-30 * np.eye(len(Sigma)))
        r, A = np.linalg.solve(L, e[kept]), np.linalg.solve(L, J[np.ix_(kept, columns)])
        if not A.size:
            break
        step = np.linalg.lstsq(A, -r, rcond=None)[0]
        Jall = J[:, columns]
        r, e, z = r + A @ step, e + Jall @ step, z + step  # linearly at the new point
        if np.linalg.norm(step) < 1e-12:
            break
    p = p_drift.copy()
    p[list(free)] = z[:n_free]
    V = Sigma_all
    if A.size:  # cov(e - J dz): P = Σ[:, kept] L⁻ᵀ A equals J on the kept rows
        Jz, M = J[:, columns], np.linalg.pinv(A.T @ A)
        P = Sigma_all[:, kept] @ np.linalg.solve(L.T, A)
        V = Sigma_all - P @ M @ Jz.T - Jz @ M @ P.T + Jz @ M @ Jz.T
    return Whitened(
        e, r, A, L, V, full, np.concatenate([p, z[n_free:]]), dim, rows, kept, gross, free
    )


#: Rows within this many noise units of a candidate fixed frame count as its consensus.
CONSENSUS_UNITS = 5.0
ROBUST_ROUNDS = 6


def robust_start(
    frames: Problem, arm: CalibratedArm, start: np.ndarray | None = None
) -> np.ndarray:
    """The unknowns of ``frames`` fitted so that gross rows cannot drag the fixed frame.

    For pose kinds every configuration alone gives the fixed frame; the one most other rows
    agree with (within :data:`CONSENSUS_UNITS`) starts the fit, as RANSAC would (a
    third of the rows relabelled does not move it), unless ``start`` is given. Then a
    Cauchy-weighted LM (IRLS).
    """
    from pinocal.fit.goodness import noise_units
    from pinocal.fit.robust import loss_weights
    from pinocal.fit.solvers.lm import solve_lm

    x = frames.x0()
    n_free = len(frames.free)
    reference = frames.nuisance(x).frame
    if start is not None:
        x[n_free:] = start
    elif arm.observation in POSE_KINDS and frames.n_nuisance == 6 and reference is not None:
        poses = frames.kinematics.poses(frames.parameters(x), frames.measurements.qs)
        best = (-1, np.inf)
        for k in range(len(frames.measurements)):
            one = frames.kind.subset([k]).reference(poses[k : k + 1]).frame
            trial = x.copy()
            trial[n_free:] = pin.log6(reference.actInv(one)).vector
            units = noise_units(frames, trial, arm.noise)
            score = (int(np.sum(units < CONSENSUS_UNITS)), -float(np.median(units)))
            if score > best:
                best, x_best = score, trial
        x = x_best
    weights = np.ones(len(frames.kind.row_configurations()))
    for _ in range(ROBUST_ROUNDS):
        x = solve_lm(frames.with_row_weights(weights), x).x
        new = loss_weights("cauchy", noise_units(frames, x, arm.noise), 3.0)
        if np.max(np.abs(new - weights)) < 1e-3:
            break
        weights = new
    return x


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
        pose: The configuration's index in the data (file order).
        pose_id: Its ``pose`` id in the file.
        gross: Whether it was left out as a gross error (:data:`GROSS_UNITS`).
        position_mm: Its position error after the nuisance re-fit [mm].
        angle_mrad: Its angle error [mrad] (None for marker positions).
        band_position_mm: The RMS position error the calibration predicts there [mm].
        band_angle_mrad: The RMS angle error predicted [mrad] (None for markers).
        chi2: Its own share of T (its rows' whitened residual), unitless.
        nominal_position_mm: The nominal robot's position error, its nuisance re-fitted [mm].
        nominal_angle_mrad: The nominal robot's angle error [mrad] (None for markers).
    """

    pose: int
    pose_id: int
    gross: bool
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


def pose_bands(
    fit: Whitened, nominal_errors: np.ndarray, pose_ids: np.ndarray
) -> tuple[PoseBand, ...]:
    """Each configuration's errors against its band (the rows of one configuration pooled).

    Its ``chi2`` is ``e_kᵀ V_kk⁺ e_k``, its errors against their own predicted covariance
    (about χ² with its components' degrees of freedom, less its share of the nuisance).

    Args:
        fit: The check fit.
        nominal_errors: The nominal robot's errors, shape (n_rows, dim) [m, rad].
        pose_ids: The ``pose`` id of each configuration.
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
                int(pose_ids[k]),
                int(k) in fit.gross,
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
