"""The ladder table by leave-one-configuration-out errors of the fit of all the data (PRESS,
:mod:`pinocal.fit.loo`), the default of ``--error-model auto``.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence

import numpy as np

from pinocal.exceptions import InvalidInput
from pinocal.fit.loo import loo_errors
from pinocal.fit.precision import Tolerance
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.robust import KEEP, RobustOptions, configuration_weights
from pinocal.model.robot import Robot
from pinocal.simulation.camera import NoiseModel
from pinocal.workflows.ladder import Candidate, ComplianceOptions, Data, Row, Selection, fit
from pinocal.workflows.ladder_rule import pick
from pinocal.workflows.scoring import _pooled, held_out_entries
from pinocal.workflows.select_cv import _constrains, _ladder_rows

log = logging.getLogger(__name__)


def loo_row(candidate: Candidate, problem: Problem, x: np.ndarray) -> Row | None:
    """A candidate's held-out errors by leave-one-configuration-out (:mod:`pinocal.fit.loo`),
    its outlier configurations (robust weight below KEEP) left out, unless they are most of them
    (then the model, not a few gross errors, is what fails, and every configuration counts);
    None if none predicts."""
    e = loo_errors(problem, x)
    kept = configuration_weights(problem) >= KEEP
    if np.sum(kept) < 0.5 * kept.size:  # a loss rejects a minority, not the data
        kept[:] = True
    configurations = np.asarray(problem.kind.row_configurations())
    keys = np.arange(len(e))  # the error row: the same entry under every candidate
    use = kept[configurations] & np.all(np.isfinite(e), axis=1)
    e, keys, groups = e[use], keys[use], configurations[use]
    if not len(e):
        return None
    scale = 1.0 if problem.kind.length_unit == "px" else 1e3  # px, or m -> mm and rad -> mrad
    angular = np.asarray(problem.kind.angular, dtype=bool)
    position = scale * np.linalg.norm(e[:, ~angular], axis=1)
    orientation = 1e3 * np.linalg.norm(e[:, angular], axis=1) if angular.any() else np.zeros(0)
    stats = _pooled(position, orientation, problem.k_w, groups, keys)
    return Row(candidate, len(problem.free), **stats, sessions={})


def select_loo(
    robot: Robot,
    measurements: Data,
    observation: str,
    noise: NoiseModel,
    candidates: Sequence[Candidate],
    tolerance: Tolerance = Tolerance(),
    robust: RobustOptions = RobustOptions(),
    compliance: ComplianceOptions = ComplianceOptions("off"),
    sessions: Sequence[tuple[str, Data]] = (),
) -> Selection:
    """The ladder table by leave-one-configuration-out errors and the candidate ``auto`` picks.

    Every candidate is fitted once on all the data, with the absolute formulation (PRESS needs
    one block of rows per configuration), as ``calibrate`` fits it; the compliance rungs as in
    :func:`select`. ``sessions`` (``--validate``) are scored per row for information only: they
    take no part in the choice, so they stay held out.
    """
    k_w = default_kw(noise)

    def row(candidate: Candidate) -> Row | None:
        fitted = fit(
            robot,
            candidate,
            measurements,
            observation,
            "plate",
            noise,
            tolerance,
            robust,
            compliance.payload,
            rigid=False,
        )
        if fitted is None:
            return None  # no joint compliance estimated: the same row as without
        problem, x = fitted
        if candidate.prior is not None and not _constrains(problem):
            return None
        found = loo_row(candidate, problem, x)
        if found is not None:
            log.info("%s: leave-one-out score %.4f", candidate.label, found.score_mm)
            per_session = {}
            for label, data in sessions:
                stats = _pooled(*held_out_entries(problem, x, data)[:2], k_w)
                per_session[label] = {k: v for k, v in stats.items() if k != "scores"}
            found = dataclasses.replace(found, sessions=per_session)
        return found

    unit = "px" if observation == "pixels" else "mm"
    rows = _ladder_rows(row, candidates, compliance, unit)
    if not rows:
        raise InvalidInput("no candidate model predicts a left-out configuration")
    chosen, reason = pick(rows, unit=unit)
    return Selection(tuple(rows), chosen, reason, "loo", None, None, unit=unit)
