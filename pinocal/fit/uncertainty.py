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
from pinocal.observations.base import NoiseBlocks
from pinocal.observations.noise import NoiseModel


@dataclass(frozen=True)
class Uncertainty:
    """Covariance of the unknowns x of a problem.

    Attributes:
        names: Names of the unknowns.
        covariance: Shape (size, size), [m, rad]^2, for the stated noise model.
        residual_scale: sqrt(cost / expected cost): about 1 if the noise model is right.
        scaled_by: Factor the covariance's standard errors were multiplied by (1: the noise
            model's; residual_scale after :meth:`scaled`).
    """

    names: tuple[str, ...]
    covariance: np.ndarray
    residual_scale: float

    scaled_by: float = 1.0

    def scaled(self) -> Uncertainty:
        """The covariance times residual_scale^2: the noise taken to be what the fit left."""
        factor = self.residual_scale if np.isfinite(self.residual_scale) else 1.0
        return Uncertainty(self.names, self.covariance * factor**2, self.residual_scale, factor)

    @property
    def standard_errors(self) -> np.ndarray:
        """sqrt(diag(covariance)), shape (size,) [m, rad]."""
        return np.sqrt(np.clip(np.diag(self.covariance), 0, None))


def noise_jacobian(problem: Problem, x: npt.ArrayLike) -> np.ndarray:
    """d(unweighted errors) / d(measurement noise), shape (n_errors * dim, n_noise).

    The noise is the sensor's own (x, y, z, roll, pitch, yaw) of each pose, or (x, y, z) of each
    marker position, in its own frame (see :meth:`ObservationKind.noise_jacobian`).
    """
    poses = problem.poses(x)
    return problem.kind.noise_jacobian(poses, problem.nuisance(x))


def noise_blocks(problem: Problem, x: npt.ArrayLike) -> NoiseBlocks:
    """:func:`noise_jacobian` in block-sparse form (O(N) storage; read-only, the last few kept:
    :meth:`Problem.noise_blocks`)."""
    return problem.noise_blocks(x)


def noise_covariance(problem: Problem, noise: NoiseModel) -> np.ndarray:
    """Covariance of the averaged measurement noise, shape (n_noise, n_noise) (dense; tests)."""
    return np.diag(problem.kind.noise_variances(noise.sigma_position, noise.sigma_angle))


def whitened_noise_blocks(
    problem: Problem, x: npt.ArrayLike, noise: NoiseModel, blocks: NoiseBlocks | None = None
) -> NoiseBlocks:
    """Blocks of ``W D Sigma_n^(1/2)``: the weighted errors' response to unit noise.

    ``S = W D Sigma_n D^T W`` is then ``B B^T`` with B these blocks, never formed densely.
    ``blocks``: :func:`noise_blocks` of the problem at x, if already computed (for two noises).
    """
    blocks = noise_blocks(problem, x) if blocks is None else blocks
    n_rows, _, dim, g = blocks.blocks.shape
    sigma = np.sqrt(problem.kind.noise_variances(noise.sigma_position, noise.sigma_angle))
    sigma = sigma.reshape(blocks.n_groups, g)[blocks.columns]  # (n_rows, b, g)
    w = problem._weights(n_rows).reshape(n_rows, 1, dim, 1)  # noqa: SLF001
    return NoiseBlocks(blocks.blocks * w * sigma[:, :, None, :], blocks.columns, blocks.n_groups)


def row_covariances(
    problem: Problem, x: npt.ArrayLike, noise: NoiseModel, blocks: NoiseBlocks | None = None
) -> np.ndarray:
    """Covariance of each unweighted error row from the noise, shape (n_rows, dim, dim).

    Each row alone (the adjacent formulation's neighbouring rows are also correlated).
    ``blocks``: :func:`noise_blocks` of the problem at x, if already computed.
    """
    unweighted = problem.with_row_weights(None)
    B = whitened_noise_blocks(unweighted, x, noise, blocks).blocks
    w = unweighted._weights(len(B)).reshape(len(B), -1)  # noqa: SLF001
    S = np.einsum("rbig,rbjg->rij", B, B)
    return S / (w[:, :, None] * w[:, None, :])


def _noise_gradient(J: np.ndarray, B: NoiseBlocks) -> np.ndarray:
    """``J^T W D Sigma_n^(1/2)`` from the blocks, shape (size, n_groups * group)."""
    n_rows, b, dim, g = B.blocks.shape
    Jr = J[: n_rows * dim].reshape(n_rows, dim, -1)  # measurement rows (any prior rows follow)
    contributions = np.einsum("rds,rbdg->rbsg", Jr, B.blocks)
    if b == 1 and np.array_equal(B.columns[:, 0], np.arange(B.n_groups)):  # a group per row
        G = contributions[:, 0]
    else:
        G = np.zeros((B.n_groups, Jr.shape[2], g))
        np.add.at(G, B.columns, contributions)
    return G.transpose(1, 0, 2).reshape(Jr.shape[2], B.n_groups * g)


def covariance(problem: Problem, x: npt.ArrayLike, noise: NoiseModel) -> Uncertainty:
    """Sandwich covariance of the least-squares estimate x of ``problem``.

    O(N) in time and memory: with ``G = J^T W D Sigma_n^(1/2)`` (size x n_noise) from the
    noise Jacobian's blocks, ``C = H^-1 G G^T H^-1`` with ``H = J^T J``, and the expected cost
    ``tr(P S) = tr(S) - tr(H^-1 G G^T)``.
    """
    r, J = problem.residuals_and_jacobian(x)
    B = whitened_noise_blocks(problem, x, noise)
    m = B.blocks.shape[0] * B.blocks.shape[2]
    G = _noise_gradient(J, B)
    H_inv = np.linalg.inv(J.T @ J)
    GGt = G @ G.T
    if problem.prior is not None:  # its rows' pseudo-noise scale^2: C is then the posterior
        GGt = GGt + problem.prior.scale**2 * J[m:].T @ J[m:]
    C = H_inv @ GGt @ H_inv
    expected = float(np.sum(B.blocks**2) - np.trace(H_inv @ GGt))
    cost = float(r[:m] @ r[:m])
    scale = float(np.sqrt(cost / expected)) if expected > 0 else float("nan")
    return Uncertainty(problem.names, C, scale)


def covariance_dense(problem: Problem, x: npt.ArrayLike, noise: NoiseModel) -> Uncertainty:
    """:func:`covariance` with the dense 6N x 6N matrices (the reference for tests; O(N^2))."""
    r, J = problem.residuals_and_jacobian(x)
    D = noise_jacobian(problem, x)
    m = len(D)  # measurement rows; any prior rows follow, with pseudo-noise scale^2
    D = D * problem._weights(m // problem.kind.dim)[:, None]  # noqa: SLF001
    S = np.zeros((len(r), len(r)))
    S[:m, :m] = D @ noise_covariance(problem, noise) @ D.T
    if problem.prior is not None:
        S[m:, m:] = problem.prior.scale**2 * np.eye(len(r) - m)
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
        engine=problem.engine,
    )
    _, J = e_problem.residuals_and_jacobian(x)
    B = whitened_noise_blocks(e_problem, x, noise)
    if B.blocks.shape[1] != 1 or len(np.unique(B.columns)) != len(B.columns):
        D = noise_jacobian(e_problem, x)  # not block diagonal: the dense bound
        S = D @ noise_covariance(e_problem, noise) @ D.T
        return np.linalg.inv(J.T @ np.linalg.solve(S, J))
    n_rows, _, dim, _ = B.blocks.shape
    S = np.einsum("rig,rjg->rij", B.blocks[:, 0], B.blocks[:, 0])  # block-diagonal S
    Jr = J[: n_rows * dim].reshape(n_rows, dim, -1)
    information = np.einsum("rds,rde->se", Jr, np.linalg.solve(S, Jr))
    return np.linalg.inv(information)


def predicted_pose_rms(
    problem: Problem, x: npt.ArrayLike, C: np.ndarray, qs: npt.ArrayLike
) -> tuple[float, float]:
    """Predicted RMS position [m] and orientation [rad] error at qs from the covariance C of x.

    This is the ``aligned`` view: only the identified parameters are in error.
    """
    n_free = len(problem.free)
    kin = Kinematics(problem.error_model, problem.engine)
    _, J = kin.poses_and_jacobians(problem.parameters(x), qs)
    J = J[:, :, list(problem.free)]
    Cp = C[:n_free, :n_free]
    # the diagonal of each J_k Cp J_k^T only (the traces need no more): O(N n^2) by matrix
    # products, not the (N, 6, 6) covariances by a three-operand einsum's loop (1.5 s at N = 9000)
    variances = np.sum((J @ Cp) * J, axis=2)  # (N, 6)
    position = float(np.sqrt(np.mean(np.sum(variances[:, :3], axis=1))))
    orientation = float(np.sqrt(np.mean(np.sum(variances[:, 3:], axis=1))))
    return position, orientation
