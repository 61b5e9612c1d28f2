"""Choosing how much to calibrate: held-out errors of every error-model level (and prior).

Each candidate (a level of :mod:`pinocal.model.error_models.levels`, with or without the user's
prior) is fitted and judged on data it did not see, in the sensor's frame with the fixed frames
carried over from its fit (:func:`pinocal.workflows.errors.sensor_errors`):

- ``--cv K``: K folds over the configurations (a seeded random partition); each fold's
  configurations are predicted by the fit of the other K - 1 folds, and the errors of all folds
  are pooled;
- ``--validate FILE...``: the fit of all the data, judged on each held-out session;
- neither (the default of ``--error-model auto``): leave-one-configuration-out errors of the fit
  of all the data, exact for the linearised problem (PRESS, :mod:`pinocal.fit.loo`), on a ladder
  with intermediate models (:func:`default_ladder`).

The score is the cost's own RMS, ``sqrt(mean |dp|² + k_w mean |dθ|²)`` [mm] (position only for
marker data), so that position and orientation count as the fit weighted them. Each score
carries its standard error, and candidates are compared by paired differences on the same
held-out entries (:mod:`pinocal.fit.scores`).

The rule (:func:`pick`) is the **one-standard-error rule** (Hastie, Tibshirani & Friedman, ESL
§7.10) on paired differences: the simplest geometric candidate whose score is within
:data:`ONE_SE` paired standard error of the lowest, simplest meaning fewest parameters estimated
(ESL orders candidates by complexity; of as many, the lower score: a level estimating as many
parameters as another is not the simpler for coming first in the ladder). Why this and not the
minimum: the minimum of nine noisy scores favours the most flexible candidate (the winner's
curse), and on 16-56 configurations a score's own standard error is 10-20 % of it, several times
any fixed tie margin. Why paired: the candidates predict the same configurations, so most of a
score's noise (which configurations happen to be hard) is common to all and cancels in the
difference.

Joint compliance under gravity (:mod:`pinocal.model.error_models.compliance`) is a rung on top
of the geometry: with ``compliance`` ``auto`` (:class:`ComplianceOptions`), the geometric pick is
scored again with one compliance per joint. It is taken only where it beats the geometric pick
by more than :data:`COMPLIANCE_Z` paired standard errors (a one-sided paired test at about
2.5 %): stricter than the one-SE rule because a compliant model changes what the corrected URDF
means (it needs the deflection applied to reproduce the quoted figure), so a false positive costs
more than a missed small compliance. A stiff arm keeps its geometric model.

With ``--validate`` and no ``--cv``, the default still chooses by leave-one-configuration-out
errors of the training data (:func:`choose`): the files stay held out. ``--select-on FILE``
makes a session drive the choice instead (its figure is then used for the choice).

Where the pieces live: the candidates, rows and table in :mod:`~pinocal.workflows.ladder`, the
rule in :mod:`~pinocal.workflows.ladder_rule`, the pooled scores in
:mod:`~pinocal.workflows.scoring`, the K-fold and session tables in
:mod:`~pinocal.workflows.select_cv`, the leave-one-out table in
:mod:`~pinocal.workflows.select_loo`; this module's :func:`choose` is the front door.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence

import numpy as np

from pinocal.exceptions import InvalidInput
from pinocal.fit.precision import Tolerance
from pinocal.fit.prior import PriorSpec
from pinocal.fit.robust import RobustOptions
from pinocal.model.robot import Robot
from pinocal.simulation.camera import NoiseModel
from pinocal.workflows.ladder import Candidate, ComplianceOptions, Data, Selection, default_ladder
from pinocal.workflows.ladder import Row as Row
from pinocal.workflows.ladder import fit as fit
from pinocal.workflows.ladder import ladder as ladder
from pinocal.workflows.ladder_rule import ONE_SE as ONE_SE
from pinocal.workflows.ladder_rule import pick as pick
from pinocal.workflows.scoring import concatenate as concatenate
from pinocal.workflows.select_cv import kfold as kfold
from pinocal.workflows.select_cv import select
from pinocal.workflows.select_loo import loo_row as loo_row
from pinocal.workflows.select_loo import select_loo

log = logging.getLogger(__name__)


def choose(
    robot: Robot,
    measurements: Data,
    observation: str,
    noise: NoiseModel,
    level: str,
    prior: PriorSpec | None,
    k: int | None,
    rng: np.random.Generator,
    sessions: Sequence[tuple[str, Data]] = (),
    formulation: str = "plate",
    seed: int | None = None,
    tolerance: Tolerance = Tolerance(),
    robust: RobustOptions = RobustOptions(),
    compliance: ComplianceOptions = ComplianceOptions(),
    select_on: Sequence[tuple[str, Data]] = (),
) -> tuple[Candidate, Selection | None]:
    """The candidate to fit, and the ladder table if it was made.

    Args:
        level: A level name, or ``auto``: the table's pick, by ``--cv K`` folds, by the
            ``select_on`` sessions (``--select-on``), or else by leave-one-configuration-out
            errors of the data themselves. Never by ``sessions``.
        prior: The user's prior, None for none.
        sessions: Held-out sessions (``--validate``): scored per row for information, never
            used for the choice (issue 30: a figure used to choose is no longer held out).
        compliance: Joint compliance: ``auto`` rungs of the table (taken only by ``auto``),
            ``on`` on the picked or given level, ``off``; and the payload.
        select_on: Sessions that drive the choice (``--select-on``); their figures are then
            labelled as used for the choice.

    Raises:
        InvalidInput: Both ``k`` and ``select_on`` (two ways to choose).
    """
    forced = compliance.mode in ("on", "signed")  # signed: on, a negative value allowed
    if k is not None and select_on:
        raise InvalidInput("--cv K and --select-on FILE both choose the model: give one of them")
    if k is None and not select_on and not sessions and level != "auto":
        return Candidate(level, prior, compliance=forced), None
    candidates = default_ladder(prior, noise, tolerance)
    if k is None and not select_on:
        selection = select_loo(
            robot,
            measurements,
            observation,
            noise,
            candidates,
            tolerance,
            robust,
            compliance,
            sessions,
        )
    else:
        selection = select(
            robot,
            measurements,
            observation,
            noise,
            candidates,
            rng,
            k,
            sessions if k is not None else select_on,
            formulation,
            seed,
            tolerance,
            robust,
            compliance,
        )
    if level != "auto":
        return Candidate(level, prior, compliance=forced), selection
    log.info("auto: %s", selection.reason)
    best = selection.best
    return (dataclasses.replace(best, compliance=True) if forced else best), selection
