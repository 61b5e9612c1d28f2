"""The ladder table by K-fold cross-validation (``--cv K``) or by held-out sessions (``--validate``,
``--select-on``).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

import numpy as np

from pinocal.exceptions import InvalidInput
from pinocal.fit.precision import Tolerance
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.robust import RobustOptions
from pinocal.model.error_models.compliance import Payload
from pinocal.model.robot import Robot
from pinocal.simulation.camera import NoiseModel
from pinocal.workflows.ladder import Candidate, ComplianceOptions, Data, Row, Selection, fit
from pinocal.workflows.ladder_rule import compliance_rungs, pick
from pinocal.workflows.scoring import _pooled, held_out_entries

log = logging.getLogger(__name__)


def kfold(n: int, k: int, rng: np.random.Generator) -> list[np.ndarray]:
    """A random partition of range(n) into k folds of near-equal size (sorted test indices).

    Raises:
        InvalidInput: k < 2 or more folds than configurations.
    """
    if not 2 <= k <= n:
        raise InvalidInput(f"--cv needs 2 <= K <= {n} (the number of configurations), got {k}")
    return [np.sort(fold) for fold in np.array_split(rng.permutation(n), k)]


def cross_validated(
    robot: Robot,
    candidate: Candidate,
    measurements: Data,
    observation: str,
    formulation: str,
    noise: NoiseModel,
    folds: list[np.ndarray],
    tolerance: Tolerance = Tolerance(),
    robust: RobustOptions = RobustOptions(),
    payload: Payload | None = None,
) -> tuple[dict, int]:
    """Pooled held-out errors of a candidate over the folds, and its estimated count (all data)."""
    positions: list[np.ndarray] = []
    orientations: list[np.ndarray] = []
    groups: list[np.ndarray] = []
    n = len(measurements)
    for test in folds:
        train = np.setdiff1d(np.arange(n), test)
        fitted = fit(
            robot,
            candidate,
            measurements.subset(train),
            observation,
            formulation,
            noise,
            tolerance,
            robust,
            payload,
        )
        assert fitted is not None  # rigid: a fit whatever is held
        problem, x = fitted
        p, o, g = held_out_entries(problem, x, measurements.subset(test))
        positions.append(p)
        orientations.append(o)
        groups.append(test[g])  # the configuration in the whole data set
    stats = _pooled(
        np.concatenate(positions),
        np.concatenate(orientations),
        default_kw(noise),
        np.concatenate(groups),
    )
    return stats, len(problem.free)


def select(
    robot: Robot,
    measurements: Data,
    observation: str,
    noise: NoiseModel,
    candidates: Sequence[Candidate],
    rng: np.random.Generator | None = None,
    k: int | None = None,
    sessions: Sequence[tuple[str, Data]] = (),
    formulation: str = "plate",
    seed: int | None = None,
    tolerance: Tolerance = Tolerance(),
    robust: RobustOptions = RobustOptions(),
    compliance: ComplianceOptions = ComplianceOptions("off"),
) -> Selection:
    """The ladder table of ``candidates`` (smallest first) and the one ``auto`` picks.

    Args:
        robot: The arm.
        measurements: Calibration data.
        observation: Its kind.
        noise: Assumed sensor noise (weights, prior scale).
        candidates: Levels (and priors), smallest model first: ties go to the first.
        rng: Generator of the K-fold split (with ``k``).
        k: Number of folds; None to judge on ``sessions`` only.
        sessions: Held-out sessions (label, data): each judged with the fit of all the data.
        formulation: Residual formulation of the fits.
        seed: The split's seed, recorded.
        compliance: With mode ``auto``, the compliance rungs (:func:`compliance_rungs`) after
            the geometric ones, with its payload.

    Raises:
        InvalidInput: Neither folds nor sessions.
    """
    if k is None and not sessions:
        raise InvalidInput("model selection needs held-out data: --cv K or --validate FILE...")
    folds: list[np.ndarray] | None = None
    if k is not None:
        assert rng is not None, "K folds need a generator (rng)"
        folds = kfold(len(measurements), k, rng)
    k_w = default_kw(noise)
    unit = "px" if observation == "pixels" else "mm"
    payload = compliance.payload

    def row(candidate: Candidate) -> Row | None:
        per_session: dict[str, dict] = {}
        pooled: tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]] = ([], [], [])
        fitted = fit(
            robot,
            candidate,
            measurements,
            observation,
            formulation,
            noise,
            tolerance,
            robust,
            payload,
            rigid=False,
        )
        if fitted is None:
            return None  # no joint compliance estimated: the same row as without
        problem, x = fitted
        if candidate.prior is not None and not _constrains(problem):
            return None  # the prior has no tolerance for this level: the same row as without
        offset = 0
        for label, data in sessions:
            p, o, g = held_out_entries(problem, x, data)
            stats = _pooled(p, o, k_w, g)
            per_session[label] = {k: v for k, v in stats.items() if k != "scores"}
            pooled[0].append(p)
            pooled[1].append(o)
            pooled[2].append(g + offset)  # configurations numbered across the sessions
            offset += len(data)
        n_estimated = len(problem.free)
        if folds is not None:
            stats, _ = cross_validated(
                robot,
                candidate,
                measurements,
                observation,
                formulation,
                noise,
                folds,
                tolerance,
                robust,
                payload,
            )
        else:
            stats = _pooled(
                np.concatenate(pooled[0]), np.concatenate(pooled[1]), k_w, np.concatenate(pooled[2])
            )
        log.info("%s: held-out score %.4f %s", candidate.label, stats["score_mm"], unit)
        return Row(candidate, n_estimated, **stats, sessions=per_session)

    rows = _ladder_rows(row, candidates, compliance, unit)
    chosen, reason = pick(rows, unit=unit)
    protocol = "cv" if folds is not None else "validate"
    used = () if folds is not None else tuple(label for label, _ in sessions)
    return Selection(
        tuple(rows),
        chosen,
        reason,
        protocol,
        k,
        seed if folds else None,
        unit=unit,
        used_for_choice=used,
    )


def _ladder_rows(
    row: Callable[[Candidate], Row | None],
    candidates: Sequence[Candidate],
    compliance: ComplianceOptions,
    unit: str,
) -> list[Row]:
    """The rows of the geometric candidates, then (mode ``auto``) of the compliance rungs on
    top of the geometric pick and of the full geometric level (:func:`compliance_rungs`)."""
    rows = [r for r in map(row, candidates) if r is not None]
    if compliance.mode != "auto" or not rows:
        return rows
    geometric = rows[pick(rows, unit=unit)[0]].candidate
    rungs = compliance_rungs(geometric, [r.candidate for r in rows])
    return rows + [r for r in map(row, rungs) if r is not None]


def _constrains(problem: Problem) -> bool:
    """Whether the problem's prior gives any estimated parameter a tolerance."""
    prior = problem.prior
    return prior is not None and bool(np.any(np.isfinite(prior.sigmas[list(problem.free)])))
