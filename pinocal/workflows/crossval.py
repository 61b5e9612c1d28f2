"""Choosing how much to calibrate: held-out errors of every error-model level (and prior).

Each candidate (a level of :mod:`pinocal.model.error_models.levels`, with or without the user's
prior) is fitted and judged on data it did not see, in the sensor's frame with the fixed frames
carried over from its fit (:func:`pinocal.workflows.pipeline.sensor_errors`):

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
:data:`ONE_SE` paired standard error of the lowest. Why this and not the minimum: the minimum
of nine noisy scores favours the most flexible candidate (the winner's curse), and on 16-56
configurations a score's own standard error is 10-20 % of it, several times any fixed tie
margin. Why paired: the candidates predict the same configurations, so most of a score's noise
(which configurations happen to be hard) is common to all and cancels in the difference.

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
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from pinocal.exceptions import InvalidInput
from pinocal.fit.compliance import physical_fit
from pinocal.fit.identifiability import analyse, consistent_problem
from pinocal.fit.loo import loo_errors
from pinocal.fit.path import chosen_subset
from pinocal.fit.precision import Tolerance
from pinocal.fit.prior import PriorSpec, free_with_prior
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.robust import KEEP, RobustOptions, configuration_weights
from pinocal.fit.scores import Scores, paired, score_and_se
from pinocal.model.error_models.compliance import CompliantErrorModel, Payload
from pinocal.model.error_models.directions import restricted
from pinocal.model.error_models.levels import LEVELS
from pinocal.model.robot import Robot
from pinocal.observations.measurements import Measurements, PointMeasurements
from pinocal.simulation.camera import NoiseModel
from pinocal.workflows.pipeline import make_error_model, sensor_errors, start_parameters

log = logging.getLogger(__name__)
#: Paired standard errors within which a simpler geometric candidate ties with the lowest
#: (the one-standard-error rule; module docstring).
ONE_SE = 1.0
#: Paired standard errors by which the compliance rung must beat the geometric pick.
COMPLIANCE_Z = 2.0
#: The rule, in words (calibration.json's ``model_selection.rule``).
RULE = (
    f"one-standard-error rule on paired differences: the simplest geometric model within "
    f"{ONE_SE:g} paired SE of the lowest score; compliance only where it beats that pick by more "
    f"than {COMPLIANCE_Z:g} paired SE"
)
#: Kept for callers of the former fixed tie margin (no longer used by :func:`pick`).
TIE_TOLERANCE = 0.02
Data = Measurements | PointMeasurements


#: Whether joint compliance is a candidate: ``auto`` (rungs of ``--error-model auto``'s ladder,
#: never forced on a given level), ``on`` (on the chosen or given level), ``off``, ``signed``
#: (``on`` with a negative compliance allowed: an arm with a spring balancer).
COMPLIANCE_MODES = ("auto", "on", "off", "signed")


@dataclass(frozen=True)
class ComplianceOptions:
    """Whether to model joint compliance under gravity, and the payload it feels.

    Attributes:
        mode: One of :data:`COMPLIANCE_MODES`.
        payload: The known payload on the measured frame, None for none.
    """

    mode: str = "auto"
    payload: Payload | None = None

    def __post_init__(self) -> None:
        if self.mode not in COMPLIANCE_MODES:
            raise InvalidInput(
                f"compliance must be one of {', '.join(COMPLIANCE_MODES)}, got {self.mode!r}"
            )


@dataclass(frozen=True)
class Candidate:
    """One row of the ladder: an error-model level, an optional prior, optionally only some
    directions of the level (:data:`DIRECTIONS`), and optionally joint compliance on top."""

    level: str
    prior: PriorSpec | None = None
    directions: str | None = None
    compliance: bool = False

    @property
    def label(self) -> str:
        """``dh``, ``generic (D-H directions) + compliance`` or ``dh + prior 1 mm, 0.1 deg``."""
        label = self.level if self.directions is None else f"{self.level} ({self.directions})"
        label += " + compliance" if self.compliance else ""
        return label if self.prior is None else f"{label} + prior {self.prior.label}"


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
        score_se_mm: The score's standard error [mm] (:mod:`pinocal.fit.scores`).
        scores: Its per-entry squared errors, for paired comparisons (None: unknown).
    """

    candidate: Candidate
    n_estimated: int
    position_rms_mm: float
    orientation_rms_mrad: float | None
    score_mm: float
    sessions: dict
    score_se_mm: float = float("nan")
    scores: Scores | None = field(default=None, compare=False, repr=False)

    def as_dict(self) -> dict:
        """The row as JSON."""
        return {
            "level": self.candidate.level,
            "prior": None if self.candidate.prior is None else self.candidate.prior.label,
            "label": self.candidate.label,
            "compliance": self.candidate.compliance,
            "n_estimated": self.n_estimated,
            "position_rms_mm": self.position_rms_mm,
            "orientation_rms_mrad": self.orientation_rms_mrad,
            "score_mm": self.score_mm,
            "score_se_mm": _finite(self.score_se_mm),
            "n_configurations": None if self.scores is None else self.scores.n_configurations,
            "sessions": self.sessions,
        }


def _finite(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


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
    used_for_choice: tuple[str, ...] = ()

    @property
    def best(self) -> Candidate:
        """The picked candidate."""
        return self.rows[self.chosen].candidate

    def as_dict(self) -> dict:
        """The table as JSON (``model_selection`` of calibration.json): each row with its
        score's standard error and its paired difference to the pick (``vs_chosen_mm``,
        ``vs_chosen_se_mm``: this row's score minus the pick's, on the entries both predict)."""
        chosen = self.rows[self.chosen].scores
        rows = []
        for row in self.rows:
            out = row.as_dict()
            d, se = (
                paired(chosen, row.scores)
                if chosen is not None and row.scores is not None
                else (float("nan"), float("nan"))
            )
            out["vs_chosen_mm"], out["vs_chosen_se_mm"] = _finite(d), _finite(se)
            rows.append(out)
        return {
            "protocol": self.protocol,
            "folds": self.folds,
            "seed": self.seed,
            "score": SCORES[self.unit],
            "unit": self.unit,
            "rule": RULE,
            "one_se": ONE_SE,
            "compliance_z": COMPLIANCE_Z,
            "tie_tolerance": None,
            "used_for_choice": list(self.used_for_choice),
            "rows": rows,
            "chosen": self.rows[self.chosen].as_dict()["label"],
            "chosen_level": self.best.level,
            "chosen_prior": self.rows[self.chosen].as_dict()["prior"],
            "chosen_compliance": self.best.compliance,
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
    tolerance: Tolerance = Tolerance(),
    robust: RobustOptions = RobustOptions(),
    payload: Payload | None = None,
) -> tuple[Problem, np.ndarray]:
    """The fit of a candidate as ``calibrate`` makes it: hand-eye start, the set identifiable at
    the noise (plus the prior's), the robust loss; the problem with its row weights (``payload``:
    on the measured frame, for a candidate with compliance)."""
    model = make_error_model(robot, candidate.level, candidate.compliance, payload)
    prior = None if candidate.prior is None else candidate.prior.build(model, _reps(measurements))
    p0 = start_parameters(model, measurements, observation, "hand-eye")
    k_w = default_kw(noise)
    full = Problem(model, measurements, formulation, None, k_w, p0, observation, None, prior)
    identified = analyse(consistent_problem(full)).free
    free = restricted(model, free_with_prior(identified, prior), candidate.directions)
    kept = chosen_subset(full, free, noise, tolerance).free
    fitted, _ = physical_fit(full, kept, noise, robust)  # compliance seen, >= 0, 2 SE
    return fitted.problem, fitted.result.x


def _reps(measurements: Data) -> np.ndarray:
    return np.asarray(measurements.repetitions, dtype=float)


def held_out(problem: Problem, x: np.ndarray, validation: Data) -> tuple[np.ndarray, np.ndarray]:
    """Per-entry held-out position [mm] and orientation [mrad] errors (empty for markers)."""
    position, orientation, _ = held_out_entries(problem, x, validation)
    return position, orientation


def held_out_entries(
    problem: Problem, x: np.ndarray, validation: Data
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`held_out`, and the configuration (of ``validation``) of each entry."""
    out = sensor_errors(problem, x, validation)
    for key in ("per_entry_px", "per_entry_mm"):  # pixels [px], markers [mm]
        if key in out:
            entries = np.array(out[key], dtype=float).reshape(-1, 2)
            return entries[:, 1], np.zeros(0), entries[:, 0].astype(int)
    per = np.array(out["per_configuration"]).reshape(-1, 2)
    return per[:, 0], per[:, 1], np.arange(len(per))


def _pooled(
    position: np.ndarray,
    orientation: np.ndarray,
    k_w: float,
    groups: np.ndarray | None = None,
    keys: np.ndarray | None = None,
) -> dict:
    """RMS figures, the score and its standard error of pooled per-entry errors [mm, mrad]
    (``groups``: the configuration of each entry, ``keys``: its id; by default each entry its
    own), and the per-entry squared errors (``scores``) for paired comparisons."""
    p2 = float(np.mean(position**2))
    o2 = float(np.mean(orientation**2)) if orientation.size else 0.0
    squared = position**2 + (k_w * orientation**2 if orientation.size else 0.0)  # [mm²]
    index = np.arange(len(position))
    scores = Scores(
        squared,
        index if keys is None else np.asarray(keys),
        index if groups is None else np.asarray(groups),
    )
    return {
        "position_rms_mm": float(np.sqrt(p2)),
        "orientation_rms_mrad": float(np.sqrt(o2)) if orientation.size else None,
        "score_mm": float(np.sqrt(p2 + k_w * o2)),  # k_w [m²/rad²] = [mm²/mrad²]
        "score_se_mm": score_and_se(scores)[1],
        "scores": scores,
    }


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
        problem, x = fit(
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
        problem, x = fit(
            robot,
            candidate,
            measurements,
            observation,
            formulation,
            noise,
            tolerance,
            robust,
            payload,
        )
        if candidate.prior is not None and not _constrains(problem):
            return None  # the prior has no tolerance for this level: the same row as without
        if candidate.compliance and not _complies(problem):
            return None  # no joint compliance identifiable: the same row as without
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


def _constrains(problem: Problem) -> bool:
    """Whether the problem's prior gives any estimated parameter a tolerance."""
    prior = problem.prior
    return prior is not None and bool(np.any(np.isfinite(prior.sigmas[list(problem.free)])))


def _complies(problem: Problem) -> bool:
    """Whether the problem estimates any joint compliance."""
    model = problem.error_model
    columns = model.compliance_columns if isinstance(model, CompliantErrorModel) else range(0)
    return any(i in columns for i in problem.free)


def pick(
    rows: Sequence[Row], tolerance: float = TIE_TOLERANCE, unit: str = "mm"
) -> tuple[int, str]:
    """The row the rule of the module docstring picks, and why (the scores in ``unit``).

    Among the geometric rows, the first (smallest model) whose paired difference to the lowest
    is within :data:`ONE_SE` of its standard error; then the best compliance row, only where it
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
    """The first of ``index`` within :data:`ONE_SE` paired standard error of the lowest."""
    best = min(index, key=lambda i: (rows[i].score_mm, i))
    for i in index:
        d, se = _difference(rows[best], rows[i], tolerance)
        if i == best or d <= ONE_SE * se:
            return i
    return best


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
    for i in index:
        if i >= chosen:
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
        problem, x = fit(
            robot,
            candidate,
            measurements,
            observation,
            "plate",
            noise,
            tolerance,
            robust,
            compliance.payload,
        )
        if candidate.prior is not None and not _constrains(problem):
            return None
        if candidate.compliance and not _complies(problem):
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


#: Prior scales of the default ladder, as fractions of the tolerance.
PRIOR_SCALES = (0.1, 0.3, 1.0)


def default_ladder(
    prior: PriorSpec | None, noise: NoiseModel, tolerance: Tolerance
) -> list[Candidate]:
    """The candidates of ``--error-model auto``, smallest first: the levels, the generic model's
    D-H directions, the generic model, then (without a user prior) the generic model under
    priors at :data:`PRIOR_SCALES` of the tolerance, whose scale the held-out error chooses."""
    out = ladder(prior, LEVELS[:-1])
    generic = "generic"
    out.append(Candidate(generic, prior, "D-H directions"))
    out += ladder(prior, (generic,))
    if prior is None:
        out += [
            Candidate(
                generic,
                PriorSpec(k * tolerance.length, k * tolerance.angle, None, noise.sigma_position),
            )
            for k in PRIOR_SCALES
        ]
    return out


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
