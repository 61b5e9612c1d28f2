"""Residuals of hand-eye calibration and their Jacobians.

Three formulations, each giving 6-D errors (position dp [m], orientation delta [rad]):

- ``adjacent`` (the paper): for k = 1..N-1, model ``dT_k = oMt_k^-1 oMt_{k+1}``, measured
  ``dT_k^meas = tMc_k tMc_{k+1}^-1``, error ``log6(dT_k^-1 dT_k^meas)``. The plate pose cancels.
- ``all-pairs``: the same for every pair k < l.
- ``plate``: absolute errors ``log6(tMc_k^-1 oMt_k^-1 oMc)`` with the plate pose oMc estimated as 6
  nuisance parameters, ``oMc = oMc0 exp6(xi)``.

Writing ``E = M^-1 dT`` (M the measurement), the relative error is ``-log6(E)`` and a change
``oMt_k <- oMt_k exp6(J_k dp)`` gives ``d error = -Jlog6(E) (J_l - Ad(dT^-1) J_k) dp``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from pinocal.observations.measurements import Measurements

FORMULATIONS = ("adjacent", "all-pairs", "plate")


def pairs(n: int, formulation: str) -> list[tuple[int, int]]:
    """Index pairs (k, l) compared by a relative formulation over n configurations."""
    if formulation == "adjacent":
        return [(k, k + 1) for k in range(n - 1)]
    return [(k, l) for k in range(n) for l in range(k + 1, n)]


def relative_measurements(
    measurements: Measurements, index: list[tuple[int, int]]
) -> list[pin.SE3]:
    """Measured relative camera motions tMc_k tMc_l^-1 for each pair."""
    return [measurements.pose(k) * measurements.pose(l).inverse() for k, l in index]


def relative_residuals(
    poses: list[pin.SE3], measured: list[pin.SE3], index: list[tuple[int, int]]
) -> np.ndarray:
    """Errors log6(dT^-1 dT^meas) of each pair, shape (len(index), 6)."""
    return np.array(
        [
            pin.log6(poses[k].actInv(poses[l]).actInv(M)).vector
            for (k, l), M in zip(index, measured, strict=True)
        ]
    )


def relative_jacobian(
    poses: list[pin.SE3],
    jacobians: np.ndarray,
    measured: list[pin.SE3],
    index: list[tuple[int, int]],
) -> np.ndarray:
    """d residual / dp of each pair, shape (len(index), 6, n)."""
    out = np.empty((len(index), 6, jacobians.shape[2]))
    for i, ((k, l), M) in enumerate(zip(index, measured, strict=True)):
        dT = poses[k].actInv(poses[l])
        E = M.actInv(dT)
        out[i] = -pin.Jlog6(E) @ (jacobians[l] - dT.toActionMatrixInverse() @ jacobians[k])
    return out


def plate_residuals(poses: list[pin.SE3], measurements: Measurements, oMc: pin.SE3) -> np.ndarray:
    """Absolute errors log6(tMc^-1 oMt^-1 oMc), shape (N, 6)."""
    return np.array(
        [pin.log6(measurements.pose(k).actInv(T.actInv(oMc))).vector for k, T in enumerate(poses)]
    )


def plate_jacobian(
    poses: list[pin.SE3], jacobians: np.ndarray, measurements: Measurements, oMc: pin.SE3
) -> tuple[np.ndarray, np.ndarray]:
    """d residual / dp, shape (N, 6, n), and d residual / dxi of the plate, shape (N, 6, 6)."""
    dp = np.empty_like(jacobians)
    dxi = np.empty((len(poses), 6, 6))
    for k, T in enumerate(poses):
        tMc_model = T.actInv(oMc)
        Jlog = pin.Jlog6(measurements.pose(k).actInv(tMc_model))
        dp[k] = -Jlog @ tMc_model.toActionMatrixInverse() @ jacobians[k]
        dxi[k] = Jlog
    return dp, dxi


def initial_plate_pose(poses: list[pin.SE3], measurements: Measurements) -> pin.SE3:
    """The plate pose seen from the first configuration: oMt_0 tMc_0."""
    return poses[0] * measurements.pose(0)
