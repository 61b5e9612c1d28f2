"""The ladder's rule (:mod:`pinocal.workflows.crossval`): the one-standard-error rule on paired
differences for the geometric rows, a stricter paired margin for joint compliance, and the
words that say why a row was picked.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from pinocal.fit.scores import paired

if TYPE_CHECKING:
    from pinocal.workflows.ladder import Candidate, Row

#: Paired standard errors within which a simpler geometric candidate ties with the lowest
#: (the one-standard-error rule; :mod:`pinocal.workflows.crossval`).
ONE_SE = 1.0
#: Paired standard errors by which the compliance rung must beat the geometric pick.
COMPLIANCE_Z = 2.0
#: The rule, in words (calibration.json's ``model_selection.rule``).
RULE = (
    f"one-standard-error rule on paired differences: the simplest geometric model (fewest "
    f"parameters estimated; of as many, the lowest score) within {ONE_SE:g} paired SE of the "
    f"lowest score; compliance only where it beats that pick by more than {COMPLIANCE_Z:g} "
    f"paired SE"
)
#: Kept for callers of the former fixed tie margin (no longer used by :func:`pick`).
TIE_TOLERANCE = 0.02


def compliance_rungs(geometric: Candidate, candidates: Sequence[Candidate] = ()) -> list[Candidate]:
    """The candidates with compliance: the geometric pick with it, and the largest geometric
    level without a prior or a subset of directions (if another) with it: one or two more fits,
    not one per geometric rung. The second because the geometric pick was chosen with the
    deflection unmodelled: a deflection a smaller level cannot absorb makes the larger levels'
    scores look no better, and the pick then lacks the directions the compliant fit needs (a
    UR5 of 20 poses at 0.1 mm: D-H directions + compliance 0.19 mm held out, generic +
    compliance 0.10 mm, the noise)."""
    rungs = [dataclasses.replace(geometric, compliance=True)]
    full = [c for c in candidates if c.prior is None and c.directions is None and not c.compliance]
    if full and full[-1] != geometric:
        rungs.append(dataclasses.replace(full[-1], compliance=True))
    return rungs


def pick(
    rows: Sequence[Row], tolerance: float = TIE_TOLERANCE, unit: str = "mm"
) -> tuple[int, str]:
    """The row the rule (:mod:`pinocal.workflows.crossval`) picks, and why (scores in ``unit``).

    Among the geometric rows whose paired difference to the lowest is within :data:`ONE_SE` of
    its standard error, the one with the fewest parameters estimated (of as many, the lowest
    score: :func:`_one_se`); then the best compliance row, only where it
    beats that pick by more than :data:`COMPLIANCE_Z` paired standard errors. Rows without
    per-entry scores are compared by their scores alone (within ``tolerance`` of the lowest).
    """
    geometric = [i for i, r in enumerate(rows) if not r.candidate.compliance]
    compliant = [i for i, r in enumerate(rows) if r.candidate.compliance]
    chosen = _one_se(rows, geometric or compliant, tolerance)
    reason = _geometric_words(rows, geometric or compliant, chosen, unit)
    if geometric and compliant:
        top = _one_se(rows, compliant, tolerance)  # the smaller compliant rung unless beaten
        d, se = _difference(rows[chosen], rows[top], tolerance)
        taken = d < -COMPLIANCE_Z * se if se == se else d < 0  # se NaN: no scores kept
        reason += _compliance_words(rows[chosen], rows[top], d, se, taken, unit)
        if taken:
            chosen = top
    return chosen, reason


def _difference(a: Row, b: Row, tolerance: float) -> tuple[float, float]:
    """``score(b) − score(a)`` and its paired standard error; without per-entry scores, the
    plain difference with ``tolerance`` of a's score as its standard error."""
    if a.scores is not None and b.scores is not None:
        return paired(a.scores, b.scores)
    return b.score_mm - a.score_mm, tolerance * a.score_mm


def _one_se(rows: Sequence[Row], index: Sequence[int], tolerance: float) -> int:
    """The simplest of ``index`` within :data:`ONE_SE` paired standard error of the lowest.

    Simplest is fewest parameters estimated (:func:`_complexity`), as ESL's rule orders the
    candidates by their complexity; among the equally simple, the lowest score (the rule's
    guard against the flexible candidate's optimism has nothing to guard there: ``dh`` and the
    generic level's data-chosen subset of as many parameters are two models of the same size,
    and the earlier rung won the tie however much worse it predicted; so101)."""
    best = min(index, key=lambda i: (rows[i].score_mm, i))
    within = [i for i in index if i == best or _ties(rows[best], rows[i], tolerance)]
    return min(within, key=lambda i: (*_complexity(rows, i), rows[i].score_mm, i))


def _ties(best: Row, row: Row, tolerance: float) -> bool:
    """Whether ``row`` is within :data:`ONE_SE` paired standard error of ``best``."""
    d, se = _difference(best, row, tolerance)
    return d <= ONE_SE * se


def _complexity(rows: Sequence[Row], i: int) -> tuple[int, int, float]:
    """How complex candidate ``i`` is: parameters estimated; of as many, one under a prior is
    the simpler (shrunk toward nominal: fewer effective parameters), and the tighter prior the
    simpler still. The prior rungs of a level count as its largest (a looser prior may estimate
    one parameter fewer, the cap under it dropping one, and is not the simpler for that)."""
    row = rows[i]
    prior = row.candidate.prior
    if prior is None:
        return row.n_estimated, 1, 0.0
    level = row.candidate.level, row.candidate.directions, row.candidate.compliance
    n = max(
        r.n_estimated
        for r in rows
        if r.candidate.prior is not None
        and (r.candidate.level, r.candidate.directions, r.candidate.compliance) == level
    )
    return n, 0, 0.0 if prior.sigma_length is None else prior.sigma_length


def _quoted(row: Row, unit: str) -> str:
    """``0.8123 ± 0.0412 mm``."""
    se = f" ± {row.score_se_mm:.4f}" if np.isfinite(row.score_se_mm) else ""
    return f"{row.score_mm:.4f}{se} {unit}"


def _geometric_words(rows: Sequence[Row], index: Sequence[int], chosen: int, unit: str) -> str:
    """Why the geometric pick won: its score, the lowest's, and the margins of the smaller."""
    row = rows[chosen]
    best = min(index, key=lambda i: (rows[i].score_mm, i))
    reason = (
        f"{row.candidate.label}: held-out score {_quoted(row, unit)} "
        f"({row.n_estimated} parameters estimated)"
    )
    if chosen == best:
        reason += ", the lowest"
    else:
        d, se = _difference(rows[best], row, TIE_TOLERANCE)
        reason += (
            f", within {ONE_SE:g} paired SE of the lowest ({rows[best].candidate.label}, "
            f"{_quoted(rows[best], unit)}; difference {d:+.4f} ± {se:.4f} {unit}): the larger "
            "model does not predict new data better by more than the scores' noise"
        )
    worse = []
    for i in sorted(index, key=lambda i: (*_complexity(rows, i), i)):
        if _complexity(rows, i) >= _complexity(rows, chosen):
            break
        d, se = _difference(rows[best], rows[i], TIE_TOLERANCE)
        worse.append(f"{rows[i].candidate.label} {d:+.4f} ± {se:.4f} {unit}")
    if worse:
        reason += (
            "; smaller models predict worse than the lowest by more than "
            f"{ONE_SE:g} paired SE (" + ", ".join(worse) + ")"
        )
    return reason


def _compliance_words(
    geometric: Row, compliant: Row, d: float, se: float, taken: bool, unit: str
) -> str:
    """Why joint compliance was or was not taken: its paired margin over the geometric pick."""
    margin = f"{compliant.candidate.label} {_quoted(compliant, unit)}, {d:+.4f} ± {se:.4f} {unit}"
    if taken:
        return (
            f". Joint compliance under gravity: taken, it beats the geometric pick by more than "
            f"{COMPLIANCE_Z:g} paired SE ({margin})"
        )
    return (
        f". Joint compliance under gravity: not taken, it does not beat the geometric pick "
        f"({geometric.candidate.label}) by more than {COMPLIANCE_Z:g} paired SE ({margin})"
    )
