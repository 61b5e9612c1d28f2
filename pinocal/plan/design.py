"""The best a pool allows: the optimal approximate design of a weighted criterion.

An approximate (continuous) design puts weights ``w_k >= 0``, ``sum w_k = 1``, on the candidates;
its information per configuration is ``M(w) = sum_k w_k G_k^T G_k``. Any set S of N candidates
is one such design, ``w = 1/N`` on S, so

    trace W M(S)^-1 = trace W (N M(w_S))^-1 >= phi* / N,    phi* = min_w trace W M(w)^-1:

no plan of N configurations from the pool predicts a smaller value than ``phi* / N``. For the
``pose`` criterion (W of :func:`pinocal.plan.criteria.reference_weight`) that is a floor on the
predicted mean squared held-out error of any N-configuration plan.

The minimiser is found by the multiplicative algorithm (Silvey, Titterington & Torsney 1978;
Yu 2010), ``w_k <- w_k (d_k / phi)^(1/2)`` with ``d_k = trace G_k P W P G_k^T``, ``P = M(w)^-1``,
which decreases phi monotonically. phi is convex in w with gradient ``-d``, so for the optimum
``w*``, ``phi* >= phi - sum_k w*_k d_k + sum_k w_k d_k >= 2 phi - max_k d_k``: whatever the
iterations left, ``lower = 2 phi - max_k d_k`` is a certified floor, and w is optimal when
``max_k d_k = phi`` (the equivalence theorem of Kiefer-Wolfowitz and Fedorov).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Design:
    """An approximate design of a pool and what it certifies.

    Attributes:
        weights: Weight of each candidate, shape (C,), summing to 1.
        value: ``trace W M(w)^-1`` of these weights (per configuration; units of W).
        lower: A floor on the optimal value phi* (equivalence-theorem bound), <= value.
        iterations: Iterations run.
    """

    weights: np.ndarray
    value: float
    lower: float
    iterations: int

    def floor(self, n: int) -> float:
        """The smallest value any plan of n configurations can reach: ``lower / n``."""
        return self.lower / n


def optimal_design(
    G: np.ndarray, W: np.ndarray, max_iterations: int = 2000, tolerance: float = 1e-3
) -> Design:
    """The weights minimising ``trace W M(w)^-1`` over the blocks G (C, r, d) (module docstring).

    Args:
        G: Candidate blocks (scaled units).
        W: Weight (d, d), positive semi-definite.
        max_iterations: Iterations at most.
        tolerance: Stop when ``max_k d_k / phi - 1`` is below it.
    """
    A = np.einsum("krd,kre->kde", G, G)
    w = np.full(len(G), 1.0 / len(G))
    phi, lower, iteration = np.inf, 0.0, 0
    for iteration in range(1, max_iterations + 1):  # noqa: B007 - reported
        P = np.linalg.inv(np.einsum("k,kde->de", w, A))
        phi = float(np.sum(W * P))
        d = np.einsum("kde,ed->k", A, P @ W @ P)
        gap = float(d.max()) - phi
        lower = max(lower, phi - gap)
        if gap <= tolerance * phi:
            break
        w = w * np.sqrt(np.maximum(d, 0.0) / phi)
        w /= w.sum()
    return Design(w, phi, lower, iteration)
