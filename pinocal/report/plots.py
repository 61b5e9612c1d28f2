"""The figures of a calibration: SVG charts for the reports, PNG files for the demo's folder.

The report's figures (:func:`convergence_histories` ... :func:`plan_error_curve`, and the demo's
:func:`convergence_chart` and :func:`per_configuration_chart`) are inline SVG strings drawn by
:mod:`pinocal.report.charts`, so report.html is one self-contained file and costs milliseconds.
:func:`convergence` and :func:`per_configuration` write the demo's PNG files with matplotlib
(imported lazily, Agg backend: importing pinocal draws nothing).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pinocal.io import save_figure_atomic
from pinocal.report.charts import HLine, Panel, Series, figure

COLOURS = {
    "nominal": "tab:red",
    "pso": "tab:orange",
    "lm": "tab:blue",
    "pso+lm": "tab:green",
    "identified": "tab:blue",
    "true": "tab:green",
}
#: matplotlib's tab10 colours by name (the SVG charts use the same).
TAB = {
    "tab:blue": "#1f77b4",
    "tab:orange": "#ff7f0e",
    "tab:green": "#2ca02c",
    "tab:red": "#d62728",
    "tab:purple": "#9467bd",
    "tab:brown": "#8c564b",
    "tab:pink": "#e377c2",
    "tab:gray": "#7f7f7f",
    "tab:olive": "#bcbd22",
    "tab:cyan": "#17becf",
}
CYCLE = tuple(TAB.values())


def colour(label: str, index: int = 0) -> str:
    """CSS colour of a model or solver label (:data:`COLOURS`), else the index-th of tab10."""
    name = COLOURS.get(label)
    return TAB[name] if name else CYCLE[index % len(CYCLE)]


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# --- PNG files of the demo's folder (matplotlib) -------------------------------------------------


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
        ax.xaxis.set_major_locator(_whole_numbers())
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
        ax.xaxis.set_major_locator(_whole_numbers())  # configuration numbers: no 2.5, 7.5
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
        _error_axes(row, *_run_errors(run, which, view), _identified_label)
    return _save(plt, fig, path)


def _whole_numbers() -> Any:  # noqa: ANN401
    """matplotlib's tick locator of an axis of counts (configurations, iterations)."""
    from matplotlib.ticker import MaxNLocator

    return MaxNLocator(integer=True)


def _save(plt: Any, fig: Any, path: str | Path) -> Path:
    fig.tight_layout()
    out = save_figure_atomic(fig, path)
    plt.close(fig)
    return out


# --- SVG charts of the reports -------------------------------------------------------------------


def convergence_histories(histories: dict[str, Any], title: str) -> str:
    """Cost H [m²] per iteration of each solver (log scale), from plain histories."""
    series = tuple(
        Series(method, np.arange(len(h)), np.asarray(h, dtype=float), colour(method, i))
        for i, (method, h) in enumerate(histories.items())
    )
    panel = Panel(title, series, "iteration", "cost H [m²]", log_y=True)
    return figure([panel], f"{title}: cost per iteration", columns=1)


def convergence_chart(runs: list) -> str:
    """Paper Fig. 4: cost H per iteration for each case and solver of a demo (log scale)."""
    panels = []
    for run in runs:
        series = []
        for i, (method, result) in enumerate(run.results.items()):
            history = np.asarray(result.cost_history, dtype=float)
            marker = "o" if len(history) < 30 else ""
            label = f"{method} ({result.nit} it)"
            series.append(
                Series(label, np.arange(len(history)), history, colour(method, i), marker=marker)
            )
        title = f"{run.case.name}: {run.case.n_calibration} x {run.case.repetitions}"
        panels.append(Panel(title, tuple(series), "iteration", "cost H [m²]", log_y=True))
    return figure(panels, "cost per iteration of each case and solver")


def _error_panels(errors: dict[str, tuple], title: str, xlabel: str, label_of) -> list[Panel]:  # noqa: ANN001
    """Position [mm] and orientation [mrad] error per configuration, two log panels.

    Args:
        errors: {label: (position errors [m], orientation errors [rad])}.
        title, xlabel: Axis texts.
        label_of: Legend text of a label.
    """
    panels = []
    units = ("position error [mm]", "orientation error [mrad]")
    for component, unit in enumerate(units):
        series = []
        for i, (label, pair) in enumerate(errors.items()):
            values = np.asarray(pair[component], dtype=float) * 1e3
            x = np.arange(1, len(values) + 1)
            series.append(Series(label_of(label), x, values, colour(label, i), marker="o"))
        panels.append(Panel(title, tuple(series), xlabel, unit, log_y=True))
    return panels


def _run_errors(run: Any, which: str, view: str) -> tuple[dict, str, str]:
    """A demo case's errors per configuration (``calibration`` pairs or ``reference``
    configurations in ``view``), the panel's title and its x label."""
    errors = (
        run.calibration_errors
        if which == "calibration"
        else {k: v[view] for k, v in run.reference_errors.items()}
    )
    title = f"{run.case.name}, {which} configurations" + (
        "" if which == "calibration" else f" ({view})"
    )
    xlabel = "pair k, k+1" if which == "calibration" else "reference configuration"
    return errors, title, xlabel


def per_configuration_chart(runs: list, which: str, view: str = "absolute") -> str:
    """Paper Figs. 5-7 (SVG): position and orientation error per configuration of a demo.

    Args:
        runs: Case runs of :mod:`pinocal.workflows.demo`.
        which: ``calibration`` (relative errors of adjacent calibration pairs) or ``reference``
            (errors at the reference configurations in ``view``).
        view: View of the reference errors.
    """
    panels = []
    for run in runs:
        panels += _error_panels(*_run_errors(run, which, view), _identified_label)
    return figure(panels, f"errors per {which} configuration")


def pose_errors(errors: dict[str, tuple], title: str, xlabel: str) -> str:
    """Position [mm] and orientation [mrad] error per configuration of each model (log scale).

    Args:
        errors: {label: (position errors [m], orientation errors [rad])}.
        title, xlabel: Axis texts.
    """
    return figure(_error_panels(errors, title, xlabel, str), title)


def singular_values(series: dict[str, np.ndarray], tol: float) -> str:
    """Singular values of the column-normalised identification Jacobian, with the rank cut.

    Args:
        series: {label: singular values, descending} (e.g. one per case).
        tol: Relative threshold; values below ``tol * s_max`` count as zero (not identifiable).
    """
    drawn: list[Series] = []
    cuts: list[HLine] = []
    for i, (label, values) in enumerate(series.items()):
        s = np.asarray(values, dtype=float)
        rank = int(np.sum(s > tol * s[0]))
        floor = np.maximum(s, s[0] * 1e-18)  # exact zeros on a log axis
        drawn.append(
            Series(
                f"{label}: rank {rank}",
                np.arange(1, len(s) + 1),
                floor,
                CYCLE[i % len(CYCLE)],
                marker="o",
            )
        )
        cuts.append(HLine(tol * s[0], label="" if cuts else f"rank cut: {tol:g} × largest"))
    panel = Panel(
        "identification Jacobian (column-normalised)",
        tuple(drawn),
        "index",
        "singular value",
        log_y=True,
        hlines=tuple(cuts),
    )
    return figure([panel], "singular values of the identification Jacobian", columns=1, width=620)


def _scaled(names: list[str], values: dict[str, float]) -> np.ndarray:
    """Values [m] or [rad] of ``names`` in [mm] or [mrad] (NaN where missing)."""
    return np.array([values[n] * 1e3 if n in values else np.nan for n in names], dtype=float)


def parameter_estimates(rows: list[dict[str, Any]]) -> str:
    """Identified parameter errors with ±1 standard-error bars, against the truth where known.

    Args:
        rows: One row of two panels (lengths, angles) each: {"title": str, "names": [...],
            "units": {name: "m" | "rad"}, "estimates": {label: {name: value}},
            "standard_errors": {label: {name: value}} (optional), "truth": {name: value} or
            None, "truth_label": legend text of the truth (optional, default "truth")}. Values
            in [m] and [rad]; drawn in [mm] and [mrad].
    """
    panels = []
    for spec in rows:
        for unit, label in (("m", "[mm]"), ("rad", "[mrad]")):
            names = [n for n in spec["names"] if spec["units"][n] == unit]
            title = f"{spec['title']}: {'lengths' if unit == 'm' else 'angles'}"
            panels.append(_parameter_panel(names, spec, title, f"error {label}"))
    return figure(panels, "identified parameter errors")


def _parameter_panel(names: list[str], spec: dict[str, Any], title: str, ylabel: str) -> Panel:
    x = np.arange(len(names), dtype=float)
    estimates = spec["estimates"]
    width = 0.8 / max(len(estimates), 1)
    series = []
    for i, (label, values) in enumerate(estimates.items()):
        errors = (spec.get("standard_errors") or {}).get(label)
        yerr = _scaled(names, errors) if errors else None
        offset = (i - (len(estimates) - 1) / 2) * width
        text = label + (" ± 1 s.e." if yerr is not None else "")
        series.append(
            Series(
                text,
                x + offset,
                _scaled(names, values),
                colour(label, i),
                line=False,
                marker="o",
                yerr=yerr,
            )
        )
    if spec.get("truth"):
        series.append(
            Series(
                spec.get("truth_label", "truth"),
                x,
                _scaled(names, spec["truth"]),
                "black",
                line=False,
                marker="x",
            )
        )
    return Panel(
        title,
        tuple(series),
        "",
        ylabel,
        hlines=(HLine(0.0, dashed=False),),
        categories=tuple(names),
    )


def model_selection(selection: dict) -> str:
    """Held-out score per error-model level (and prior), the pick highlighted (``auto``).

    Args:
        selection: The ``model_selection`` of a calibration.json record.
    """
    rows = selection["rows"]
    scores = np.array([row["score_mm"] for row in rows], dtype=float)
    chosen = np.array([row["label"] == selection["chosen"] for row in rows])
    x = np.arange(len(rows), dtype=float)
    se = np.array([np.nan if r.get("score_se_mm") is None else r["score_se_mm"] for r in rows])
    yerr = None if np.all(np.isnan(se)) else np.nan_to_num(se)
    series = (
        Series("chosen", np.where(chosen, x, np.nan), scores, TAB["tab:green"], bar=True),
        Series("", np.where(chosen, np.nan, x), scores, TAB["tab:gray"], bar=True),
        Series("± 1 SE", x, scores, "black", marker="", yerr=yerr),
    )
    if selection.get("tie_tolerance") is not None:  # a record of the former fixed tie margin
        tie = HLine(
            np.nanmin(scores) * (1 + selection["tie_tolerance"]),
            "black",
            label=f"lowest + {selection['tie_tolerance']:.0%} (ties)",
        )
    else:
        tie = HLine(float(np.nanmin(scores)), "black", label="lowest score")
    how = {"cv": f"{selection['folds']}-fold CV", "loo": "leave-one-out"}.get(
        selection["protocol"], "held-out files"
    )
    unit = selection.get("unit", "mm")
    categories = tuple(f"{r['label']} ({r['n_estimated']})" for r in rows)
    panel = Panel(
        f"error-model levels ({how})",
        series,
        "level (parameters estimated)",
        f"held-out score [{unit}]",
        hlines=(tie,),
        categories=categories,
    )
    return figure([panel], "held-out score per error-model level", columns=1, width=620)


def normalised_errors(values: dict[str, float | None]) -> str:
    """(estimate - equivalent truth) / standard error of each parameter, with the ±2 band.

    Args:
        values: {parameter name: normalised error (dimensionless), None without a standard
            error (not drawn)}.
    """
    names = list(values)
    z = np.array([np.nan if values[n] is None else values[n] for n in names], dtype=float)
    x = np.arange(len(names), dtype=float)
    outside = np.abs(z) > 2
    finite = z[np.isfinite(z)]
    share = f"{np.mean(np.abs(finite) <= 2):.0%} within ±2" if len(finite) else "no standard errors"
    series = (
        Series("|z| <= 2", x, np.where(outside, np.nan, z), TAB["tab:blue"], False, "o"),
        Series("|z| > 2", x, np.where(outside, z, np.nan), TAB["tab:red"], False, "o"),
    )
    rules = (HLine(-2.0, "black"), HLine(2.0, "black"), HLine(0.0, dashed=False))
    panel = Panel(
        f"(estimate - equivalent truth) / standard error ({share})",
        series,
        "",
        "normalised error [SE]",
        hlines=rules,
        categories=tuple(names),
    )
    width = max(620.0, 11.0 * len(names) + 120)
    return figure([panel], "normalised parameter errors", columns=1, width=width)


def plan_error_curve(curve: dict, plan: dict | None = None) -> str:
    """Predicted RMS pose error against N for planned and random sets (log scale).

    Args:
        curve: The ``error_curve`` of plan.json (:func:`pinocal.report.plan_curve.error_curve`).
        plan: plan.json, whose own planned and random predictions are marked (stars) at its N.
    """
    units = (("position_rms_mm", "position [mm]"), ("orientation_rms_mrad", "orientation [mrad]"))
    styles = {"planned": (TAB["tab:green"], "o"), "random": (TAB["tab:gray"], "s")}
    panels = []
    for key, label in units:
        series = []
        for kind, (hue, marker) in styles.items():
            series.append(Series(kind, curve["n"], curve[kind][key], hue, marker=marker))
            if plan is not None:
                value = plan[kind]["predicted_pose_error"][key]
                series.append(Series("", [plan["n_poses"]], [value], hue, False, "*"))
        title = f"predicted {label.split()[0]} error ({curve['n_candidates']} candidates)"
        panels.append(
            Panel(title, tuple(series), "configurations N", f"predicted RMS {label}", log_y=True)
        )
    return figure(panels, "predicted RMS pose error against the number of configurations")
