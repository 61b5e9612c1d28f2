"""A calibration against a known truth (simulated data): ``truth_comparison`` of calibration.json.

Parameters of an arm are defined only up to the combinations the measurements cannot see: the
base pose (the gauge) and joint-placement errors that add up along an axis. A raw truth can then
differ from an estimate by many standard errors although both predict the same poses. The
comparison therefore uses the *equivalent truth*: the truth expressed in the identified
parameters, the others at zero (:func:`pinocal.report.validation.equivalent_truth`). It is what a
perfect calibration from noise-free data would return, so ``(estimate - equivalent truth) / SE``
should look like standard normal draws.

The errors at random reference configurations come in three views
(:mod:`pinocal.report.validation`): ``absolute`` (measured-frame pose in the base, the
unidentifiable parameters at nominal), ``aligned`` (against the equivalent truth: what the
calibration achieved) and ``relative`` (relative poses of all pairs: needs no gauge).
"""

from __future__ import annotations

import numpy as np

from pinocal.model.error_models.base import ErrorModel
from pinocal.model.error_models.compliance import CompliantErrorModel

#: Random reference configurations of the comparison (fixed seed: the same on every run).
N_REFERENCE, REFERENCE_SEED = 20, 0
#: Views with per-configuration errors in the record (``relative`` has N(N-1)/2 pairs).
PER_CONFIGURATION_VIEWS = ("absolute", "aligned")


def truth_model(model: ErrorModel) -> ErrorModel:
    """The model a truth file's parameters are in: a level's generic model (``pinocal simulate``
    injects generic errors), else the model itself (the space arm's D-H table, the generic
    model); with compliance, that geometry's with the same compliance."""
    if isinstance(model, CompliantErrorModel):
        geometric = truth_model(model.geometric)
        if geometric is model.geometric:
            return model
        return CompliantErrorModel(geometric, model.payload, model.gravity)
    return getattr(model, "generic", model)


def moved_parameters(model: ErrorModel, names: list[str]) -> list[str]:
    """The generic parameters that a level's parameters ``names`` move (``delta = T p``); the
    names themselves for a model that is not a level."""
    T = getattr(model, "T", None)
    if T is None:
        return list(names)
    columns = [model.names.index(name) for name in names if name in model.names]
    moved = np.flatnonzero(np.any(np.abs(T[:, columns]) > 1e-12, axis=1))
    return [truth_model(model).names[i] for i in moved]


def in_truth_model(
    model: ErrorModel, parameters: dict[str, float], identified: list[str]
) -> tuple[ErrorModel, dict[str, float], list[str]]:
    """(model, estimate {name: value}, identified names) in the truth's model: a level's estimate
    as the generic placement errors it makes (exact), its identified set as the generic
    parameters those directions move."""
    generic = truth_model(model)
    if generic is model:
        return model, parameters, identified
    if isinstance(model, CompliantErrorModel):  # a level with compliance: its geometry mapped
        geometric, compliance = model.geometric, model.names[model.n_geometric :]
        _, estimate, moved = in_truth_model(geometric, parameters, identified)
        estimate.update({name: parameters.get(name, 0.0) for name in compliance})
        return generic, estimate, moved + [name for name in identified if name in compliance]
    p = model.vector({k: v for k, v in parameters.items() if k in model.names})
    estimate = generic.as_dict(model.to_generic(p))  # type: ignore[attr-defined]  # a level
    return generic, estimate, moved_parameters(model, identified)


def truth_comparison(
    model: ErrorModel,
    true_parameters: dict[str, float],
    parameters: dict[str, float],
    identified: list[str],
    standard_errors: dict[str, float],
    n: int = N_REFERENCE,
    seed: int = REFERENCE_SEED,
    observation: str = "target-in-camera",
    points: np.ndarray | None = None,
    level: tuple[ErrorModel, list[str]] | None = None,
) -> dict:
    """The estimate against the equivalent truth, and errors at random reference configurations.

    Args:
        model: The error model of the comparison (the truth's: :func:`truth_model`).
        true_parameters: The injected errors {name: value} [m or rad] (missing names are zero).
        parameters: The estimated errors {name: value} [m or rad].
        identified: Names of the identified parameters.
        standard_errors: {name: standard error} [m or rad] of the estimated parameters.
        n: Number of reference configurations.
        seed: Seed of the reference configurations.
        observation: The calibration's kind: the equivalent truth reproduces what it measures
            (:func:`pinocal.report.validation.equivalent_truth`).
        points: The estimated marker positions in the measured frame (K, 3) [m] (point kind).
        level: (the level that was fitted, its identified names) when ``model`` is the level's
            generic model: the equivalent truth is then the truth expressed in the level's
            identified parameters, the span (and the gauge) the estimate is in.

    Returns:
        The ``truth_comparison`` record: ``reference`` (n, seed, configurations), ``parameters``
        (one row per identified parameter: unit, truth, equivalent truth, estimate, standard
        error, all [m or rad], and the normalised error), ``errors`` ({nominal, identified}:
        {view: max / RMS / mean [mm, mrad]}) and ``per_configuration`` ({model: {view: [[mm,
        mrad], ...]}} for the absolute and aligned views).
    """
    from pinocal.report.validation import ErrorStats, equivalent_truth, models_view_errors
    from pinocal.simulation.camera import sample_reference_configurations

    p_true = model.vector(true_parameters)
    p = model.vector(parameters)
    free = tuple(model.names.index(name) for name in identified)
    qs = sample_reference_configurations(model.robot, n, np.random.default_rng(seed))
    if level is None:
        equivalent = equivalent_truth(model, p_true, free, qs, observation, points)
    else:
        reduced, names = level
        level_free = tuple(reduced.names.index(name) for name in names)
        fitted = equivalent_truth(reduced, p_true, level_free, qs, observation, points, model)
        equivalent = level_in_truth_model(reduced, fitted)
    errors = models_view_errors(
        model, p_true, {"nominal": model.zeros(), "identified": p}, qs, free, equivalent
    )
    return {
        "reference": {"n_configurations": n, "seed": seed, "qs": np.asarray(qs).tolist()},
        "parameters": parameter_rows(model, identified, p_true, equivalent, p, standard_errors),
        "errors": {
            label: {view: ErrorStats.of(*pair).as_dict() for view, pair in by_view.items()}
            for label, by_view in errors.items()
        },
        "per_configuration": {
            label: {
                view: [
                    [1e3 * float(a), 1e3 * float(b)] for a, b in zip(*by_view[view], strict=True)
                ]
                for view in PER_CONFIGURATION_VIEWS
            }
            for label, by_view in errors.items()
        },
    }


def record_truth_comparison(model: ErrorModel, record: dict, truth: dict[str, float]) -> dict:
    """The ``truth_comparison`` of a calibration.json record fitted with ``model`` (a level or
    not), in the record's observation kind (:func:`truth_comparison`)."""
    compared, estimate, identified = in_truth_model(
        model, record["parameters"], record["identified"]
    )
    points = record.get("points")
    return truth_comparison(
        compared,
        truth,
        estimate,
        identified,
        record.get("standard_errors") or {},
        observation=record.get("observation", "target-in-camera"),
        points=None if not points else np.array(list(points.values()), dtype=float),
        level=_level(model, compared, record),
    )


def _level(model: ErrorModel, compared: ErrorModel, record: dict) -> tuple | None:
    """(the fitted level, its identified names) when the comparison is in the level's generic
    model (with or without compliance); None when ``model`` is the comparison's (generic).

    A level with compliance takes its equivalent truth in its own parameters too: fitted in the
    generic parameters its directions move, the equivalent truth fixed another gauge than the
    fit's (the fixed frame absorbed a base motion that the level's dropped parameters cannot
    make), and the aligned view read a base misalignment of the truth, not the calibration's
    error (ur5, ``--compliance-scale 2``: aligned 1.8 mm against relative 0.35 mm)."""
    if compared is model:
        return None
    return model, list(record["identified"])


def level_in_truth_model(level: ErrorModel, p: np.ndarray) -> np.ndarray:
    """A level's parameters p as the truth model's (:func:`truth_model`): its geometry as the
    generic placement errors it makes, any compliance as it is."""
    if isinstance(level, CompliantErrorModel):
        geometric = level_in_truth_model(level.geometric, p[: level.n_geometric])
        return np.concatenate([geometric, p[level.n_geometric :]])
    return level.to_generic(p)  # type: ignore[attr-defined]  # a level


def parameter_rows(
    model: ErrorModel,
    names: list[str],
    p_true: np.ndarray,
    equivalent: np.ndarray,
    p: np.ndarray,
    standard_errors: dict[str, float],
) -> list[dict]:
    """One row per parameter: truth, equivalent truth, estimate, SE [m or rad], normalised error.

    The normalised error is (estimate - equivalent truth) / SE (None without a standard error).
    """
    rows = []
    for name in names:
        i = model.names.index(name)
        se = standard_errors.get(name)
        difference = float(p[i] - equivalent[i])
        rows.append(
            {
                "name": name,
                "unit": model.units[i],
                "truth": float(p_true[i]),
                "equivalent_truth": float(equivalent[i]),
                "estimate": float(p[i]),
                "standard_error": None if se is None else float(se),
                "normalised_error": difference / se if se else None,
            }
        )
    return rows


def per_configuration_arrays(comparison: dict) -> dict[str, dict[str, tuple]]:
    """{model: {view: (position [m], orientation [rad])}} of a ``truth_comparison`` record."""
    out: dict[str, dict[str, tuple]] = {}
    for label, by_view in comparison["per_configuration"].items():
        out[label] = {}
        for view, pairs in by_view.items():
            values = np.asarray(pairs, dtype=float).reshape(-1, 2) * 1e-3
            out[label][view] = (values[:, 0], values[:, 1])
    return out
