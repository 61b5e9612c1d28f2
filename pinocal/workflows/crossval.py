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
marker data), so that position and orientation count as the fit weighted them. ``auto`` picks
the smallest candidate whose score is within :data:`TIE_TOLERANCE` of the lowest: the larger
models of a ladder fit noise as well as geometry, and a tie says the extra parameters did not
help on new data.

Joint compliance under gravity (:mod:`pinocal.model.error_models.compliance`) is a rung on top
of the geometry: with ``compliance`` ``auto`` (:class:`ComplianceOptions`), once the geometric
rungs are scored, the geometric pick, ``generic (D-H directions)`` and ``generic`` are scored again
with one compliance per joint, by the same held-out error. They come last in the table, so the
tie rule takes one only where it predicts new data better than every geometric rung by more
than :data:`TIE_TOLERANCE`: a stiff arm keeps its geometric model.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np

from pinocal.exceptions import InvalidInput
from pinocal.fit.compliance import physical_fit
from pinocal.fit.identifiability import analyse, consistent_problem
from pinocal.fit.loo import loo_errors
from pinocal.fit.precision import Tolerance, precise_set
from pinocal.fit.prior import PriorSpec, free_with_prior
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.robust import KEEP, RobustOptions, configuration_weights
from pinocal.model.error_models.compliance import CompliantErrorModel, Payload
from pinocal.model.error_models.directions import restricted
from pinocal.model.error_models.levels import LEVELS
from pinocal.model.robot import Robot
from pinocal.observations.measurements import Measurements, PointMeasurements
from pinocal.simulation.camera import NoiseModel
from pinocal.workflows.pipeline import make_error_model, sensor_errors, start_parameters

log = logging.getLogger(__name__)
#: Relative score margin within which a smaller candidate ties with the best one.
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
            "compliance": self.candidate.compliance,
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
    kept = precise_set(full, free, noise, tolerance).free
    fitted, _ = physical_fit(full, kept, noise, robust)  # compliance seen, >= 0, 2 SE
    return fitted.problem, fitted.result.x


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
    tolerance: Tolerance = Tolerance(),
    robust: RobustOptions = RobustOptions(),
    payload: Payload | None = None,
) -> tuple[dict, int]:
    """Pooled held-out errors of a candidate over the folds, and its estimated count (all data)."""
    positions: list[np.ndarray] = []
    orientations: list[np.ndarray] = []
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
        pooled: tuple[list[np.ndarray], list[np.ndarray]] = ([], [])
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
        for label, data in sessions:
            p, o = held_out(problem, x, data)
            per_session[label] = _pooled(p, o, k_w)
            pooled[0].append(p)
            pooled[1].append(o)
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
            stats = _pooled(np.concatenate(pooled[0]), np.concatenate(pooled[1]), k_w)
        log.info("%s: held-out score %.4f %s", candidate.label, stats["score_mm"], unit)
        return Row(candidate, n_estimated, **stats, sessions=per_session)

    rows = _ladder_rows(row, candidates, compliance, unit)
    chosen, reason = pick(rows, unit=unit)
    protocol = "cv" if folds is not None else "validate"
    return Selection(tuple(rows), chosen, reason, protocol, k, seed if folds else None, unit=unit)


def _ladder_rows(
    row: Callable[[Candidate], Row | None],
    candidates: Sequence[Candidate],
    compliance: ComplianceOptions,
    unit: str,
) -> list[Row]:
    """The rows of the geometric candidates, then (mode ``auto``) of the compliance rungs on
    top of the geometric pick (:func:`compliance_rungs`)."""
    rows = [r for r in map(row, candidates) if r is not None]
    if compliance.mode != "auto" or not rows:
        return rows
    geometric = rows[pick(rows, unit=unit)[0]].candidate
    return rows + [r for r in map(row, compliance_rungs(geometric)) if r is not None]


def compliance_rungs(geometric: Candidate) -> list[Candidate]:
    """The candidates with compliance: the geometric pick with it (compliance is judged on top
    of the geometry the data chose; one more fit, not one per geometric rung)."""
    return [dataclasses.replace(geometric, compliance=True)]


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
    return chosen, reason + _compliance_words(rows, chosen, tolerance, unit)


def _compliance_words(rows: Sequence[Row], chosen: int, tolerance: float, unit: str) -> str:
    """Why joint compliance was or was not taken, if the table has a compliance rung."""
    compliant = [r for r in rows if r.candidate.compliance]
    geometric = [r for r in rows if not r.candidate.compliance]
    if not compliant or not geometric:
        return ""
    best = min(geometric, key=lambda r: r.score_mm)
    if rows[chosen].candidate.compliance:
        return (
            f". Joint compliance under gravity: taken, every geometric model's held-out score "
            f"is more than {tolerance:.0%} above the lowest (best geometric: "
            f"{best.candidate.label}, {best.score_mm:.4f} {unit})"
        )
    top = min(compliant, key=lambda r: r.score_mm)
    gain = 1.0 - top.score_mm / best.score_mm
    return (
        f". Joint compliance under gravity: not taken, the best compliant model "
        f"({top.candidate.label}, {top.score_mm:.4f} {unit}) predicts new data "
        + (f"only {gain:.1%} better" if gain > 0 else "no better")
        + f" than the best geometric one ({best.score_mm:.4f} {unit}; "
        f"needed: more than {tolerance:.0%})"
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
    e = e[kept[problem.kind.row_configurations()]]
    e = e[np.all(np.isfinite(e), axis=1)]
    if not len(e):
        return None
    scale = 1.0 if problem.kind.length_unit == "px" else 1e3  # px, or m -> mm and rad -> mrad
    angular = np.asarray(problem.kind.angular, dtype=bool)
    position = scale * np.linalg.norm(e[:, ~angular], axis=1)
    orientation = 1e3 * np.linalg.norm(e[:, angular], axis=1) if angular.any() else np.zeros(0)
    stats = _pooled(position, orientation, problem.k_w)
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
) -> Selection:
    """The ladder table by leave-one-configuration-out errors and the candidate ``auto`` picks.

    Every candidate is fitted once on all the data, with the absolute formulation (PRESS needs
    one block of rows per configuration), as ``calibrate`` fits it; the compliance rungs as in
    :func:`select`.
    """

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
) -> tuple[Candidate, Selection | None]:
    """The candidate to fit, and the ladder table if it was made.

    Args:
        level: A level name, or ``auto``: the table's pick, by ``--cv K`` folds, by the held-out
            ``sessions``, or else by leave-one-configuration-out errors of the data themselves.
        prior: The user's prior, None for none.
        compliance: Joint compliance: ``auto`` rungs of the table (taken only by ``auto``),
            ``on`` on the picked or given level, ``off``; and the payload.
    """
    forced = compliance.mode in ("on", "signed")  # signed: on, a negative value allowed
    if k is None and not sessions and level != "auto":
        return Candidate(level, prior, compliance=forced), None
    candidates = default_ladder(prior, noise, tolerance)
    if k is None and not sessions:
        selection = select_loo(
            robot, measurements, observation, noise, candidates, tolerance, robust, compliance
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
            sessions,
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
