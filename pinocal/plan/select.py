"""Choosing N configurations from a pool: a greedy start, then exchanges.

The greedy start adds, one at a time, the candidate that most increases ``log det F`` (D is well
defined while the information is still singular, thanks to a tiny ridge ``eps I``). The exchange
is the modified Fedorov exchange (Cook & Nachtsheim 1980), the sequential form of DETMAX's
excursions: each chosen configuration in turn (in a seeded random order) is replaced by the
candidate that gives the best criterion, if that is better; passes repeat until one changes
nothing. D, A and pose scores of every candidate come from rank-r updates of the inverse
information (:mod:`pinocal.plan.updates`); for ``E``, whose value does not update cheaply, each
exchange looks at the ``shortlist`` candidates with the largest D gain only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pinocal.exceptions import InvalidInput
from pinocal.plan.criteria import (
    WEIGHTED,
    check_criterion,
    logdet_gain,
    score,
    scores_with,
    weight,
)
from pinocal.plan.updates import Forms

RIDGE = 1e-8  # eps of the ridge eps I, in the scaled units (unit information per configuration)
IMPROVEMENT = 1e-9  # relative gain below which an exchange is not worth making
CONTENDERS = 1000  # candidates an exchange pass considers (those best to add to the design)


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


def _nuisance_gains(M: np.ndarray, G_x: np.ndarray, n_params: int) -> np.ndarray:
    """log det of the nuisance block's gain, which D subtracts (log det F = log det M - that).

    G_x: the nuisance columns of the blocks, (C, r, d - n_params), contiguous.
    """
    if M.shape[0] == n_params:
        return np.zeros(len(G_x))
    x = slice(n_params, None)
    return logdet_gain(M[x, x], G_x)


def greedy(G: np.ndarray, n_params: int, n: int, M0: np.ndarray | None = None) -> np.ndarray:
    """n pool positions chosen one by one for the largest D gain (module docstring)."""
    M = _ridge(G.shape[2], M0)
    forms = Forms.of(G, M)
    G_x = np.ascontiguousarray(G[:, :, n_params:])
    free = np.ones(len(G), dtype=bool)
    chosen: list[int] = []
    for _ in range(n):
        gains = forms.log_det_gains() - _nuisance_gains(M, G_x, n_params)
        k = int(np.argmax(np.where(free, gains, -np.inf)))
        chosen.append(k)
        free[k] = False
        M = M + G[k].T @ G[k]
        forms = forms.updated(k)
    return np.array(chosen, dtype=int)


def _scores(
    criterion: str,
    forms: Forms,
    M: np.ndarray,
    G: np.ndarray,
    n_params: int,
    allowed: np.ndarray,
    shortlist: int,
    G_x: np.ndarray | None = None,
) -> np.ndarray:
    """Score of M + G_k^T G_k for every allowed candidate k, -inf for the others.

    For E only the ``shortlist`` allowed candidates of largest D gain are scored.
    """
    if criterion == "D":
        G_x = np.ascontiguousarray(G[:, :, n_params:]) if G_x is None else G_x
        gains = forms.log_det_gains() - _nuisance_gains(M, G_x, n_params)
        scores = score("D", M, n_params) + gains
    elif criterion in WEIGHTED:
        scores = -forms.weighted_traces()
    else:
        gains = np.where(allowed, forms.log_det_gains(), -np.inf)
        best = np.argsort(-gains, kind="stable")[: min(shortlist, int(allowed.sum()))]
        scores = np.full(len(G), -np.inf)
        scores[best] = scores_with("E", M, G[best], n_params)
    return np.where(allowed, scores, -np.inf)


def exchange(
    G: np.ndarray,
    n_params: int,
    start: np.ndarray,
    criterion: str,
    rng: np.random.Generator,
    M0: np.ndarray | None = None,
    max_passes: int = 10,
    shortlist: int = 128,
    W: np.ndarray | None = None,
    contenders: int = CONTENDERS,
) -> Selection:
    """Improve the design ``start`` by single exchanges (module docstring).

    The removal of a chosen block and the scores of every replacement come from one rank-r
    downdate of :class:`pinocal.plan.updates.Forms`; an accepted exchange is one more update.
    Each pass ends by recomputing everything from scratch (no drift from the updates). A pass
    considers as replacements only the ``contenders`` candidates that would most improve the
    current design if added to it (the cost of an update is proportional to the candidates kept).
    """
    index = np.array(start, dtype=int)
    base = _ridge(G.shape[2], M0)
    W = weight(criterion, G.shape[2], n_params, W)
    M = base + np.einsum("krd,kre->de", G[index], G[index])
    current = score(criterion, M, n_params, W)
    first, exchanges, passes = current, 0, 0
    for passes in range(1, max_passes + 1):  # noqa: B007 - reported
        kept = _contenders(criterion, G, M, n_params, W, index, contenders)
        local = np.searchsorted(kept, index)
        local, made = _pass(G[kept], n_params, local, criterion, rng, M, current, shortlist, W)
        index = kept[local]
        exchanges += made
        M = base + np.einsum("krd,kre->de", G[index], G[index])
        current = score(criterion, M, n_params, W)
        if not made:
            break
    return Selection(index, criterion, current, first, exchanges, passes)


def _contenders(
    criterion: str,
    G: np.ndarray,
    M: np.ndarray,
    n_params: int,
    W: np.ndarray | None,
    index: np.ndarray,
    size: int,
) -> np.ndarray:
    """Sorted pool positions: the chosen ones and the ``size`` best others to add to M."""
    if len(G) <= size + len(index):
        return np.arange(len(G))
    forms = Forms.of(G, M, W)
    if criterion in WEIGHTED:
        gains = -forms.weighted_traces()
    else:
        G_x = np.ascontiguousarray(G[:, :, n_params:])
        gains = forms.log_det_gains() - _nuisance_gains(M, G_x, n_params)
    gains[index] = -np.inf
    best = np.argsort(-gains, kind="stable")[:size]
    return np.union1d(best, index)


def _pass(
    G: np.ndarray,
    n_params: int,
    index: np.ndarray,
    criterion: str,
    rng: np.random.Generator,
    M: np.ndarray,
    current: float,
    shortlist: int,
    W: np.ndarray | None,
) -> tuple[np.ndarray, int]:
    """One exchange pass over the blocks G: the new design (positions in G) and its exchanges."""
    index = index.copy()
    forms = Forms.of(G, M, W)
    G_x = np.ascontiguousarray(G[:, :, n_params:])
    # A weighted criterion is in the units of W ([m^2] for pose): a relative threshold.
    floor = 0.0 if criterion in WEIGHTED else 1.0
    made = 0
    for i in rng.permutation(len(index)):
        k = index[i]
        M_minus = M - G[k].T @ G[k]
        minus = forms.updated(k, -1.0)
        allowed = np.ones(len(G), dtype=bool)
        allowed[index] = False
        allowed[k] = True
        scores = _scores(criterion, minus, M_minus, G, n_params, allowed, shortlist, G_x)
        j = int(np.argmax(scores))
        best = float(scores[j])
        if j != k and best > current + IMPROVEMENT * max(abs(current), floor):
            index[i], current = j, best
            made += 1
            M = M_minus + G[j].T @ G[j]
            forms = minus.updated(j)
    return index, made


def select(
    G: np.ndarray,
    n_params: int,
    n: int,
    criterion: str,
    rng: np.random.Generator,
    M0: np.ndarray | None = None,
    max_passes: int = 10,
    W: np.ndarray | None = None,
) -> Selection:
    """n configurations of the pool of blocks G (C, r, d): greedy D start, then exchanges.

    Args:
        G: Information blocks of the candidates (:class:`pinocal.plan.information.Blocks`).
        n_params: Identified parameters (the first columns of G).
        n: Configurations to choose.
        criterion: ``D``, ``E``, ``A`` or ``pose``.
        rng: Random generator (the order of the exchanges).
        M0: Information already available (existing data), (d, d), scaled units.
        max_passes: Exchange passes at most.
        W: The pose criterion's weight (d, d) (:func:`pinocal.plan.criteria.reference_weight`).

    Raises:
        InvalidInput: n is not between 1 and the pool size, or ``pose`` without a W.
    """
    check_criterion(criterion)
    if not 1 <= n <= len(G):
        raise InvalidInput(f"cannot choose {n} configurations from a pool of {len(G)}")
    weight(criterion, G.shape[2], n_params, W)  # validate before the work
    start = greedy(G, n_params, n, M0)
    return exchange(G, n_params, start, criterion, rng, M0, max_passes, W=W)
