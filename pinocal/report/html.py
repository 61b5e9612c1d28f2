"""report.html: what a person reads after ``pinocal demo`` or ``pinocal calibrate``.

The report states the setup, the identifiability account (what was dropped and why), the tables of
SPEC section 3 (max / RMS / mean of position [mm] and orientation [mrad] errors, nominal against
identified, in the absolute, aligned and relative views) and links the PNG figures written beside
it in the same folder.
"""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any

import numpy as np

from pinocal.io import write_text_atomic

VIEWS = ("absolute", "aligned", "relative")
STATS = ("max", "rms", "mean")
#: Reference configurations drawn for a simulated ``calibrate`` report (fixed seed).
N_REFERENCE, REFERENCE_SEED = 20, 0


# --- HTML pieces --------------------------------------------------------------------------------


def table(head: list[str], rows: list[list[Any]]) -> str:
    """An HTML table; floats are printed with 3 decimals."""

    def cell(value: Any) -> str:
        text = f"{value:.3f}" if isinstance(value, float) else str(value)
        return html.escape(text)

    lines = ["<table>", "<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"]

    def td(value: Any) -> str:
        numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
        return f"<td>{cell(value)}</td>" if numeric else f'<td class="t">{cell(value)}</td>'

    lines += ["<tr>" + "".join(td(v) for v in row) + "</tr>" for row in rows]
    return "\n".join(lines + ["</table>"])


def figure(filename: str, caption: str) -> str:
    """An image linked from the report's folder, with its caption."""
    name = html.escape(filename)
    return (
        f'<figure><a href="{name}"><img src="{name}" alt="{html.escape(caption)}"></a>'
        f"<figcaption>{html.escape(caption)}</figcaption></figure>"
    )


def page(title: str, sections: list[str]) -> str:
    """The whole document."""
    return _PAGE.format(title=html.escape(title), body="\n".join(sections))


_PAGE = """<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ font: 15px/1.45 sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em; }}
table {{ border-collapse: collapse; margin: 0.6em 0 1.2em; font-size: 13px; }}
th, td {{ border: 1px solid #ccc; padding: 2px 7px; text-align: right; }}
th {{ background: #f0f2f5; }} td.t, th:first-child {{ text-align: left; }}
img {{ max-width: 100%; }} figure {{ margin: 1em 0; }} figcaption {{ color: #555; }}
code {{ background: #f3f3f3; padding: 0 3px; }}
</style></head>
<body>
<h1>{title}</h1>
{body}
</body></html>
"""


def stats_rows(
    label: str, reference: dict[str, dict[str, dict[str, float]]], views: tuple[str, ...] = VIEWS
) -> list[list[Any]]:
    """Rows (view, model, 6 figures) of {model: {view: ErrorStats dict}}."""
    rows = []
    for view in views:
        for model, by_view in reference.items():
            if view not in by_view:
                continue
            s = by_view[view]
            rows.append(
                [label, view, model]
                + [s.get(f"position_{k}_mm", "–") for k in STATS]
                + [s.get(f"orientation_{k}_mrad", "–") for k in STATS]
            )
    return rows


STATS_HEAD = [
    "solver",
    "view",
    "model",
    "pos max [mm]",
    "pos RMS [mm]",
    "pos mean [mm]",
    "ori max [mrad]",
    "ori RMS [mrad]",
    "ori mean [mrad]",
]


def identifiability_section(
    n_total: int, identified: list[str], dropped: dict[str, str], rank_tol: float | None
) -> str:
    """How many parameters the data identify, and why each dropped one is not."""
    tol = f", relative pivot threshold {rank_tol:g}" if rank_tol is not None else ""
    rows = [[name, reason] for name, reason in dropped.items()]
    return (
        f"<p>{len(identified)} of {n_total} parameters are identifiable (numerical rank "
        f"{len(identified)}{tol}, QR with column pivoting of the column-normalised residual "
        "Jacobian). The others are fixed at their nominal value:</p>"
        + table(["dropped parameter", "reason"], rows)
    )


def parameter_rows(
    names: list[str],
    units: dict[str, str],
    estimates: dict[str, dict[str, float]],
    errors: dict[str, dict[str, float]],
    truth: dict[str, float] | None,
) -> list[list[Any]]:
    """One row per parameter: unit, truth, each estimate (± standard error) in mm / mrad."""
    rows = []
    for name in names:
        unit = "mm" if units[name] == "m" else "mrad"
        row: list[Any] = [name, unit]
        if truth is not None:
            row.append(1e3 * truth.get(name, 0.0))
        for label, values in estimates.items():
            se = errors.get(label, {}).get(name)
            value = 1e3 * values[name]
            row.append(f"{value:.3f} ± {1e3 * se:.3f}" if se is not None else value)
        rows.append(row)
    return rows


# --- demo ---------------------------------------------------------------------------------------


def demo_figures(results: dict, runs: list, out: Path) -> list[tuple[str, str]]:
    """The demo's extra figures (singular values, parameters); returns (file, caption) of all."""
    from pinocal.model.error_models import space_arm_error_model
    from pinocal.report import plots

    cases = results["cases"]
    series = {c["name"]: np.asarray(c["singular_values"]) for c in cases}
    plots.singular_values(series, cases[0]["rank_tol"], out / "singular_values.png")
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
    plots.parameter_estimates(rows, out / "parameters.png")
    return [
        ("convergence.png", "Cost H per iteration for each case and solver (paper Fig. 4)."),
        ("calibration_errors.png", "Relative errors of adjacent calibration pairs, before/after."),
        ("reference_errors.png", "Errors at the reference configurations, absolute view."),
        ("reference_errors_aligned.png", "Errors at the reference configurations, aligned view."),
        ("singular_values.png", "Singular values of the identification Jacobian and rank cut."),
        ("parameters.png", "Identified parameter errors against the injected truth."),
    ]


def demo_report(results: dict, figures: list[tuple[str, str]], scene: str | None) -> str:
    """The report of a demo's results.json."""
    from pinocal.model.error_models import space_arm_error_model

    model = space_arm_error_model()
    units = dict(zip(model.names, model.units, strict=True))
    sections = [
        "<h2>Setup</h2>",
        "<p>Embedded space arm (SPEC section 2), D-H/Hayati error model with "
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
    for c in results["cases"]:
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
            "<h3>Errors at the reference configurations (SPEC section 3)</h3>",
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
            "<h3>Identified parameters</h3>",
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
    sections += ["<h2>Figures</h2>"] + [figure(f, cap) for f, cap in figures]
    return page("pinocal demo: self-calibration of the space arm", sections)


def write_demo_report(out: str | Path, results: dict, runs: list, scene: str | None = None) -> Path:
    """Write the demo's extra figures and ``out/report.html``."""
    out = Path(out)
    figures = demo_figures(results, runs, out)
    return write_text_atomic(out / "report.html", demo_report(results, figures, scene))


# --- calibrate ----------------------------------------------------------------------------------


def reference_errors(record: dict) -> tuple[dict, dict] | None:
    """With a known truth: per-pose errors and SPEC section 3 stats at random references.

    Returns ({model: {view: (position [m], orientation [rad])}}, {model: {view: stats}}), or None
    without ``true_parameters``.
    """
    from pinocal.report.validation import ErrorStats, models_view_errors
    from pinocal.report.viewer import error_model_of
    from pinocal.simulation.camera import sample_reference_configurations

    if not record.get("true_parameters"):
        return None
    model = error_model_of(record)
    p_true = model.vector(record["true_parameters"])
    p = model.vector(record["parameters"])
    free = tuple(model.names.index(n) for n in record["identified"])
    rng = np.random.default_rng(REFERENCE_SEED)
    qs = sample_reference_configurations(model.robot, N_REFERENCE, rng)
    errors = models_view_errors(
        model, p_true, {"nominal": model.zeros(), "identified": p}, qs, free
    )
    stats = {
        label: {view: ErrorStats.of(*pair).as_dict() for view, pair in by_view.items()}
        for label, by_view in errors.items()
    }
    return errors, stats


def calibration_figures(record: dict, out: Path, errors: dict | None) -> list[tuple[str, str]]:
    """Figures of a calibration.json record; returns (file, caption) of each."""
    from pinocal.report import plots
    from pinocal.report.viewer import error_model_of

    method = record.get("method", "solver")
    figures = []
    history = record.get("fit", {}).get("cost_history")
    if history:
        plots.convergence_histories({method: history}, "convergence", out / "convergence.png")
        figures.append(("convergence.png", f"Cost H per iteration ({method})."))
    if record.get("singular_values"):
        plots.singular_values(
            {"calibration": np.asarray(record["singular_values"])},
            record.get("rank_tol", 1e-6),
            out / "singular_values.png",
        )
        figures.append(("singular_values.png", "Singular values of the identification Jacobian."))
    model = error_model_of(record)
    row = {
        "title": record["robot"].get("name", "robot"),
        "names": record["identified"],
        "units": dict(zip(model.names, model.units, strict=True)),
        "estimates": {method: record["parameters"]},
        "standard_errors": {method: record.get("standard_errors") or {}},
        "truth": record.get("true_parameters"),
    }
    plots.parameter_estimates([row], out / "parameters.png")
    figures.append(("parameters.png", "Identified parameter errors (± 1 standard error)."))
    if errors is not None:
        for view in ("absolute", "aligned"):
            plots.pose_errors(
                {label: by_view[view] for label, by_view in errors.items()},
                f"reference configurations ({view})",
                "reference configuration",
                out / f"reference_errors_{view}.png",
            )
            figures.append(
                (
                    f"reference_errors_{view}.png",
                    f"Errors at {N_REFERENCE} random reference configurations, {view}.",
                )
            )
    return figures


def calibration_report(record: dict, figures: list[tuple[str, str]], stats: dict | None) -> str:
    """The report of a calibration.json record."""
    from pinocal.report.viewer import error_model_of

    model = error_model_of(record)
    units = dict(zip(model.names, model.units, strict=True))
    robot = record["robot"]
    truth = record.get("true_parameters")
    sections = [
        "<h2>Setup</h2>",
        table(
            ["item", "value"],
            [
                ["robot", robot.get("name", "")],
                ["URDF", robot.get("urdf", "")],
                ["camera frame", robot.get("camera_frame", "")],
                [
                    "error model",
                    f"{record.get('error_model', 'generic')} ({model.size} parameters)",
                ],
                ["formulation", record.get("formulation", "")],
                ["method", record.get("method", "")],
                ["calibration configurations", len(record["calibration_qs"])],
                ["measurements", record.get("n_measurements", "")],
                ["converged", f"{record.get('success', '')} ({record.get('message', '')})"],
            ],
        ),
        "<h2>Identifiability</h2>",
        identifiability_section(
            model.size, record["identified"], record.get("dropped", {}), record.get("rank_tol")
        ),
    ]
    residuals = record.get("fit", {}).get("residuals")
    if residuals:
        sections += [
            "<h2>Fit residuals at the calibration configurations</h2>",
            table(
                STATS_HEAD,
                stats_rows(
                    record.get("method", "fit"),
                    {k: {"residuals": v} for k, v in residuals.items()},
                    ("residuals",),
                ),
            ),
        ]
    held = record.get("validation")
    if held:
        sensor = {k: {"sensor": held[k]} for k in ("nominal", "calibrated")}
        sections += [
            "<h2>Held-out configurations (in the sensor's frame, fixed frames from the fit)</h2>",
            table(STATS_HEAD, stats_rows("held-out", sensor, ("sensor",))),
        ]
        if "relative" in held:
            relative = {k: {"relative": v} for k, v in held["relative"].items()}
            sections += [
                "<h2>Held-out configurations (relative poses, all pairs)</h2>",
                table(STATS_HEAD, stats_rows("held-out", relative)),
            ]
    if stats is not None:
        sections += [
            f"<h2>Errors against the truth at {N_REFERENCE} random reference "
            "configurations (SPEC section 3)</h2>",
            table(STATS_HEAD, stats_rows(record.get("method", ""), stats)),
        ]
    estimates = {record.get("method", "identified"): record["parameters"]}
    sections += [
        "<h2>Identified parameters</h2>",
        table(
            ["parameter", "unit", *(["truth"] if truth else []), *estimates],
            parameter_rows(
                record["identified"],
                units,
                estimates,
                {k: record.get("standard_errors") or {} for k in estimates},
                truth,
            ),
        ),
        "<p>3-D view: <code>pinocal view DIR --static scene.html</code>.</p>",
        "<h2>Figures</h2>",
        *[figure(f, cap) for f, cap in figures],
    ]
    return page(f"pinocal calibrate: {robot.get('name', '')}", sections)


def write_calibration_report(out: str | Path) -> Path:
    """Write the figures and ``report.html`` of a ``pinocal calibrate`` folder."""
    out = Path(out)
    record = json.loads((out / "calibration.json").read_text())
    reference = reference_errors(record)
    errors, stats = reference if reference is not None else (None, None)
    figures = calibration_figures(record, out, errors)
    return write_text_atomic(out / "report.html", calibration_report(record, figures, stats))
