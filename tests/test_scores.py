"""Scores that know their noise (pinocal.fit.scores), and the rule that reads them (pick)."""

from __future__ import annotations

import numpy as np
import pytest

from pinocal.fit.scores import Scores, mean_and_se, paired, score_and_se
from pinocal.workflows.crossval import Candidate, Row, pick


def _scores(squared: np.ndarray) -> Scores:
    index = np.arange(len(squared))
    return Scores(np.asarray(squared, float), index, index)


def _row(label: str, squared: np.ndarray, compliance: bool = False, n: int | None = None) -> Row:
    """A row of ``n`` parameters estimated (by default as so101's levels: dh 20, generic 30)."""
    scores = _scores(squared)
    score, se = score_and_se(scores)
    n = {"dh": 20, "generic": 30}.get(label, 1) if n is None else n
    return Row(Candidate(label, compliance=compliance), n, score, None, score, {}, se, scores)


def test_standard_errors_of_one_entry_per_configuration_are_the_textbook_ones():
    rng = np.random.default_rng(0)
    x = rng.chisquare(3, 40)
    mean, se = mean_and_se(x, np.arange(40))
    assert mean == pytest.approx(x.mean()) and se == pytest.approx(x.std(ddof=1) / np.sqrt(40))
    # entries of one configuration count once: duplicating each entry changes nothing
    mean2, se2 = mean_and_se(np.repeat(x, 2), np.repeat(np.arange(40), 2))
    assert mean2 == pytest.approx(mean) and se2 == pytest.approx(se)


def test_paired_differences_are_far_less_noisy_than_either_score():
    rng = np.random.default_rng(1)
    hard = rng.chisquare(6, 30)  # which configurations are hard: common to both candidates
    a, b = _scores(hard), _scores(hard * 0.98 + rng.normal(0, 0.01, 30) ** 2)
    d, se = paired(a, b)
    assert d == pytest.approx(np.sqrt(b.squared.mean()) - np.sqrt(a.squared.mean()))
    assert se < 0.2 * score_and_se(a)[1]


def test_the_rule_takes_a_larger_model_only_beyond_its_noise():
    """A 2 % win within the paired noise goes to the smaller model; compliance needs 2 SE."""
    rng = np.random.default_rng(2)
    base = rng.chisquare(6, 30)
    noise = rng.normal(0, 1, 30)
    small = _row("dh", base)
    tied = _row("generic", np.abs(base * 0.98 + 2.0 * (noise - noise.mean())))
    d, se = paired(small.scores, tied.scores)
    assert -se < d < 0  # lower, but not by its paired SE (the precondition)
    assert pick([small, tied])[0] == 0
    clear = _row("generic", base * 0.5)
    assert pick([small, clear])[0] == 1
    d, se = paired(small.scores, _row("", base * 0.98 + 0.3 * noise).scores)
    weak = _row("dh", base * 0.98 + 0.3 * noise, compliance=True)
    chosen, reason = pick([small, weak])
    assert (chosen == 1) == (d < -2 * se) and "2 paired SE" in reason
    strong = _row("dh", base * 0.7, compliance=True)
    chosen, reason = pick([small, strong])
    assert chosen == 1 and "taken" in reason


def test_of_two_models_as_large_the_rule_takes_the_lower_score():
    """dh and the generic level's data-chosen subset of as many parameters (so101, 18 poses at
    1 mm): neither is the simpler, so the lower score wins however small the margin; the
    earlier rung took it before, 6.3 mm from the truth against 3.1 mm (seed 7)."""
    rng = np.random.default_rng(3)
    base = rng.chisquare(6, 18)
    dh = _row("dh", base, n=19)
    generic = _row("generic", np.abs(base * 0.99 + 1.0 * rng.normal(0, 1, 18)), n=19)
    d, se = paired(dh.scores, generic.scores)
    assert -se < d < 0  # lower, but within its paired SE (the precondition)
    chosen, reason = pick([dh, generic])
    assert chosen == 1 and reason.startswith("generic") and "the lowest" in reason
    larger = _row("generic", generic.scores.squared, n=25)  # the same score from more
    assert pick([dh, larger])[0] == 0  # within its paired SE: the simpler
