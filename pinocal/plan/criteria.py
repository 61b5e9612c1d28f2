"""Observability criteria of the identified parameters' information matrix.

With ``F`` the information of the identified parameters, nuisance projected out
(:mod:`pinocal.plan.information`; scaled units, so all three are comparable across plans of one
problem):

- ``D``: ``log det F`` (the volume of the confidence ellipsoid; invariant to the column scaling);
- ``E``: ``lambda_min(F)``, the square of the smallest singular value of the whitened Jacobian
  (the O1 index of Sun & Hollerbach);
- ``A``: ``trace F^-1``, the sum of the parameters' variances (smaller is better).

:func:`score` turns each into a number to maximise. The update formulas of :func:`scores_with`
give the score of ``M + G_k^T G_k`` for every candidate k at once (Woodbury):

    det(M + G^T G) = det M det(I + G M^-1 G^T),
    (M + G^T G)^-1 = M^-1 - U^T (I + H)^-1 U,   U = G M^-1,  H = U G^T.
"""

from __future__ import annotations

import numpy as np

from pinocal.exceptions import InvalidName

CRITERIA = ("D", "E", "A")


def check_criterion(name: str) -> str:
    """Return ``name`` if it is one of :data:`CRITERIA`."""
    if name not in CRITERIA:
        raise InvalidName("criterion", name, CRITERIA)
    return name


def schur(M: np.ndarray, n_params: int) -> np.ndarray:
    """F: the parameter information with the nuisance (the last columns) projected out."""
    p, x = slice(0, n_params), slice(n_params, None)
    if M.shape[0] == n_params:
        return M[p, p]
    return M[p, p] - M[p, x] @ np.linalg.solve(M[x, x], M[x, p])


def value(criterion: str, F: np.ndarray) -> float:
    """The criterion's own value of F: log det, lambda_min, or trace of the inverse."""
    check_criterion(criterion)
    if criterion == "D":
        sign, logdet = np.linalg.slogdet(F)
        return float(logdet) if sign > 0 else -np.inf
    eigenvalues = np.linalg.eigvalsh(F)
    if criterion == "E":
        return float(eigenvalues[0])
    return float(np.sum(1.0 / eigenvalues)) if eigenvalues[0] > 0 else np.inf


def score(criterion: str, M: np.ndarray, n_params: int) -> float:
    """A number to maximise: log det F, lambda_min F, or -trace F^-1."""
    v = value(criterion, schur(M, n_params))
    return -v if criterion == "A" else v


def o1(F: np.ndarray) -> float:
    """The smallest singular value of the whitened, scaled Jacobian: sqrt(lambda_min F)."""
    return float(np.sqrt(max(np.linalg.eigvalsh(F)[0], 0.0)))


def logdet_gain(M: np.ndarray, G: np.ndarray) -> np.ndarray:
    """log det(M + G_k^T G_k) - log det M for each block G_k of G (C, r, d)."""
    U = G @ np.linalg.inv(M)
    return _logdet(np.eye(G.shape[1]) + U @ G.transpose(0, 2, 1))


def _logdet(K: np.ndarray) -> np.ndarray:
    """log det of a stack of symmetric positive definite matrices (C, r, r)."""
    L = np.linalg.cholesky(K)
    return 2.0 * np.sum(np.log(np.diagonal(L, axis1=1, axis2=2)), axis=1)


def scores_with(
    criterion: str, M: np.ndarray, G: np.ndarray, n_params: int, current: float | None = None
) -> np.ndarray:
    """Score of ``M + G_k^T G_k`` for every candidate block G_k of G (C, r, d), shape (C,).

    Args:
        criterion: ``D``, ``E`` or ``A``.
        M: Current information (d, d), positive definite.
        G: Candidate blocks.
        n_params: Identified parameters (the first columns).
        current: ``score(criterion, M, n_params)`` if known (D only needs it as an offset).
    """
    check_criterion(criterion)
    if criterion == "D":
        base = score("D", M, n_params) if current is None else current
        gain = logdet_gain(M, G)
        if M.shape[0] > n_params:
            x = slice(n_params, None)
            gain = gain - logdet_gain(M[x, x], G[:, :, x])
        return base + gain
    P = np.linalg.inv(M)
    U = G @ P  # (C, r, d)
    K_inv = np.linalg.inv(np.eye(G.shape[1]) + U @ G.transpose(0, 2, 1))
    V = U[:, :, :n_params]
    if criterion == "A":
        reduction = np.sum(K_inv * (V @ V.transpose(0, 2, 1)), axis=(1, 2))
        return -(np.trace(P[:n_params, :n_params]) - reduction)
    inverse = P[:n_params, :n_params] - V.transpose(0, 2, 1) @ K_inv @ V
    return 1.0 / np.linalg.eigvalsh(inverse)[:, -1]
