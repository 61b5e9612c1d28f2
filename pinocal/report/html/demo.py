"""report.html of ``pinocal demo``: the paper's two cases, solver by solver."""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from pinocal.io import write_text_atomic
from pinocal.report.html.pieces import (
    STATS_HEAD,
    VIEWS_TEXT,
    figure,
    identifiability_section,
    page,
    parameter_rows,
    stats_rows,
    table,
)


def demo_figures(results: dict, runs: list) -> list[tuple[str, str]]:
    """The demo report's figures, each drawn once: (inline SVG, caption) of each."""
    from pinocal.model.error_models import space_arm_error_model
    from pinocal.report import plots

    cases = results["cases"]
    series = {c["name"]: np.asarray(c["singular_values"]) for c in cases}
    units = dict(zip(space_arm_error_model().names, space_arm_error_model().units, strict=True))
    rows = [
        {
            "title": c["name"],
            "names": c["identified"],
            "units": units,
            "estimates": {m: s["parameters"] for m, s in c["solvers"].items()},
            "standard_errors": {
                m: s["standard_errors"] for m, s in c["solvers"].items() if "standard_errors" in s
            },
            "truth": c["true_errors"],
        }
        for c in cases
    ]
    figures = []
    if runs:
        figures += [
            (
                plots.convergence_chart(runs),
                "Cost H per iteration for each case and solver (paper Fig. 4).",
            ),
            (
                plots.per_configuration_chart(runs, "calibration"),
                "Relative errors of adjacent calibration pairs, before/after.",
            ),
            (
                plots.per_configuration_chart(runs, "reference"),
                "Errors at the reference configurations, absolute view.",
            ),
            (
                plots.per_configuration_chart(runs, "reference", "aligned"),
                "Errors at the reference configurations, aligned view.",
            ),
        ]
    return figures + [
        (
            plots.singular_values(series, cases[0]["rank_tol"]),
            "Singular values of the identification Jacobian and rank cut.",
        ),
        (
            plots.parameter_estimates(rows),
            "Identified parameter errors against the injected truth.",
        ),
    ]


def demo_report(results: dict, figures: list[tuple[str, str]], scene: str | None) -> str:
    """The report of a demo's results.json."""
    from pinocal.model.error_models import space_arm_error_model

    model = space_arm_error_model()
    units = dict(zip(model.names, model.units, strict=True))
    sections = [
        "<h2>Setup</h2>",
        "<p>Embedded space arm, D-H/Hayati error model with "
        f"{model.size} parameters, injected errors of the paper scenario, seed "
        f"{results['seed']}. Camera on the last link observes a 4-hole plate; the unknown plate "
        "pose cancels in relative poses of adjacent configurations (paper Eq. 20).</p>",
        table(
            [
                "case",
                "calibration configurations",
                "repetitions",
                "reference configurations",
                "formulation",
                "k_w [m²/rad²]",
            ],
            [
                [
                    c["name"],
                    c["n_calibration"],
                    c["repetitions"],
                    c["n_reference"],
                    c["formulation"],
                    c["k_w"],
                ]
                for c in results["cases"]
            ],
        ),
    ]
    if scene:
        sections.append(
            f'<p>3-D view: <a href="{html.escape(scene)}">{html.escape(scene)}</a> '
            "(self-contained Meshcat page, works offline).</p>"
        )
    for i, c in enumerate(results["cases"]):
        reasons = c.get("dropped_reasons", {})
        sections += [
            f"<h2>Case {html.escape(c['name'])}</h2>",
            "<h3>Identifiability</h3>",
            identifiability_section(
                model.size,
                c["identified"],
                {n: reasons.get(n, "not identifiable") for n in c["unidentifiable"]},
                c.get("rank_tol"),
            ),
            "<h3>Errors at the reference configurations</h3>",
            *([VIEWS_TEXT] if i == 0 else []),
            table(
                STATS_HEAD,
                [row for m, s in c["solvers"].items() for row in stats_rows(m, s["reference"])],
            ),
            "<h3>Solvers</h3>",
            table(
                [
                    "solver",
                    "success",
                    "iterations",
                    "cost evaluations",
                    "time [s]",
                    "initial cost H [m²]",
                    "final cost H [m²]",
                ],
                [
                    [
                        m,
                        s["success"],
                        s["nit"],
                        s["nfev"],
                        s["time_s"],
                        f"{s['cost_initial']:.4g}",
                        f"{s['cost']:.4g}",
                    ]
                    for m, s in c["solvers"].items()
                ],
            ),
            *(
                [
                    f"<p>PSO's time leaves out its untimed one-iteration warm-up "
                    f"({c['solvers']['pso']['warm_up_s']:.3g} s: numba compiling or loading "
                    "its kernels).</p>"
                ]
                if "warm_up_s" in c["solvers"].get("pso", {})
                else []
            ),
            "<h3>Identified parameters</h3>",
            *(
                [
                    "<p>The dropped theta1 and d1 are a pure base motion (gauge), so the truth of "
                    "the identified parameters is also their equivalent truth.</p>"
                ]
                if set(c["unidentifiable"]) <= {"theta1", "d1"}
                else []
            ),
            table(
                ["parameter", "unit", "truth", *c["solvers"]],
                parameter_rows(
                    c["identified"],
                    units,
                    {m: s["parameters"] for m, s in c["solvers"].items()},
                    {m: s.get("standard_errors", {}) for m, s in c["solvers"].items()},
                    c["true_errors"],
                ),
            ),
        ]
    sections += ["<h2>Figures</h2>"] + [figure(svg, cap) for svg, cap in figures]
    return page("pinocal demo: self-calibration of the space arm", sections)


def write_demo_report(out: str | Path, results: dict, runs: list, scene: str | None = None) -> Path:
    """Write ``out/report.html``, one self-contained file with its figures inline.

    Args:
        out: The demo's output folder.
        results: The results.json content.
        runs: The case runs (their histories and per-configuration errors are drawn; an empty
            list leaves those figures out).
        scene: The scene page's file name beside the report, linked if given.
    """
    out = Path(out)
    figures = demo_figures(results, runs)
    return write_text_atomic(out / "report.html", demo_report(results, figures, scene))
