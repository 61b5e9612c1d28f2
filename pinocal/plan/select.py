"""Choosing N configurations from a pool: a greedy start, then exchanges.

The greedy start adds, one at a time, the candidate that most increases ``log det F`` (D is well
defined while the information is still singular, thanks to a tiny ridge ``eps I``). The exchange
is the modified Fedorov exchange (Cook & Nachtsheim 1980), the sequential form of DETMAX's
excursions: each chosen configuration in turn (in a seeded random order) is replaced by the
candidate that gives the best criterion, if that is better; passes repeat until one changes
nothing. For ``E``, whose value does not update cheaply, each exchange looks at the
``shortlist`` candidates with the largest D gain only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pinocal.exceptions import InvalidInput
from pinocal.plan.criteria import check_criterion, logdet_gain, score, scores_with

RIDGE = 1e-8  # eps of the ridge eps I, in the scaled units (unit information per configuration)
IMPROVEMENT = 1e-9  # relative gain below which an exchange is not worth making


@dataclass(frozen=True)
class Selection:
    """The chosen configurations of a pool.

    Attributes:
        index: Positions in the pool, shape (N,), in the order chosen.
        criterion: The criterion maximised.
        score: Its final score (ridge included; see :func:`pinocal.plan.criteria.score`).
        greedy_score: The score after the greedy start.
        exchanges: Replacements made.
        passes: Exchange passes run.
    """

    index: np.ndarray
    criterion: str
    score: float
    greedy_score: float
    exchanges: int
    passes: int


def _ridge(d: int, M0: np.ndarray | None) -> np.ndarray:
    ridge = RIDGE * np.eye(d)
    return ridge if M0 is None else ridge + M0


def greedy(G: np.ndarray, n_params: int, n: int, M0: np.ndarray | None = None) -> np.ndarray:
    """n pool positions chosen one by one for the largest D gain (module docstring)."""
    M = _ridge(G.shape[2], M0)
    free = np.ones(len(G), dtype=bool)
    chosen: list[int] = []
    for _ in range(n):
        candidates = np.flatnonzero(free)
        gains = scores_with("D", M, G[candidates], n_params, current=0.0)
        k = int(candidates[np.argmax(gains)])
        chosen.append(k)
        free[k] = False
        M = M + G[k].T @ G[k]
    return np.array(chosen, dtype=int)


def _best_replacement(
    criterion: str,
    M_minus: np.ndarray,
    G: np.ndarray,
    n_params: int,
    candidates: np.ndarray,
    shortlist: int,
) -> tuple[int, float]:
    """The candidate (pool position) whose addition to M_minus scores best, and that score."""
    if criterion == "E" and len(candidates) > shortlist:
        gains = logdet_gain(M_minus, G[candidates])
        candidates = candidates[np.argsort(-gains, kind="stable")[:shortlist]]
    scores = scores_with(criterion, M_minus, G[candidates], n_params)
    best = int(np.argmax(scores))
    return int(candidates[best]), float(scores[best])


def exchange(
    G: np.ndarray,
    n_params: int,
    start: np.ndarray,
    criterion: str,
    rng: np.random.Generator,
    M0: np.ndarray | None = None,
    max_passes: int = 10,
    shortlist: int = 128,
) -> Selection:
    """Improve the design ``start`` by single exchanges (module docstring)."""
    index = np.array(start, dtype=int)
    base = _ridge(G.shape[2], M0)
    M = base + np.einsum("krd,kre->de", G[index], G[index])
    current = score(criterion, M, n_params)
    first, exchanges, passes = current, 0, 0
    for passes in range(1, max_passes + 1):  # noqa: B007 - reported
        changed = False
        for i in rng.permutation(len(index)):
            k = index[i]
            M_minus = M - G[k].T @ G[k]
            outside = np.ones(len(G), dtype=bool)
            outside[index] = False
            outside[k] = True
            j, best = _best_replacement(
                criterion, M_minus, G, n_params, np.flatnonzero(outside), shortlist
            )
            if j != k and best > current + IMPROVEMENT * max(abs(current), 1.0):
                index[i], current, changed = j, best, True
                exchanges += 1
                M = M_minus + G[j].T @ G[j]
        M = base + np.einsum("krd,kre->de", G[index], G[index])  # no drift from the updates
        current = score(criterion, M, n_params)
        if not changed:
            break
    return Selection(index, criterion, current, first, exchanges, passes)


def select(
    G: np.ndarray,
    n_params: int,
    n: int,
    criterion: str,
    rng: np.random.Generator,
    M0: np.ndarray | None = None,
    max_passes: int = 10,
) -> Selection:
    """n configurations of the pool of blocks G (C, r, d): greedy D start, then exchanges.

    Args:
        G: Information blocks of the candidates (:class:`pinocal.plan.information.Blocks`).
        n_params: Identified parameters (the first columns of G).
        n: Configurations to choose.
        criterion: ``D``, ``E`` or ``A``.
        rng: Random generator (the order of the exchanges).
        M0: Information already available (existing data), (d, d), scaled units.
        max_passes: Exchange passes at most.

    Raises:
        InvalidInput: n is not between 1 and the pool size.
    """
    check_criterion(criterion)
    if not 1 <= n <= len(G):
        raise InvalidInput(f"cannot choose {n} configurations from a pool of {len(G)}")
    start = greedy(G, n_params, n, M0)
    return exchange(G, n_params, start, criterion, rng, M0, max_passes)
