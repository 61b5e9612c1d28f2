"""The ladder's candidates (levels, priors, directions, compliance), its rows and table, and the fit
of a candidate as ``calibrate`` makes it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from pinocal.exceptions import InvalidInput
from pinocal.fit.compliance import physical_fit
from pinocal.fit.identifiability import analyse, consistent_problem
from pinocal.fit.path import chosen_subset
from pinocal.fit.precision import Tolerance
from pinocal.fit.prior import PriorSpec, free_with_prior
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.robust import RobustOptions
from pinocal.fit.scores import Scores, paired
from pinocal.model.error_models.by_name import make_error_model
from pinocal.model.error_models.compliance import Payload
from pinocal.model.error_models.directions import restricted
from pinocal.model.error_models.levels import LEVELS
from pinocal.model.robot import Robot
from pinocal.observations.measurements import Measurements, PointMeasurements
from pinocal.simulation.camera import NoiseModel
from pinocal.workflows.ladder_rule import COMPLIANCE_Z, ONE_SE, RULE, TIE_TOLERANCE
from pinocal.workflows.start import start_parameters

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
    rigid: bool = True,
) -> tuple[Problem, np.ndarray] | None:
    """The fit of a candidate as ``calibrate`` makes it: hand-eye start, the set identifiable at
    the noise (plus the prior's), the robust loss; the problem with its row weights (``payload``:
    on the measured frame, for a candidate with compliance). None (never with ``rigid``) for a
    candidate with compliance that estimates none (none seen above the noise, or every one
    held): the ladder's row on all the data is then the geometric rung's, which it has, so the
    rigid refit is not made."""
    model = make_error_model(robot, candidate.level, candidate.compliance, payload)
    prior = None if candidate.prior is None else candidate.prior.build(model, _reps(measurements))
    p0 = start_parameters(model, measurements, observation, "hand-eye")
    k_w = default_kw(noise)
    full = Problem(model, measurements, formulation, None, k_w, p0, observation, None, prior)
    identified = analyse(consistent_problem(full)).free
    free = restricted(model, free_with_prior(identified, prior), candidate.directions)
    pool = restricted(model, range(model.size), candidate.directions)
    kept = chosen_subset(full, free, noise, tolerance, pool).free
    fitted, _ = physical_fit(full, kept, noise, robust, rigid=rigid)  # seen, >= 0, 2 SE
    return None if fitted is None else (fitted.problem, fitted.result.x)


def _reps(measurements: Data) -> np.ndarray:
    return np.asarray(measurements.repetitions, dtype=float)


def ladder(prior: PriorSpec | None, levels: Sequence[str] = LEVELS) -> list[Candidate]:
    """Candidates smallest first: each level with the prior (if any), then without."""
    out = []
    for level in levels:
        if prior is not None:
            out.append(Candidate(level, prior))
        out.append(Candidate(level))
    return out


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
