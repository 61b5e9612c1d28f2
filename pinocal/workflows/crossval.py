"""Choosing how much to calibrate: held-out errors of every error-model level (and prior).

Each candidate (a level of :mod:`pinocal.model.error_models.levels`, with or without the user's
prior) is fitted and judged on data it did not see, in the sensor's frame with the fixed frames
carried over from its fit (:func:`pinocal.workflows.pipeline.sensor_errors`):

- ``--cv K``: K folds over the configurations (a seeded random partition); each fold's
  configurations are predicted by the fit of the other K - 1 folds, and the errors of all folds
  are pooled;
- ``--validate FILE...``: the fit of all the data, judged on each held-out session.

The score is the cost's own RMS, ``sqrt(mean |dp|² + k_w mean |dθ|²)`` [mm] (position only for
marker data), so that position and orientation count as the fit weighted them. ``auto`` picks
the smallest candidate whose score is within :data:`TIE_TOLERANCE` of the lowest: the larger
models of a ladder fit noise as well as geometry, and a tie says the extra parameters did not
help on new data.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np

from pinocal.exceptions import InvalidInput
from pinocal.fit.identifiability import analyse, consistent_problem
from pinocal.fit.prior import PriorSpec, free_with_prior
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.solvers import calibrate
from pinocal.model.error_models.levels import LEVELS
from pinocal.model.robot import Robot
from pinocal.observations.measurements import Measurements, PointMeasurements
from pinocal.simulation.camera import NoiseModel
from pinocal.workflows.pipeline import make_error_model, sensor_errors, start_parameters

log = logging.getLogger(__name__)
#: Relative score margin within which a smaller candidate ties with the best one.
TIE_TOLERANCE = 0.02
Data = Measurements | PointMeasurements


@dataclass(frozen=True)
class Candidate:
    """One row of the ladder: an error-model level and an optional prior."""

    level: str
    prior: PriorSpec | None = None

    @property
    def label(self) -> str:
        """``dh`` or ``dh + prior 1 mm, 0.1 deg``."""
        return self.level if self.prior is None else f"{self.level} + prior {self.prior.label}"


@dataclass(frozen=True)
class Row:
    """Held-out errors of one candidate.

    Attributes:
        candidate: The level and prior.
        n_estimated: Parameters estimated (identified, or with a tolerance).
        position_rms_mm: Pooled held-out position RMS [mm].
        orientation_rms_mrad: Pooled held-out orientation RMS [mrad] (None for marker data).
        score_mm: The selection score (module docstring) [mm].
        sessions: Per held-out session (``--validate``), its position and orientation RMS.
    """

    candidate: Candidate
    n_estimated: int
    position_rms_mm: float
    orientation_rms_mrad: float | None
    score_mm: float
    sessions: dict

    def as_dict(self) -> dict:
        """The row as JSON."""
        return {
            "level": self.candidate.level,
            "prior": None if self.candidate.prior is None else self.candidate.prior.label,
            "label": self.candidate.label,
            "n_estimated": self.n_estimated,
            "position_rms_mm": self.position_rms_mm,
            "orientation_rms_mrad": self.orientation_rms_mrad,
            "score_mm": self.score_mm,
            "sessions": self.sessions,
        }


@dataclass(frozen=True)
class Selection:
    """The ladder table and the candidate ``auto`` picks.

    Attributes:
        rows: One per candidate, smallest model first.
        chosen: Index of the picked row.
        reason: Why, in words.
        protocol: ``cv`` or ``validate``.
        folds: K of the K-fold split (None for ``validate``).
        seed: Seed of the split.
        tolerance: The tie tolerance used.
        unit: Unit of the scores and position RMS: ``mm``, or ``px`` for pixel data (the
            reprojection errors; the ``*_mm`` keys of the rows then hold px).
    """

    rows: tuple[Row, ...]
    chosen: int
    reason: str
    protocol: str
    folds: int | None
    seed: int | None
    tolerance: float = TIE_TOLERANCE
    unit: str = "mm"

    @property
    def best(self) -> Candidate:
        """The picked candidate."""
        return self.rows[self.chosen].candidate

    def as_dict(self) -> dict:
        """The table as JSON (``model_selection`` of calibration.json)."""
        return {
            "protocol": self.protocol,
            "folds": self.folds,
            "seed": self.seed,
            "score": SCORES[self.unit],
            "unit": self.unit,
            "tie_tolerance": self.tolerance,
            "rows": [row.as_dict() for row in self.rows],
            "chosen": self.rows[self.chosen].as_dict()["label"],
            "chosen_level": self.best.level,
            "chosen_prior": self.rows[self.chosen].as_dict()["prior"],
            "reason": self.reason,
        }


#: The selection score in words, by unit.
SCORES = {
    "mm": "sqrt(mean |dp|^2 + k_w mean |dtheta|^2) of held-out data [mm]",
    "px": "RMS reprojection error of held-out data [px]",
}


def kfold(n: int, k: int, rng: np.random.Generator) -> list[np.ndarray]:
    """A random partition of range(n) into k folds of near-equal size (sorted test indices).

    Raises:
        InvalidInput: k < 2 or more folds than configurations.
    """
    if not 2 <= k <= n:
        raise InvalidInput(f"--cv needs 2 <= K <= {n} (the number of configurations), got {k}")
    return [np.sort(fold) for fold in np.array_split(rng.permutation(n), k)]


def fit(
    robot: Robot,
    candidate: Candidate,
    measurements: Data,
    observation: str,
    formulation: str,
    noise: NoiseModel,
) -> tuple[Problem, np.ndarray]:
    """The LM fit of a candidate: identifiable set (plus the prior's), hand-eye start."""
    model = make_error_model(robot, candidate.level)
    prior = None if candidate.prior is None else candidate.prior.build(model, _reps(measurements))
    p0 = start_parameters(model, measurements, observation, "hand-eye")
    k_w = default_kw(noise)
    full = Problem(model, measurements, formulation, None, k_w, p0, observation, None, prior)
    problem = full.with_free(free_with_prior(analyse(consistent_problem(full)).free, prior))
    return problem, calibrate(problem, "lm").x


def _reps(measurements: Data) -> np.ndarray:
    return np.asarray(measurements.repetitions, dtype=float)


def held_out(problem: Problem, x: np.ndarray, validation: Data) -> tuple[np.ndarray, np.ndarray]:
    """Per-entry held-out position [mm] and orientation [mrad] errors (empty for markers)."""
    out = sensor_errors(problem, x, validation)
    if "per_entry_px" in out:  # pixels: the reprojection errors [px] are the score
        return np.array([e for _, e in out["per_entry_px"]]), np.zeros(0)
    if "per_entry_mm" in out:
        return np.array([e for _, e in out["per_entry_mm"]]), np.zeros(0)
    per = np.array(out["per_configuration"]).reshape(-1, 2)
    return per[:, 0], per[:, 1]


def _pooled(position: np.ndarray, orientation: np.ndarray, k_w: float) -> dict:
    """RMS figures and the score of pooled per-entry errors [mm, mrad]."""
    p2 = float(np.mean(position**2))
    o2 = float(np.mean(orientation**2)) if orientation.size else 0.0
    return {
        "position_rms_mm": float(np.sqrt(p2)),
        "orientation_rms_mrad": float(np.sqrt(o2)) if orientation.size else None,
        "score_mm": float(np.sqrt(p2 + k_w * o2)),  # k_w [m²/rad²] = [mm²/mrad²]
    }


def cross_validated(
    robot: Robot,
    candidate: Candidate,
    measurements: Data,
    observation: str,
    formulation: str,
    noise: NoiseModel,
    folds: list[np.ndarray],
) -> tuple[dict, int]:
    """Pooled held-out errors of a candidate over the folds, and its estimated count (all data)."""
    positions: list[np.ndarray] = []
    orientations: list[np.ndarray] = []
    n = len(measurements)
    for test in folds:
        train = np.setdiff1d(np.arange(n), test)
        problem, x = fit(
            robot, candidate, measurements.subset(train), observation, formulation, noise
        )
        p, o = held_out(problem, x, measurements.subset(test))
        positions.append(p)
        orientations.append(o)
    stats = _pooled(np.concatenate(positions), np.concatenate(orientations), default_kw(noise))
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
    rows = []
    for candidate in candidates:
        per_session: dict[str, dict] = {}
        pooled: tuple[list[np.ndarray], list[np.ndarray]] = ([], [])
        problem, x = fit(robot, candidate, measurements, observation, formulation, noise)
        if candidate.prior is not None and not _constrains(problem):
            continue  # the prior has no tolerance for this level: the same row as without
        for label, data in sessions:
            p, o = held_out(problem, x, data)
            per_session[label] = _pooled(p, o, k_w)
            pooled[0].append(p)
            pooled[1].append(o)
        n_estimated = len(problem.free)
        if folds is not None:
            stats, _ = cross_validated(
                robot, candidate, measurements, observation, formulation, noise, folds
            )
        else:
            stats = _pooled(np.concatenate(pooled[0]), np.concatenate(pooled[1]), k_w)
        rows.append(Row(candidate, n_estimated, **stats, sessions=per_session))
        log.info("%s: held-out score %.4f %s", candidate.label, stats["score_mm"], unit)
    chosen, reason = pick(rows, unit=unit)
    protocol = "cv" if folds is not None else "validate"
    return Selection(tuple(rows), chosen, reason, protocol, k, seed if folds else None, unit=unit)


def _constrains(problem: Problem) -> bool:
    """Whether the problem's prior gives any estimated parameter a tolerance."""
    prior = problem.prior
    return prior is not None and bool(np.any(np.isfinite(prior.sigmas[list(problem.free)])))


def pick(
    rows: Sequence[Row], tolerance: float = TIE_TOLERANCE, unit: str = "mm"
) -> tuple[int, str]:
    """The first row (smallest model) within ``tolerance`` of the lowest score, and why (the
    scores in ``unit``)."""
    scores = np.array([row.score_mm for row in rows])
    best = int(np.nanargmin(scores))
    chosen = next(i for i, s in enumerate(scores) if s <= scores[best] * (1 + tolerance))
    row = rows[chosen]
    reason = (
        f"{row.candidate.label}: held-out score {row.score_mm:.4f} {unit} "
        f"({row.n_estimated} parameters estimated)"
    )
    if chosen == best:
        reason += ", the lowest"
    else:
        reason += (
            f", within {tolerance:.0%} of the lowest ({rows[best].candidate.label}, "
            f"{scores[best]:.4f} {unit}): the larger model does not predict new data better"
        )
    worse = [f"{r.candidate.label} {r.score_mm:.4f} {unit}" for r in rows[:chosen]]
    if worse:
        reason += "; smaller models predict worse (" + ", ".join(worse) + ")"
    return chosen, reason


def ladder(prior: PriorSpec | None, levels: Sequence[str] = LEVELS) -> list[Candidate]:
    """Candidates smallest first: each level with the prior (if any), then without."""
    out = []
    for level in levels:
        if prior is not None:
            out.append(Candidate(level, prior))
        out.append(Candidate(level))
    return out


def concatenate(sessions: Sequence[Data]) -> Data:
    """Several held-out sessions of one kind as one data set (configurations renumbered).

    Raises:
        InvalidInput: Mixed kinds, or marker sessions with different markers.
    """
    first = sessions[0]
    if len(sessions) == 1:
        return first
    if any(type(s) is not type(first) for s in sessions):
        raise InvalidInput("--validate files must all be of the --observation kind")
    qs = np.concatenate([s.qs for s in sessions])
    if isinstance(first, Measurements):
        poses = cast(Sequence[Measurements], sessions)  # all of first's type (checked above)
        tMc = np.concatenate([s.tMc for s in poses])
        reps = np.concatenate([s.repetitions for s in poses])
        return Measurements(qs, tMc, reps, first.joint_names)
    markers = cast(Sequence[PointMeasurements], sessions)  # all of first's type (checked above)
    if any(s.point_ids != first.point_ids for s in markers):
        raise InvalidInput("--validate marker files must list the same markers")
    offsets = np.cumsum([0] + [len(s) for s in sessions[:-1]])
    return PointMeasurements(
        qs,
        np.concatenate([s.config + o for s, o in zip(markers, offsets, strict=True)]),
        np.concatenate([s.point for s in markers]),
        np.concatenate([s.xyz for s in markers]),
        np.concatenate([s.repetitions for s in markers]),
        first.joint_names,
        first.point_ids,
    )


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
) -> tuple[str, PriorSpec | None, Selection | None]:
    """The level and prior to fit, and the ladder table if there are held-out data.

    Args:
        level: A level name, or ``auto`` (the table's pick; needs ``k`` or ``sessions``).
        prior: The user's prior, None for none.

    Raises:
        InvalidInput: ``auto`` without held-out data.
    """
    if k is None and not sessions:
        if level == "auto":
            raise InvalidInput(
                "--error-model auto picks by held-out error: give --cv K or --validate FILE..."
            )
        return level, prior, None
    selection = select(
        robot, measurements, observation, noise, ladder(prior), rng, k, sessions, formulation, seed
    )
    if level != "auto":
        return level, prior, selection
    log.info("auto: %s", selection.reason)
    return selection.best.level, selection.best.prior, selection
