"""Matplotlib figures of a calibration (imported lazily: importing pinocal draws nothing)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pinocal.io import save_figure_atomic

COLOURS = {"nominal": "tab:red", "pso": "tab:orange", "lm": "tab:blue", "pso+lm": "tab:green"}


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
    fig.tight_layout()
    out = save_figure_atomic(fig, path)
    plt.close(fig)
    return out


def per_configuration(runs: list, which: str, path: str | Path, view: str = "absolute") -> Path:
    """Paper Figs. 5-7: position and orientation error per configuration, before and after.

    Args:
        runs: Case runs of :mod:`pinocal.demo`.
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
        for ax, component, unit in zip(
            row, (0, 1), ("position error [mm]", "orientation error [mrad]"), strict=True
        ):
            for label, pair in errors.items():
                values = np.asarray(pair[component]) * 1e3
                ax.plot(
                    np.arange(1, len(values) + 1),
                    values,
                    marker="o",
                    ms=3,
                    label=label if label == "nominal" else f"identified ({label})",
                    color=COLOURS.get(label),
                )
            ax.set(
                title=f"{run.case.name}, {which} configurations"
                + ("" if which == "calibration" else f" ({view})"),
                xlabel="pair k, k+1" if which == "calibration" else "reference configuration",
                ylabel=unit,
            )
            ax.set_yscale("log")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
    fig.tight_layout()
    out = save_figure_atomic(fig, path)
    plt.close(fig)
    return out
