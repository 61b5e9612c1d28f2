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


def noise_jacobian(problem: Problem, x: npt.ArrayLike) -> np.ndarray:
    """d(unweighted errors) / d(measurement noise), shape (n_errors * dim, n_noise).

    The noise is the sensor's own (x, y, z, roll, pitch, yaw) of each pose, or (x, y, z) of each
    marker position, in its own frame (see :meth:`ObservationKind.noise_jacobian`).
    """
    poses = problem.kinematics.poses(problem.parameters(x), problem.measurements.qs)
    return problem.kind.noise_jacobian(poses, problem.nuisance(x))


def noise_covariance(problem: Problem, noise: NoiseModel) -> np.ndarray:
    """Covariance of the averaged measurement noise, shape (n_noise, n_noise)."""
    return np.diag(problem.kind.noise_variances(noise.sigma_position, noise.sigma_angle))


def covariance(problem: Problem, x: npt.ArrayLike, noise: NoiseModel) -> Uncertainty:
    """Sandwich covariance of the least-squares estimate x of ``problem``."""
    r, J = problem.residuals_and_jacobian(x)
    w = problem._weights(len(r) // problem.kind.dim)  # noqa: SLF001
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
        problem.error_model,
        problem.measurements,
        "plate",
        problem.free,
        1.0,
        problem.p0,
        problem.observation,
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
