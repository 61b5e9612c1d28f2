"""Parameter uncertainty from the measurement noise, and the Cramér-Rao bound.

Noise n_k on each measured tMc_k = (R, p) is Gaussian on (x, y, z, roll, pitch, yaw) with covariance
``Sigma_n = diag(sigma_p^2 I3, sigma_theta^2 I3) / repetitions``. In the local frame of tMc it is
the twist ``nu_k = (R^T dp, J_rpy dr)``. The errors e depend on the noise linearly to first order,
``de = D n``, so the least-squares estimate with weights W and Jacobian J_w has the covariance

    C = A (W D Sigma_n D^T W) A^T,   A = (J_w^T J_w)^-1 J_w^T,

(a sandwich: adjacent pairs share measurements, so residuals are correlated). The Cramér-Rao bound
is the covariance of the efficient estimator, ``(J_e^T (D Sigma_n D^T)^-1 J_e)^-1`` of the absolute
(plate) formulation, in which each measurement enters once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.fit.problem import Problem
from pinocal.model.kinematics import Kinematics
from pinocal.simulation.camera import NoiseModel


@dataclass(frozen=True)
class Uncertainty:
    """Covariance of the unknowns x of a problem.

    Attributes:
        names: Names of the unknowns.
        covariance: Shape (size, size), [m, rad]^2, for the stated noise model.
        residual_scale: sqrt(cost / expected cost): about 1 if the noise model is right.
    """

    names: tuple[str, ...]
    covariance: np.ndarray
    residual_scale: float

    @property
    def standard_errors(self) -> np.ndarray:
        """sqrt(diag(covariance)), shape (size,) [m, rad]."""
        return np.sqrt(np.clip(np.diag(self.covariance), 0, None))


def _local_noise_map(T: pin.SE3) -> np.ndarray:
    """d(local twist of T) / d(x, y, z, roll, pitch, yaw), shape (6, 6)."""
    rpy = pin.rpy.matrixToRpy(T.rotation)
    out = np.zeros((6, 6))
    out[:3, :3] = T.rotation.T
    out[3:, 3:] = pin.rpy.computeRpyJacobian(rpy, pin.LOCAL)
    return out


def noise_jacobian(problem: Problem, x: npt.ArrayLike) -> np.ndarray:
    """d(unweighted errors) / d(measurement noise), shape (6 n_errors, 6 N)."""
    meas = problem.measurements
    p = problem.parameters(x)
    poses = problem.kinematics.poses(p, meas.qs)
    N = len(meas)
    maps = [_local_noise_map(meas.pose(k)) for k in range(N)]
    if problem.formulation == "plate":
        oMc = problem.plate_pose(x)
        D = np.zeros((6 * N, 6 * N))
        for k, T in enumerate(poses):
            X = meas.pose(k).actInv(T.actInv(oMc))
            block = -pin.Jlog6(X) @ X.toActionMatrixInverse() @ maps[k]
            D[6 * k : 6 * k + 6, 6 * k : 6 * k + 6] = block
        return D
    index = problem._pairs  # noqa: SLF001 (same package)
    D = np.zeros((6 * len(index), 6 * N))
    for i, (k, l) in enumerate(index):
        M = meas.pose(k) * meas.pose(l).inverse()
        dT = poses[k].actInv(poses[l])
        Jl = pin.Jlog6(dT.actInv(M)) @ meas.pose(l).toActionMatrix()
        D[6 * i : 6 * i + 6, 6 * k : 6 * k + 6] = Jl @ maps[k]
        D[6 * i : 6 * i + 6, 6 * l : 6 * l + 6] = -Jl @ maps[l]
    return D


def noise_covariance(problem: Problem, noise: NoiseModel) -> np.ndarray:
    """Covariance of the averaged measurement noise, shape (6 N, 6 N)."""
    diag = np.array([noise.sigma_position] * 3 + [noise.sigma_angle] * 3) ** 2
    reps = problem.measurements.repetitions
    return np.diag(np.concatenate([diag / r for r in reps]))


def covariance(problem: Problem, x: npt.ArrayLike, noise: NoiseModel) -> Uncertainty:
    """Sandwich covariance of the least-squares estimate x of ``problem``."""
    r, J = problem.residuals_and_jacobian(x)
    w = problem._weights(len(r) // 6)  # noqa: SLF001
    D = noise_jacobian(problem, x) * w[:, None]
    S = D @ noise_covariance(problem, noise) @ D.T
    A = np.linalg.solve(J.T @ J, J.T)
    C = A @ S @ A.T
    P = np.eye(len(r)) - J @ A
    expected = float(np.trace(P @ S))
    scale = float(np.sqrt((r @ r) / expected)) if expected > 0 else float("nan")
    return Uncertainty(problem.names, C, scale)


def cramer_rao(problem: Problem, x: npt.ArrayLike, noise: NoiseModel) -> np.ndarray:
    """The Cramér-Rao bound of the unknowns of a ``plate``-formulation problem at x."""
    if problem.formulation != "plate":
        raise ValueError("the Cramér-Rao bound is computed on the plate formulation")
    # k_w = 1: all weights are 1, so this Jacobian is that of the unweighted errors.
    e_problem = Problem(
        problem.error_model, problem.measurements, "plate", problem.free, 1.0, problem.p0
    )
    _, J = e_problem.residuals_and_jacobian(x)
    D = noise_jacobian(e_problem, x)
    S = D @ noise_covariance(e_problem, noise) @ D.T
    return np.linalg.inv(J.T @ np.linalg.solve(S, J))


def predicted_pose_rms(
    problem: Problem, x: npt.ArrayLike, C: np.ndarray, qs: npt.ArrayLike
) -> tuple[float, float]:
    """Predicted RMS position [m] and orientation [rad] error at qs from the covariance C of x.

    This is the ``aligned`` view: only the identified parameters are in error.
    """
    n_free = len(problem.free)
    kin = Kinematics(problem.error_model)
    _, J = kin.poses_and_jacobians(problem.parameters(x), qs)
    J = J[:, :, list(problem.free)]
    Cp = C[:n_free, :n_free]
    cov = np.einsum("kij,jl,kml->kim", J, Cp, J)
    position = float(np.sqrt(np.mean(np.trace(cov[:, :3, :3], axis1=1, axis2=2))))
    orientation = float(np.sqrt(np.mean(np.trace(cov[:, 3:, 3:], axis1=1, axis2=2))))
    return position, orientation
