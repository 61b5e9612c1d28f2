"""Held-out scores that carry their own noise: a score's standard error, paired differences.

A selection score (:mod:`pinocal.workflows.crossval`) is the root of a mean of per-entry squared
errors ``e² = |dp|² + k_w |dθ|²`` over held-out entries (configurations, or marker / pixel
entries grouped by configuration). Its standard error is the clustered one of that mean (the
entries of one configuration are not independent: they share its joint readings), carried to the
root by the delta method: ``se(sqrt m) = se(m) / (2 sqrt m)``.

Two candidates are judged on the same entries (the same folds, the same left-out
configurations): the paired difference ``d = e²(B) − e²(A)`` per entry has a standard error far
smaller than either score's (IDENTIFICATION.md), and is the honest margin of one over the other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Scores:
    """One candidate's held-out squared errors, entry by entry.

    Attributes:
        squared: ``|dp|² + k_w |dθ|²`` of each entry [mm²] (px² for pixels), shape (n,).
        keys: An id of each entry, the same for the same entry under every candidate, shape (n,).
        groups: The configuration of each entry (entries of one are not independent), shape (n,).
    """

    squared: np.ndarray
    keys: np.ndarray
    groups: np.ndarray

    @property
    def n_configurations(self) -> int:
        """Configurations the score is over."""
        return int(np.unique(self.groups).size)


def mean_and_se(values: np.ndarray, groups: np.ndarray) -> tuple[float, float]:
    """The mean of ``values`` and its standard error, clustered by ``groups`` (a ratio
    estimator over the groups: their sums against their counts)."""
    if not values.size:
        return float("nan"), float("nan")
    _, index = np.unique(groups, return_inverse=True)
    sums = np.bincount(index, weights=values)
    counts = np.bincount(index).astype(float)
    mean = float(sums.sum() / counts.sum())
    g = sums.size
    if g < 2:
        return mean, float("nan")
    u = sums - mean * counts
    variance = g / (g - 1) * float(np.sum(u**2)) / counts.sum() ** 2
    return mean, float(np.sqrt(variance))


def score_and_se(scores: Scores) -> tuple[float, float]:
    """The score ``sqrt(mean e²)`` and its standard error (module docstring)."""
    m, se = mean_and_se(scores.squared, scores.groups)
    root = float(np.sqrt(m))
    return root, (se / (2.0 * root) if root > 0 else 0.0)


def paired(a: Scores, b: Scores) -> tuple[float, float]:
    """``score(b) − score(a)`` on the entries both predict, and its paired standard error
    (of ``mean e²(b) − mean e²(a)``, over ``sqrt m_a + sqrt m_b``, the delta method)."""
    common, ia, ib = np.intersect1d(a.keys, b.keys, assume_unique=True, return_indices=True)
    if not common.size:
        return float("nan"), float("nan")
    sa, sb = a.squared[ia], b.squared[ib]
    ma, mb = float(np.mean(sa)), float(np.mean(sb))
    d, se = mean_and_se(sb - sa, a.groups[ia])
    denominator = np.sqrt(ma) + np.sqrt(mb)
    if denominator <= 0:
        return 0.0, 0.0
    return float(d / denominator), float(se / denominator)  # sqrt(mb) - sqrt(ma), exactly
