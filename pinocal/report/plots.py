"""Matplotlib figures of a calibration (imported lazily: importing pinocal draws nothing)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pinocal.io import save_figure_atomic

COLOURS = {
    "nominal": "tab:red",
    "pso": "tab:orange",
    "lm": "tab:blue",
    "pso+lm": "tab:green",
    "identified": "tab:blue",
    "true": "tab:green",
}


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def convergence(runs: list, path: str | Path) -> Path:
    """Paper Fig. 4: best cost H per iteration for each case and solver (log scale)."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(runs), figsize=(5.5 * len(runs), 4), squeeze=False)
    for ax, run in zip(axes[0], runs, strict=True):
        for method, result in run.results.items():
            history = np.asarray(result.cost_history)
            ax.semilogy(
                np.arange(len(history)),
                history,
                label=f"{method} ({result.nit} it)",
                color=COLOURS.get(method),
                marker="o" if len(history) < 30 else None,
            )
        ax.set(
            title=f"{run.case.name}: {run.case.n_calibration} x {run.case.repetitions}",
            xlabel="iteration",
            ylabel="cost H [m²]",
        )
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    return _save(plt, fig, path)


def _identified_label(label: str) -> str:
    return label if label == "nominal" else f"identified ({label})"


def _error_axes(axes, errors: dict[str, tuple], title: str, xlabel: str, label_of) -> None:  # noqa: ANN001
    """Draw position [mm] and orientation [mrad] errors per configuration on two log axes.

    Args:
        axes: The two matplotlib axes.
        errors: {label: (position errors [m], orientation errors [rad])}.
        title, xlabel: Axis texts.
        label_of: Legend text of a label.
    """
    units = ("position error [mm]", "orientation error [mrad]")
    for ax, component, unit in zip(axes, (0, 1), units, strict=True):
        for label, pair in errors.items():
            values = np.asarray(pair[component]) * 1e3
            ax.plot(
                np.arange(1, len(values) + 1),
                values,
                marker="o",
                ms=3,
                label=label_of(label),
                color=COLOURS.get(label),
            )
        ax.set(title=title, xlabel=xlabel, ylabel=unit)
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)


def per_configuration(runs: list, which: str, path: str | Path, view: str = "absolute") -> Path:
    """Paper Figs. 5-7: position and orientation error per configuration, before and after.

    Args:
        runs: Case runs of :mod:`pinocal.workflows.demo`.
        which: ``calibration`` (relative errors of adjacent calibration pairs) or ``reference``
            (errors at the reference configurations in ``view``).
        path: PNG to write.
        view: View of the reference errors.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(len(runs), 2, figsize=(11, 3.4 * len(runs)), squeeze=False)
    for row, run in zip(axes, runs, strict=True):
        errors = (
            run.calibration_errors
            if which == "calibration"
            else {k: v[view] for k, v in run.reference_errors.items()}
        )
        title = f"{run.case.name}, {which} configurations" + (
            "" if which == "calibration" else f" ({view})"
        )
        xlabel = "pair k, k+1" if which == "calibration" else "reference configuration"
        _error_axes(row, errors, title, xlabel, _identified_label)
    return _save(plt, fig, path)


def convergence_histories(histories: dict[str, np.ndarray], title: str, path: str | Path) -> Path:
    """Cost H [m²] per iteration of each solver (log scale), from plain histories."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for method, history in histories.items():
        history = np.asarray(history, dtype=float)
        ax.semilogy(np.arange(len(history)), history, label=method, color=COLOURS.get(method))
    ax.set(title=title, xlabel="iteration", ylabel="cost H [m²]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return _save(plt, fig, path)


def _save(plt: Any, fig: Any, path: str | Path) -> Path:
    fig.tight_layout()
    out = save_figure_atomic(fig, path)
    plt.close(fig)
    return out


def singular_values(series: dict[str, np.ndarray], tol: float, path: str | Path) -> Path:
    """Singular values of the column-normalised identification Jacobian, with the rank cut.

    Args:
        series: {label: singular values, descending} (e.g. one per case).
        tol: Relative threshold; values below ``tol * s_max`` count as zero (not identifiable).
        path: PNG to write.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for label, values in series.items():
        s = np.asarray(values, dtype=float)
        cut = tol * s[0]
        rank = int(np.sum(s > cut))
        floor = np.maximum(s, s[0] * 1e-18)  # exact zeros on a log axis
        ax.semilogy(
            np.arange(1, len(s) + 1), floor, marker="o", ms=4, label=f"{label}: rank {rank}"
        )
        ax.axhline(cut, color="grey", ls="--", lw=1)
    ax.axhline(np.nan, color="grey", ls="--", lw=1, label=f"rank cut: {tol:g} × largest")
    ax.set(
        title="identification Jacobian (column-normalised)",
        xlabel="index",
        ylabel="singular value",
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return _save(plt, fig, path)


def _scaled(names: list[str], values: dict[str, float]) -> np.ndarray:
    """Values [m] or [rad] of ``names`` in [mm] or [mrad] (NaN where missing)."""
    return np.array([values[n] * 1e3 if n in values else np.nan for n in names])


def parameter_estimates(
    rows: list[dict[str, Any]],
    path: str | Path,
) -> Path:
    """Identified parameter errors with ±1 standard-error bars, against the truth where known.

    Args:
        rows: One subplot row each: {"title": str, "names": [...], "units": {name: "m" | "rad"},
            "estimates": {label: {name: value}}, "standard_errors": {label: {name: value}}
            (optional), "truth": {name: value} or None, "truth_label": legend text of the
            truth (optional, default "truth")}. Values in [m] and [rad]; drawn in [mm] and
            [mrad].
        path: PNG to write.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(len(rows), 2, figsize=(13, 3.8 * len(rows)), squeeze=False)
    for row, spec in zip(axes, rows, strict=True):
        for ax, unit, label in zip(row, ("m", "rad"), ("[mm]", "[mrad]"), strict=True):
            names = [n for n in spec["names"] if spec["units"][n] == unit]
            _parameter_axis(ax, names, spec)
            ax.set(
                title=f"{spec['title']}: {'lengths' if unit == 'm' else 'angles'}",
                ylabel=f"error {label}",
            )
    return _save(plt, fig, path)


def _parameter_axis(ax: Any, names: list[str], spec: dict[str, Any]) -> None:
    x = np.arange(len(names))
    estimates = spec["estimates"]
    width = 0.8 / max(len(estimates), 1)
    for i, (label, values) in enumerate(estimates.items()):
        errors = (spec.get("standard_errors") or {}).get(label)
        yerr = _scaled(names, errors) if errors else None
        ax.errorbar(
            x + (i - (len(estimates) - 1) / 2) * width,
            _scaled(names, values),
            yerr=yerr,
            fmt="o",
            ms=4,
            capsize=3,
            color=COLOURS.get(label),
            label=label + (" ± 1 s.e." if yerr is not None else ""),
        )
    if spec.get("truth"):
        label = spec.get("truth_label", "truth")
        ax.plot(x, _scaled(names, spec["truth"]), "kx", ms=7, label=label)
    ax.axhline(0, color="grey", lw=0.8)
    ax.set_xticks(x, names, rotation=60, ha="right", fontsize=7)
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8)


def pose_errors(errors: dict[str, tuple], title: str, xlabel: str, path: str | Path) -> Path:
    """Position [mm] and orientation [mrad] error per configuration of each model (log scale).

    Args:
        errors: {label: (position errors [m], orientation errors [rad])}.
        title, xlabel: Axis texts.
        path: PNG to write.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    _error_axes(axes, errors, title, xlabel, str)
    return _save(plt, fig, path)


def model_selection(selection: dict, path: str | Path) -> Path:
    """Held-out score per error-model level (and prior), the pick highlighted (``auto``).

    Args:
        selection: The ``model_selection`` of a calibration.json record.
        path: PNG to write.
    """
    plt = _pyplot()
    rows = selection["rows"]
    labels = [row["label"] for row in rows]
    scores = [row["score_mm"] for row in rows]
    colours = ["tab:green" if label == selection["chosen"] else "tab:gray" for label in labels]
    fig, ax = plt.subplots(figsize=(max(5.0, 1.1 * len(rows)), 3.8))
    ax.bar(range(len(rows)), scores, color=colours)
    best = min(scores)
    ax.axhline(
        best * (1 + selection["tie_tolerance"]),
        color="k",
        lw=0.8,
        ls="--",
        label=f"lowest + {selection['tie_tolerance']:.0%} (ties)",
    )
    ax.set_xticks(
        range(len(rows)),
        [f"{lab}\n({r['n_estimated']})" for lab, r in zip(labels, rows, strict=True)],
        fontsize=8,
    )
    how = f"{selection['folds']}-fold CV" if selection["protocol"] == "cv" else "held-out files"
    unit = selection.get("unit", "mm")
    ax.set(ylabel=f"held-out score [{unit}]", title=f"error-model levels ({how}); green: chosen")
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    return _save(plt, fig, path)


def normalised_errors(values: dict[str, float | None], path: str | Path) -> Path:
    """(estimate - equivalent truth) / standard error of each parameter, with the ±2 band.

    Args:
        values: {parameter name: normalised error (dimensionless), None without a standard
            error (not drawn)}.
        path: PNG to write.
    """
    plt = _pyplot()
    names = list(values)
    z = np.array([np.nan if values[n] is None else values[n] for n in names], dtype=float)
    outside = np.abs(z) > 2
    fig, ax = plt.subplots(figsize=(max(6.0, 0.28 * len(names) + 2), 4))
    x = np.arange(len(names))
    ax.plot(x[~outside], z[~outside], "o", ms=5, color="tab:blue", label="|z| <= 2")
    ax.plot(x[outside], z[outside], "o", ms=5, color="tab:red", label="|z| > 2")
    for level in (-2, 2):
        ax.axhline(level, color="k", ls="--", lw=0.9)
    ax.axhline(0, color="grey", lw=0.8)
    finite = z[np.isfinite(z)]
    share = f"{np.mean(np.abs(finite) <= 2):.0%} within ±2" if len(finite) else "no standard errors"
    ax.set(
        title=f"(estimate - equivalent truth) / standard error ({share})",
        ylabel="normalised error [SE]",
    )
    ax.set_xticks(x, names, rotation=60, ha="right", fontsize=7)
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    return _save(plt, fig, path)


def plan_error_curve(curve: dict, path: str | Path, plan: dict | None = None) -> Path:
    """Predicted RMS pose error against N for planned and random sets (log scale).

    Args:
        curve: The ``error_curve`` of plan.json (:func:`pinocal.report.plan_curve.error_curve`).
        path: PNG to write.
        plan: plan.json, whose own planned and random predictions are marked at its N.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    units = (("position_rms_mm", "position [mm]"), ("orientation_rms_mrad", "orientation [mrad]"))
    styles = {"planned": ("tab:green", "o"), "random": ("tab:grey", "s")}
    for ax, (key, label) in zip(axes, units, strict=True):
        for kind, (colour, marker) in styles.items():
            ax.plot(curve["n"], curve[kind][key], marker=marker, color=colour, label=kind)
            if plan is not None:
                value = plan[kind]["predicted_pose_error"][key]
                ax.plot(plan["n_poses"], value, marker="*", ms=12, color=colour, ls="none")
        ax.set(
            xlabel="configurations N",
            ylabel=f"predicted RMS {label}",
            title=f"predicted {label.split()[0]} error ({curve['n_candidates']} candidates)",
        )
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(plt.matplotlib.ticker.ScalarFormatter())
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    return _save(plt, fig, path)
