"""Leave-one-configuration-out errors without refitting (PRESS through the hat matrix).

For the linearised least-squares problem at the solution, residual ``r`` and Jacobian ``J`` (all
unknowns: parameters and the nuisance frames; any prior rows included), the hat matrix is
``H = J (JᵀJ)⁻¹ Jᵀ = Q Qᵀ`` with ``J = Q R``. The residual the fit of the other configurations
leaves on the rows ``i`` of one configuration is

    r_(i) = (I - H_ii)⁻¹ r_i,

exact at the linearisation point (Allen 1974; IDENTIFICATION.md): one factorisation for all N
folds, and the fixed frames of a held-out configuration are those fitted without it. Summed over
the configurations it is the PRESS statistic, far less noisy on a few dozen postures than a
random K-fold split.
"""

from __future__ import annotations

import numpy as np

from pinocal.fit.problem import Problem


def loo_errors(problem: Problem, x: np.ndarray) -> np.ndarray:
    """Each error row's residual when its configuration is left out, unweighted, shape
    (n_rows, dim) [m, rad] (px for pixels).

    A configuration whose rows are all absorbed by the fit (``H_ii`` = I, e.g. the only one that
    sees a parameter) predicts nothing: its rows are NaN.
    """
    r, J = problem.residuals_and_jacobian(x)
    configurations = problem.kind.row_configurations()
    w = problem._weights(len(configurations))  # noqa: SLF001 (component weights)
    with np.errstate(divide="ignore", invalid="ignore"):
        return loo_errors_of(problem, r, J) / w.reshape(-1, problem.kind.dim)


def loo_errors_of(problem: Problem, r: np.ndarray, J: np.ndarray) -> np.ndarray:
    """The left-out residuals (weighted, as ``r``) of the linear fit of ``r`` by the columns
    ``J`` (any prior rows after the problem's error rows), shape (n_rows, dim); NaN rows for
    a configuration that predicts nothing. Configurations of equal blocks in order are solved
    in one batch."""
    dim = problem.kind.dim
    configurations = np.asarray(problem.kind.row_configurations())
    m = len(configurations) * dim
    Q, _ = np.linalg.qr(J)
    rows_of = np.repeat(configurations, dim)
    out = np.full(m, np.nan)
    blocks, counts = np.unique(rows_of, return_counts=True)
    if np.all(counts == counts[0]) and np.all(np.diff(rows_of) >= 0):
        size = int(counts[0])
        Qb = Q[:m].reshape(len(blocks), size, -1)
        A = np.eye(size) - np.einsum("bik,bjk->bij", Qb, Qb)
        try:
            solved = np.linalg.solve(A, r[:m].reshape(len(blocks), size, 1))
            return solved.reshape(-1, dim)
        except np.linalg.LinAlgError:  # a configuration predicts nothing: one by one
            pass
    for k in blocks:
        index = np.flatnonzero(rows_of == k)
        Qi = Q[index]
        A = np.eye(len(index)) - Qi @ Qi.T
        try:
            out[index] = np.linalg.solve(A, r[index])
        except np.linalg.LinAlgError:
            continue
    return out.reshape(-1, dim)
