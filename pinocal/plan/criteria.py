"""Observability criteria of the identified parameters' information matrix.

With ``F`` the information of the identified parameters, nuisance projected out
(:mod:`pinocal.plan.information`; scaled units, so all three are comparable across plans of one
problem):

- ``D``: ``log det F`` (the volume of the confidence ellipsoid; invariant to the column scaling);
- ``E``: ``lambda_min(F)``, the square of the smallest singular value of the whitened Jacobian
  (the O1 index of Sun & Hollerbach);
- ``A``: ``trace F^-1``, the sum of the parameters' variances (smaller is better);
- ``pose`` (I- or V-optimality): ``trace W M^-1`` with ``W = mean_k E_k^T E_k`` over reference
  configurations k held apart from the selection (:func:`reference_weight`), ``E_k`` the
  derivatives of the predicted positions in the sensor's frame
  (:attr:`pinocal.plan.information.Blocks.E`): the expected mean squared held-out position error
  [m^2], the nuisance (fixed frame, markers) in error too, as the held-out error of a fit is
  judged (smaller is better). ``A`` is the same with ``W`` the identity on the parameters.

:func:`score` turns each into a number to maximise. The update formulas of :func:`scores_with`
give the score of ``M + G_k^T G_k`` for every candidate k at once (Woodbury):

    det(M + G^T G) = det M det(I + G M^-1 G^T),
    (M + G^T G)^-1 = M^-1 - U^T (I + H)^-1 U,   U = G M^-1,  H = U G^T.
"""

from __future__ import annotations

import numpy as np

from pinocal.exceptions import InvalidInput, InvalidName

CRITERIA = ("D", "E", "A", "pose")
WEIGHTED = ("A", "pose")  # criteria of the form trace W M^-1
#: What each criterion's value is, and its unit: D, E and A are numbers of the information of
#: the scaled (unitless) unknowns, so dimensionless (""); pose is a squared length.
MEANINGS: dict[str, tuple[str, str]] = {
    "D": ("log det of the parameter information, scaled unknowns", ""),
    "E": ("smallest eigenvalue of the parameter information, scaled unknowns", ""),
    "A": ("sum of the parameters' variances, scaled unknowns", ""),
    "pose": ("mean squared held-out position error", "m^2"),
}


def criterion_words(name: str) -> str:
    """The criterion, what it is and its unit: ``pose (mean squared held-out position error,
    mm^2)``, ``D (log det of ..., dimensionless)``."""
    meaning, unit = MEANINGS[check_criterion(name)]
    return f"{name} ({meaning}, {'mm^2' if unit == 'm^2' else 'dimensionless'})"


def criterion_value(name: str, value: float, root: bool = True) -> str:
    """A criterion's value with its unit: the pose criterion [m^2] in mm^2 (and, with ``root``,
    its square root, the RMS held-out position error), the others as plain numbers."""
    if MEANINGS[check_criterion(name)][1] != "m^2":
        return f"{value:.4g}"
    text = f"{value * 1e6:.4g} mm^2"
    return text + f" (RMS {1e3 * value**0.5:.3f} mm)" if root else text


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


def a_weight(d: int, n_params: int) -> np.ndarray:
    """W of the A criterion: trace W M^-1 = trace F^-1 (identity on the parameters)."""
    W = np.zeros((d, d))
    W[np.arange(n_params), np.arange(n_params)] = 1.0
    return W


def reference_weight(E_reference: np.ndarray) -> np.ndarray:
    """W of the pose criterion: the average ``E_k^T E_k`` of reference rows (K, r, d)."""
    return np.einsum("krd,kre->de", E_reference, E_reference) / len(E_reference)


def weight(criterion: str, d: int, n_params: int, W: np.ndarray | None) -> np.ndarray | None:
    """The W of a weighted criterion (``A``: its own; ``pose``: the one given), else None.

    Raises:
        InvalidInput: ``pose`` without W, or a W that is not (d, d).
    """
    if criterion == "A":
        return a_weight(d, n_params)
    if criterion != "pose":
        return None
    shape = () if W is None else np.shape(W)  # np.shape(None) == ()
    if W is None or shape != (d, d):
        raise InvalidInput(f"the pose criterion needs a ({d}, {d}) weight W, got {shape}")
    return np.asarray(W, dtype=float)


def value(criterion: str, M: np.ndarray, n_params: int, W: np.ndarray | None = None) -> float:
    """The criterion's own value of information M: log det F, lambda_min F, trace W M^-1."""
    check_criterion(criterion)
    if criterion in WEIGHTED:
        W = weight(criterion, M.shape[0], n_params, W)
        eigenvalues = np.linalg.eigvalsh(M)
        if eigenvalues[0] <= 0:
            return np.inf
        return float(np.sum(W * np.linalg.inv(M)))
    F = schur(M, n_params)
    if criterion == "D":
        sign, logdet = np.linalg.slogdet(F)
        return float(logdet) if sign > 0 else -np.inf
    return float(np.linalg.eigvalsh(F)[0])


def score(criterion: str, M: np.ndarray, n_params: int, W: np.ndarray | None = None) -> float:
    """A number to maximise: log det F, lambda_min F, or -trace W M^-1 (A, pose)."""
    v = value(criterion, M, n_params, W)
    return -v if criterion in WEIGHTED else v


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
    criterion: str,
    M: np.ndarray,
    G: np.ndarray,
    n_params: int,
    current: float | None = None,
    W: np.ndarray | None = None,
) -> np.ndarray:
    """Score of ``M + G_k^T G_k`` for every candidate block G_k of G (C, r, d), shape (C,).

    Args:
        criterion: ``D``, ``E``, ``A`` or ``pose``.
        M: Current information (d, d), positive definite.
        G: Candidate blocks.
        n_params: Identified parameters (the first columns).
        current: ``score(criterion, M, n_params)`` if known (D only needs it as an offset).
        W: The pose criterion's weight (d, d).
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
    if criterion in WEIGHTED:
        W = weight(criterion, M.shape[0], n_params, W)
        reduction = np.sum(K_inv * (U @ W @ U.transpose(0, 2, 1)), axis=(1, 2))
        return -(np.sum(W * P) - reduction)
    V = U[:, :, :n_params]
    inverse = P[:n_params, :n_params] - V.transpose(0, 2, 1) @ K_inv @ V
    return 1.0 / np.linalg.eigvalsh(inverse)[:, -1]
