"""Per-configuration information blocks of a calibration plan.

Planning uses the absolute (``plate``) formulation, in which each configuration's measurement
enters once, with the fixed frame (and markers) as nuisance unknowns. At zero residual (synthetic
measurements of the nominal model, :func:`exact_measurements`) configuration k contributes the
rows ``G_k = L_k^-1 [dE_k/dp, dE_k/dxi]`` of the whitened Jacobian, with ``L_k L_k^T`` the
covariance of its errors due to the sensor noise, in the sensor's own frame. The information of
a set S of configurations is ``M(S) = sum_{k in S} G_k^T G_k``; the information of the identified
parameters p, with the nuisance xi projected out, is its Schur complement

    F = M_pp - M_px M_xx^-1 M_xp,        F^-1 = (M^-1)_pp,

whose inverse is the Cramér-Rao bound of the parameters. Columns are scaled so that the average
configuration of the candidate pool gives unit information on each unknown: metres and radians
compare, as in :func:`pinocal.fit.identifiability.analyse`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pinocal.fit.problem import Problem
from pinocal.fit.uncertainty import noise_covariance, noise_jacobian
from pinocal.model.error_models.base import ErrorModel
from pinocal.model.kinematics import Kinematics
from pinocal.observations import Nuisance
from pinocal.observations.measurements import Measurements, PointMeasurements
from pinocal.simulation.camera import NoiseModel

CHUNK = 64  # configurations per problem when computing blocks (bounds the noise-Jacobian size)


def template_measurements(
    observation: str, nq: int, joint_names: Sequence[str], n_markers: int
) -> Measurements | PointMeasurements:
    """One dummy measurement of a kind, only to reach its :meth:`measure`."""
    q = np.zeros((1, nq))
    if observation == "point-in-tracker":
        zeros = np.zeros(n_markers, dtype=int)
        return PointMeasurements(
            q,
            zeros,
            np.arange(n_markers),
            np.zeros((n_markers, 3)),
            np.ones(n_markers, dtype=int),
            tuple(joint_names),
            tuple(range(n_markers)),
        )
    return Measurements(q, np.eye(4)[None], np.ones(1, dtype=int), tuple(joint_names))


def exact_measurements(
    error_model: ErrorModel,
    observation: str,
    qs: np.ndarray,
    nuisance: Nuisance,
    p: np.ndarray | None = None,
) -> Measurements | PointMeasurements:
    """Noise-free measurements of the model with errors p (default 0) at qs, every marker seen.

    Args:
        error_model: The arm's error model.
        observation: Observation kind.
        qs: Configurations, shape (N, nq).
        nuisance: The fixed frame (target or tracker pose oMt) and the markers (point kind).
        p: Parameter errors of the measured model [m, rad].
    """
    from pinocal.fit.problem import make_kind

    robot = error_model.robot
    p = error_model.zeros() if p is None else p
    template = template_measurements(
        observation, robot.model.nq, robot.joint_names, len(nuisance.points)
    )
    kind = make_kind(observation, template, "plate")
    poses = Kinematics(error_model).poses(p, qs)
    return kind.measure(np.asarray(qs, dtype=float), poses, nuisance)


@dataclass(frozen=True)
class Blocks:
    """Whitened, column-scaled Jacobian rows of each configuration (module docstring).

    Attributes:
        G: Shape (C, r, n_params + n_nuisance): r rows per configuration, columns the identified
            parameters then the nuisance unknowns, each divided by ``scale``.
        scale: Column scales [m or rad]: an unknown divided by its scale is unitless.
        free: Indices of the identified parameters in the error model.
        names: Names of the columns.
        n_params: Number of identified parameters (the first columns).
        E: Shape (C, r_p, n_params + n_nuisance): the prediction rows, the derivatives of the
            position of each error row in the sensor's frame (the camera's or the tracker's:
            what a held-out check measures), unwhitened [m per scaled unknown]. A first-order
            change ``dx`` of the unknowns (scaled) changes the predicted positions by ``E dx``,
            so with C the covariance of the estimated unknowns the mean squared held-out
            position error over configurations k is ``trace(W C)``, ``W = mean_k E_k^T E_k``.
    """

    G: np.ndarray
    scale: np.ndarray
    free: tuple[int, ...]
    names: tuple[str, ...]
    n_params: int
    E: np.ndarray

    def __len__(self) -> int:
        return len(self.G)

    def information(self, index: np.ndarray) -> np.ndarray:
        """M of the configurations ``index`` (repeats count twice), (d, d), scaled units."""
        G = self.G[np.asarray(index, dtype=int)]
        return np.einsum("krd,kre->de", G, G)


def _chunks(n: int, size: int = CHUNK) -> list[slice]:
    """Slices of ``range(n)`` of about ``size`` each, none shorter than 8 (kinds need several)."""
    starts = list(range(0, n, size))
    if len(starts) > 1 and n - starts[-1] < 8:
        starts.pop()
    ends = starts[1:] + [n]
    return [slice(a, b) for a, b in zip(starts, ends, strict=True)]


def raw_blocks(
    error_model: ErrorModel,
    observation: str,
    qs: np.ndarray,
    nuisance: Nuisance,
    noise: NoiseModel,
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """Rows of every unknown (all parameters, then nuisance) of each configuration.

    Returns:
        The whitened rows, shape (N, r, n + n_nuisance); the unwhitened position rows of the
        errors in the sensor's frame, shape (N, r_p, n + n_nuisance) [m per unknown]
        (:attr:`Blocks.E`); the names of the unknowns.

    Raises:
        InvalidInput: Fewer than 8 configurations (from the kind, if it cannot place its frame).
    """
    whitened: list[np.ndarray] = []
    position: list[np.ndarray] = []
    names: tuple[str, ...] = ()
    for part in _chunks(len(qs)):
        measurements = exact_measurements(error_model, observation, qs[part], nuisance)
        problem = Problem(error_model, measurements, "plate", None, 1.0, None, observation)
        x0 = problem.x0()
        _, J = problem.residuals_and_jacobian(x0)  # k_w = 1: unweighted errors
        n = len(measurements)
        rows = J.shape[0] // n
        dim = problem.kind.dim
        config = problem.kind.row_configurations()
        if not np.array_equal(np.repeat(np.arange(n), rows // dim), config):
            raise RuntimeError("planning needs the rows of each configuration together")
        S_blocks = _noise_blocks(noise_jacobian(problem, x0), noise_covariance(problem, noise), n)
        L = np.linalg.cholesky(S_blocks)
        J = J.reshape(n, rows, -1)
        whitened.append(np.linalg.solve(L, J))
        by_row = J.reshape(n, rows // dim, dim, -1)[:, :, :3]  # (x, y, z) of each error row
        position.append(by_row.reshape(n, -1, J.shape[2]))
        names = problem.names
    return np.concatenate(whitened), np.concatenate(position), names


def _noise_blocks(D: np.ndarray, Sigma: np.ndarray, n: int) -> np.ndarray:
    """Error covariance of each configuration, (n, r, r), from a block-diagonal noise Jacobian.

    In the plate formulation a configuration's errors depend on its own measurement's noise only,
    so the diagonal blocks suffice (the dense product would cost O((6 n)^3)).
    """
    rows, cols = D.shape[0] // n, D.shape[1] // n
    k = np.arange(n)
    Dk = D.reshape(n, rows, n, cols)[k, :, k, :]
    variances = np.diag(Sigma).reshape(n, cols)
    return np.einsum("kij,kj,klj->kil", Dk, variances, Dk)


def information_blocks(
    error_model: ErrorModel,
    observation: str,
    qs: np.ndarray,
    nuisance: Nuisance,
    noise: NoiseModel,
    free: Sequence[int],
    scale: np.ndarray | None = None,
) -> Blocks:
    """The blocks of configurations qs for the identified parameters ``free``.

    Args:
        error_model: The arm's error model.
        observation: Observation kind.
        qs: Configurations, shape (N, nq).
        nuisance: The fixed frame and markers.
        noise: The sensor's noise.
        free: Identified parameters (error-model indices).
        scale: Column scales to use (those of another set of blocks); None to compute them from
            these configurations.
    """
    G_all, E_all, names = raw_blocks(error_model, observation, qs, nuisance, noise)
    n = error_model.size
    columns = [*free, *range(n, G_all.shape[2])]
    G = G_all[:, :, columns]
    if scale is None:
        rms = np.sqrt(np.mean(np.sum(G**2, axis=1), axis=0))
        scale = 1.0 / np.where(rms > 0, rms, 1.0)
    return Blocks(
        G * scale,
        scale,
        tuple(int(i) for i in free),
        tuple(names[i] for i in columns),
        len(free),
        E_all[:, :, columns] * scale,
    )


def fixed_frame(oMt: pin.SE3, markers: np.ndarray | None = None) -> Nuisance:
    """The nuisance of a plan: the fixed frame oMt [m] and marker positions (K, 3) [m]."""
    points = np.zeros((0, 3)) if markers is None else np.asarray(markers, dtype=float)
    return Nuisance(oMt, points.reshape(-1, 3))
