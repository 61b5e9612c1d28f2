"""A candidate's per-entry held-out errors, pooled into a score with its standard error; held-out
sessions as one data set.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np

from pinocal.exceptions import InvalidInput
from pinocal.fit.problem import Problem
from pinocal.fit.scores import Scores, score_and_se
from pinocal.observations.measurements import Measurements, PointMeasurements
from pinocal.workflows.errors import sensor_errors
from pinocal.workflows.ladder import Data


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
