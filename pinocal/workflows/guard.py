"""The implausible-estimate guard: estimates beyond their tolerances are dropped, and the fit made
again; the identifiable set after the noise analysis.
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from pinocal.fit.identifiability import (
    Identifiability,
)
from pinocal.fit.precision import Precision, Tolerance, implausible, limits
from pinocal.fit.problem import Problem
from pinocal.fit.uncertainty import Uncertainty

log = logging.getLogger(__name__)


#: Fits at most, each after the implausible estimates of the one before were dropped.
MAX_GUARD_ROUNDS = 3


def implausible_estimates(
    problem: Problem, x: np.ndarray, uncertainty: Uncertainty, tolerance: Tolerance
) -> dict[str, str]:
    """The estimated parameters beyond :data:`pinocal.fit.precision.BOUND_FACTOR` tolerances
    (the measured frame's mount excepted: it may be anything; a revolute joint's zero offset
    excepted where the data determine it: :data:`pinocal.fit.precision.DETERMINED_SE`)."""
    model = problem.error_model
    free = list(problem.free)
    names = [model.names[i] for i in free]
    units = [model.units[i] for i in free]
    offsets = [n for n, u in zip(names, units, strict=True) if n.endswith(".offset") and u == "rad"]
    return implausible(
        names,
        units,
        problem.parameters(x)[free],
        uncertainty.standard_errors[: len(free)],
        tolerance,
        [name for name in names if "_mount." in name],
        limits(tolerance, problem)[free],
        offsets,
    )


def without(precision: Precision, problem: Problem, bad: dict[str, str]) -> Precision:
    """``precision`` with the parameters ``bad`` dropped, each for its reason."""
    names = problem.error_model.names
    drop = [names.index(name) for name in bad]
    reasons = {
        **precision.reasons,
        **{
            name: f"the fit gave an implausible value ({why}): dropped" for name, why in bad.items()
        },
    }
    log.warning("dropped after the fit (implausible): %s", ", ".join(bad))
    return dataclasses.replace(
        precision,
        free=tuple(i for i in precision.free if i not in drop),
        dropped=precision.dropped + tuple(drop),
        reasons=reasons,
    )


def with_precision(ident: Identifiability, precision: Precision) -> Identifiability:
    """The identifiable set after the noise analysis: the algebraic one less what it dropped."""
    names = ident.names
    dropped = sorted(set(ident.dropped) | {names[i] for i in precision.dropped}, key=names.index)
    return dataclasses.replace(
        ident,
        identified=tuple(names[i] for i in precision.free),
        dropped=tuple(dropped),
        reasons={**ident.reasons, **precision.reasons},
        free=precision.free,
    )
