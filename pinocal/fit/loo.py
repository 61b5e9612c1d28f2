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
    dim = problem.kind.dim
    configurations = problem.kind.row_configurations()
    m = len(configurations) * dim
    Q, _ = np.linalg.qr(J)
    w = problem._weights(len(configurations))  # noqa: SLF001 (component weights)
    out = np.full(m, np.nan)
    if np.array_equal(configurations, np.arange(len(configurations))):  # one row each: batched
        Qs = Q[:m].reshape(len(configurations), dim, -1)
        A = np.eye(dim) - Qs @ np.swapaxes(Qs, 1, 2)
        solvable = np.abs(np.linalg.det(A)) > 0  # the loop's LinAlgError cases stay NaN
        out.reshape(-1, dim)[solvable] = np.linalg.solve(
            A[solvable], r[:m].reshape(-1, dim, 1)[solvable]
        )[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            return (out / w).reshape(-1, dim)
    rows_of = np.repeat(configurations, dim)
    for k in np.unique(configurations):
        index = np.flatnonzero(rows_of == k)
        Qi = Q[index]
        A = np.eye(len(index)) - Qi @ Qi.T
        try:
            out[index] = np.linalg.solve(A, r[index])
        except np.linalg.LinAlgError:
            continue
    with np.errstate(divide="ignore", invalid="ignore"):
        return (out / w).reshape(-1, dim)
