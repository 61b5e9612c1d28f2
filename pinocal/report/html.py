"""report.html: what a person reads after ``pinocal demo`` or ``pinocal calibrate``.

The report states the setup, the identifiability account (what was dropped and why), tables of
the max / RMS / mean position [mm] and orientation [mrad] errors, nominal against identified, in
the absolute, aligned and relative views (:data:`VIEWS_TEXT`), the estimates against the
equivalent truth when the truth is known (:mod:`pinocal.report.truth`), and its figures.

Each report is one self-contained file: the figures are inline SVG (:mod:`pinocal.report.plots`),
drawn once each and only when shown; a PNG already in the folder (the demo's) is embedded as a
``data:`` URI. Table cells show yes / no for booleans and – for missing values, never a Python
``True`` or ``None``.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path
from typing import Any

import numpy as np

from pinocal.io import write_text_atomic
from pinocal.report.labels import sensor_stats_table

VIEWS = ("absolute", "aligned", "relative")
STATS = ("max", "rms", "mean")
#: The three views, in words; the report shows it once, under the heading of the table that
#: first lists all three.
VIEWS_TEXT = (
    "<p>Errors of the measured frame's pose are shown in three views. <b>absolute</b>: its "
    "pose in the robot base, with the parameters the data cannot identify (such as the base "
    "offset) left at nominal; it includes what no calibration of this kind can correct. "
    "<b>aligned</b>: against the truth expressed in the identified parameters (the "
    "<i>equivalent truth</i>: same poses, unidentifiable combinations moved into the identified "
    "ones); this is what the calibration achieved. <b>relative</b>: the relative pose between "
    "every pair of configurations, which needs no base at all.</p>"
)
#: The relative view alone (held-out data have no truth to align with).
RELATIVE_TEXT = (
    "<p>The relative pose between every pair of held-out configurations, predicted by each model "
    "against measured: it needs neither the base nor the fixed frame, so it shows the arm's own "
    "kinematic error.</p>"
)


# --- HTML pieces --------------------------------------------------------------------------------


def text_of(value: Any) -> str:
    """What a person reads for a value: floats with 3 decimals, yes / no, – for None."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if value is None:
        return "–"
    return f"{value:.3f}" if isinstance(value, float) else str(value)


def table(head: list[str], rows: list[list[Any]]) -> str:
    """An HTML table (cells as :func:`text_of`, escaped)."""

    def cell(value: Any) -> str:
        return html.escape(text_of(value))

    lines = ["<table>", "<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"]

    def td(value: Any) -> str:
        numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
        return f"<td>{cell(value)}</td>" if numeric else f'<td class="t">{cell(value)}</td>'

    lines += ["<tr>" + "".join(td(v) for v in row) + "</tr>" for row in rows]
    return "\n".join(lines + ["</table>"])


def figure(svg: str, caption: str) -> str:
    """An inline SVG figure (:mod:`pinocal.report.charts`) with its caption."""
    return f"<figure>{svg}<figcaption>{html.escape(caption)}</figcaption></figure>"


def png_figure(path: Path, caption: str) -> str:
    """A PNG file embedded as a ``data:`` URI (the page needs nothing beside it)."""
    data = base64.b64encode(path.read_bytes()).decode()
    return (
        f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(caption)}">'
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
img, svg {{ max-width: 100%; height: auto; }}
figure {{ margin: 1em 0; }} figcaption {{ color: #555; }}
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


#: How a parameter unit is shown: (label, factor from SI); m and rad as mm and mrad, a joint
#: compliance in micro-units per N m (per N).
DISPLAY_UNITS = {
    "m": ("mm", 1e3),
    "rad": ("mrad", 1e3),
    "rad/(N m)": ("µrad/(N m)", 1e6),
    "m/N": ("µm/N", 1e6),
}


def display_unit(unit: str) -> tuple[str, float]:
    """(label, factor) of a parameter unit in the report (:data:`DISPLAY_UNITS`)."""
    return DISPLAY_UNITS.get(unit, ("mrad", 1e3))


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
        unit, k = display_unit(units[name])
        row: list[Any] = [name, unit]
        if truth is not None:
            row.append(k * truth.get(name, 0.0))
        for label, values in estimates.items():
            se = errors.get(label, {}).get(name)
            value = k * values[name]
            row.append(f"{value:.3f} ± {k * se:.3f}" if se is not None else value)
        rows.append(row)
    return rows


# --- demo ---------------------------------------------------------------------------------------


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


# --- calibrate ----------------------------------------------------------------------------------


def truth_of(record: dict, model: Any) -> dict | None:
    """The record's ``truth_comparison``, computed here for records written before it existed.

    None without ``true_parameters``.
    """
    from pinocal.report.truth import record_truth_comparison

    if not record.get("true_parameters"):
        return None
    if record.get("truth_comparison"):
        return record["truth_comparison"]
    return record_truth_comparison(model, record, record["true_parameters"])


def calibration_figures(record: dict, model: Any, comparison: dict | None) -> list[tuple[str, str]]:
    """Figures of a calibration.json record, each drawn once: (inline SVG, caption) of each."""
    from pinocal.report import plots
    from pinocal.report.truth import per_configuration_arrays

    method = record.get("method", "solver")
    figures = []
    history = record.get("fit", {}).get("cost_history")
    if history:
        svg = plots.convergence_histories({method: history}, "convergence")
        figures.append((svg, f"Cost H per iteration ({method})."))
    if record.get("singular_values"):
        svg = plots.singular_values(
            {"calibration": np.asarray(record["singular_values"])}, record.get("rank_tol", 1e-6)
        )
        figures.append((svg, "Singular values of the identification Jacobian."))
    if record.get("model_selection"):
        svg = plots.model_selection(record["model_selection"])
        figures.append((svg, "Held-out score per error-model level; green: the level chosen."))
    equivalent = None
    if comparison is not None:
        equivalent = {r["name"]: r["equivalent_truth"] for r in comparison["parameters"]}
    row = {
        "title": record["robot"].get("name", "robot"),
        "names": record["identified"],
        "units": dict(zip(model.names, model.units, strict=True)),
        "estimates": {method: record["parameters"]},
        "standard_errors": {method: record.get("standard_errors") or {}},
        "truth": equivalent,
        "truth_label": "equivalent truth",
    }
    caption = "Identified parameter errors (± 1 standard error)"
    caption += ", against the equivalent truth." if equivalent else "."
    figures.append((plots.parameter_estimates([row]), caption))
    if comparison is None:
        return figures
    svg = plots.normalised_errors(
        {r["name"]: r["normalised_error"] for r in comparison["parameters"]}
    )
    figures.append(
        (
            svg,
            "(estimate - equivalent truth) / standard error per parameter; about 95 % should "
            "fall within ±2 if the standard errors are right.",
        )
    )
    errors = per_configuration_arrays(comparison)
    n = comparison["reference"]["n_configurations"]
    for view in ("absolute", "aligned"):
        svg = plots.pose_errors(
            {label: by_view[view] for label, by_view in errors.items()},
            f"reference configurations ({view})",
            "reference configuration",
        )
        figures.append((svg, f"Errors at {n} random reference configurations, {view} view."))
    return figures


def fit_quality_sections(record: dict) -> list[str]:
    """The goodness of fit and every measurement the robust loss down-weighted."""
    sections = []
    g = record.get("goodness_of_fit")
    if g:
        estimated = g.get("estimated_noise") or {}
        rows = [
            ["residual / assumed noise", g["residual_scale"]],
            ["chi2 (degrees of freedom)", f"{g['chi2']:.4g} ({g['dof']})"],
            ["p-value", f"{g['p_value']:.3g}"],
            ["passed (not p < 1e-6 with residual > 3x noise)", g["passed"]],  # yes / no
            ["assumed noise", _noise_text(g["assumed_noise"], record)],
        ]
        if estimated:
            rows += [
                ["noise from the repetitions", _noise_text(estimated, record)],
                ["residual / estimated noise", g["estimated_residual_scale"]],
            ]
        sections += ["<h2>Goodness of fit</h2>", table(["item", "value"], rows)]
    robust = record.get("robust")
    if robust and robust.get("loss") != "off":
        down = robust.get("downweighted", [])
        sections.append(
            f"<h2>Down-weighted measurements ({robust['loss']} loss, threshold "
            f"{robust['threshold_noise_units']:g} noise units): {len(down)}</h2>"
        )
        if down:
            rows = [
                [
                    " & ".join(map(str, d["configurations"])),
                    d["noise_units"],
                    d["weight"],
                    d["reason"],
                ]
                for d in down
            ]
            sections.append(table(["pose id", "noise units", "weight", "why"], rows))
    return sections


def _converged_text(record: dict) -> str:
    """ "yes" / "no" (or "not recorded") and the solver's message."""
    success = record.get("success")
    text = "not recorded" if success is None else text_of(bool(success))
    message = record.get("message")
    return f"{text} ({message})" if message else text


def _noise_text(noise: dict, record: dict) -> str:
    """A noise record in the kind's units (px; mm for marker positions; mm, deg for poses)."""
    from pinocal.observations.words import noise_words

    if "sigma_px" in noise:  # pixels
        return f"{noise['sigma_px']:.3g} px"
    kind = record.get("observation", "target-in-camera")
    return noise_words(noise["sigma_position_mm"], noise.get("sigma_angle_deg"), kind, ".3g")


def calibration_report(
    record: dict, figures: list[tuple[str, str]], model: Any, comparison: dict | None
) -> str:
    """The report of a calibration.json record (``comparison``: its truth comparison, or None)."""
    from pinocal.observations.words import formulation_words, solver_words
    from pinocal.report.labels import fitted_label, record_words

    units = dict(zip(model.names, model.units, strict=True))
    robot, w = record["robot"], record_words(record)
    kind = record.get("observation", "target-in-camera")
    sections = [
        "<h2>Setup</h2>",
        table(
            ["item", "value"],
            [
                ["robot", robot.get("name", "")],
                ["URDF", robot.get("urdf", "")],
                ["observation", f"{w.measured} ({kind})"],
                [w.measured_frame, robot.get("camera_frame", "")],
                ["error model", f"{fitted_label(record)} ({model.size} parameters)"],
                ["formulation", formulation_words(record.get("formulation", "plate"), kind)],
                ["solver", solver_words(record.get("method", ""))],
                ["calibration configurations", len(record["calibration_qs"])],
                ["measurements", record.get("n_measurements", "")],
                ["converged", _converged_text(record)],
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
            f"<h2>Fit residuals at the calibration configurations ({html.escape(w.measured)})</h2>",
            table(*sensor_stats_table(record.get("method", "fit"), residuals, "residuals")),
        ]
    sections += fit_quality_sections(record)
    held = record.get("validation")
    if held:
        sensor = {k: held[k] for k in ("nominal", "calibrated")}
        sections += [
            f"<h2>Held-out configurations ({html.escape(w.measured)}, fixed frames from the "
            "fit)</h2>",
            table(*sensor_stats_table("held-out", sensor, "sensor")),
        ]
        if "relative" in held:
            relative = {k: {"relative": v} for k, v in held["relative"].items()}
            sections += [
                "<h2>Held-out configurations (relative poses, all pairs)</h2>",
                RELATIVE_TEXT,
                table(STATS_HEAD, stats_rows("held-out", relative)),
            ]
    sections += selection_section(record.get("model_selection"), fitted_label(record))
    sections += compliance_section(record.get("compliance"))
    sections += significance_section(record.get("parameter_table"))
    if comparison is not None:
        n = comparison["reference"]["n_configurations"]
        sections += [
            f"<h2>Errors against the truth at {n} random reference configurations</h2>",
            VIEWS_TEXT,
            table(STATS_HEAD, stats_rows(record.get("method", ""), comparison["errors"])),
        ]
    sections.append("<h2>Identified parameters</h2>")
    if comparison is not None:
        sections += [EQUIVALENT_TEXT, truth_table(comparison["parameters"])]
    else:
        estimates = {record.get("method", "identified"): record["parameters"]}
        sections.append(
            table(
                ["parameter", "unit", *estimates],
                parameter_rows(
                    record["identified"],
                    units,
                    estimates,
                    {k: record.get("standard_errors") or {} for k in estimates},
                    None,
                ),
            )
        )
    sections += [
        "<h2>3-D view</h2>",
        "<p><code>pinocal view DIR --static scene.html</code> (DIR: this folder) writes a "
        "self-contained Meshcat page of the arm at each calibration configuration, with the "
        "errors as arrows; <code>pinocal view DIR</code> serves it live.</p>",
        "<h2>Figures</h2>",
        *[figure(svg, cap) for svg, cap in figures],
    ]
    return page(f"pinocal calibrate: {robot.get('name', '')}", sections)


def selection_section(selection: dict | None, fitted: str | None = None) -> list[str]:
    """The ladder: held-out errors of each error-model level (and prior), and the pick.

    ``fitted``: the label of the model the fit used (the table's pick if None). A fitted model
    that is not the pick (``--error-model`` given) is marked "(fitted)", and the table is then
    for information.
    """
    if not selection:
        return []
    how = {
        "cv": f"{selection['folds']}-fold cross-validation",
        "validate": "held-out files",
        "loo": "leave-one-configuration-out",
    }.get(selection.get("protocol", ""), "held-out files")
    fitted = selection["chosen"] if fitted is None else fitted
    mark = " (chosen)" if fitted == selection["chosen"] else " (fitted)"
    rows = [
        [
            r["label"] + (mark if r["label"] == fitted else ""),
            r["n_estimated"],
            r["score_mm"],
            r["position_rms_mm"],
            "" if r["orientation_rms_mrad"] is None else r["orientation_rms_mrad"],
        ]
        for r in selection["rows"]
    ]
    unit = selection.get("unit", "mm")
    what = "reprojection" if unit == "px" else "position"
    head = ["error model", "estimated", f"score [{unit}]", f"{what} RMS [{unit}]"]
    if all(r["orientation_rms_mrad"] is None for r in selection["rows"]):  # points, pixels
        rows = [row[:-1] for row in rows]
    else:
        head += ["orientation RMS [mrad]"]
    return [
        f"<h2>Error-model levels on held-out data ({html.escape(how)})</h2>",
        table(head, rows),
        f"<p>Score: {html.escape(selection['score'])}; ties within "
        f"{selection['tie_tolerance']:.0%} go to the smaller model. "
        + (
            f"{html.escape(selection['reason'])}</p>"
            if fitted == selection["chosen"]
            else f"The fit used {html.escape(fitted)}, as --error-model asked; this table is "
            f"for information (the pick by held-out error would be "
            f"{html.escape(selection['reason'])}).</p>"
        ),
    ]


def compliance_section(block: dict | None) -> list[str]:
    """The calibrated joint compliances and the deflection gravity gives at each configuration
    (the ``compliance`` block of calibration.json)."""
    if not block:
        return []
    joints = []
    for name, entry in block["joints"].items():
        unit, k = display_unit(entry["unit"])
        se = entry["standard_error"]
        value = k * entry["value"]
        shown = f"{value:.3f} ± {k * se:.3f}" if se is not None else f"{value:.3f} (not estimated)"
        joints.append([name, unit, shown])
    payload = block.get("payload")
    carried = (
        "no payload"
        if payload is None
        else (
            f"a payload of {payload['mass']:g} kg at {payload['com']} m in {payload.get('frame')}"
        )
    )
    sections = [
        "<h2>Joint compliance under gravity</h2>",
        f"<p>The arm reaches q' = q + c ⊙ τ_g(q) at joint readings q (τ_g from the URDF's "
        f"inertias, gravity {block['gravity']} m/s², {html.escape(carried)}). The corrected URDF "
        "is geometric: use <code>pinocal compensate</code> or "
        "<code>pinocal.compliance</code> for the deflection.</p>",
        table(["joint", "unit", "compliance ± SE"], joints),
    ]
    deflection = block.get("deflection")
    if deflection:
        rows = [[k, a, b] for k, (a, b) in enumerate(deflection["per_configuration"])]
        sections += [
            f"<p>Deflection of the measured frame at each calibration configuration (its pose "
            f"with the compliance against the calibrated geometry alone): largest "
            f"{deflection['position_max_mm']:.3f} mm, {deflection['orientation_max_mrad']:.3f} "
            f"mrad; RMS {deflection['position_rms_mm']:.3f} mm.</p>",
            table(["configuration", "position [mm]", "orientation [mrad]"], rows),
        ]
    return sections


def significance_section(rows: list[dict] | None) -> list[str]:
    """Estimate, standard error and significance of each estimated parameter, with warnings."""
    if not rows:
        return []

    def scaled(row: dict, key: str) -> Any:
        value = row[key]
        return "" if value is None else display_unit(row["unit"])[1] * value

    body = [
        [
            r["name"],
            display_unit(r["unit"])[0],
            scaled(r, "estimate"),
            scaled(r, "standard_error"),
            "" if r["significance"] is None else r["significance"],
            r["warning"] or "",
        ]
        for r in rows
    ]
    head = ["parameter", "unit", "estimate", "standard error", "|estimate| / SE", "warning"]
    return [
        "<h2>Parameter significance</h2>",
        "<p>Below about 2, the data do not distinguish a parameter error from zero; an estimate "
        "beyond 20 mm or 5 deg is more likely a wrong frame or a data problem.</p>",
        table(head, body),
    ]


EQUIVALENT_TEXT = (
    "<p>The raw truth is defined only up to the combinations the measurements cannot see (the "
    "base pose, and errors that add up along an axis): a raw truth can lie many standard errors "
    "from an estimate that predicts the same poses. The estimates are therefore compared with "
    "the <b>equivalent truth</b>, the truth expressed in the identified parameters (the others "
    "at zero), fitted to the true poses at the reference configurations; it is what a perfect "
    "calibration would return. The last column, (estimate − equivalent truth) / standard error, "
    "should mostly lie within ±2.</p>"
)


def truth_table(rows: list[dict]) -> str:
    """Parameters against the truth and the equivalent truth, in mm / mrad, with the difference
    in standard errors (rows of a ``truth_comparison``)."""
    body = []
    for r in rows:
        se = r["standard_error"]
        unit, k = display_unit(r["unit"])
        estimate = k * r["estimate"]
        body.append(
            [
                r["name"],
                unit,
                k * r["truth"],
                k * r["equivalent_truth"],
                f"{estimate:.3f} ± {k * se:.3f}" if se is not None else estimate,
                "" if r["normalised_error"] is None else r["normalised_error"],
            ]
        )
    head = [
        "parameter",
        "unit",
        "truth",
        "equivalent truth",
        "estimate ± SE",
        "(estimate − equivalent) / SE",
    ]
    return table(head, body)


def resolved(record: dict, folder: Path) -> dict:
    """The record with its robot's URDF path taken relative to ``folder`` (where it was written).

    A packaged robot is recorded by name and stays so; an absolute path stays as it is.
    """
    robot = dict(record["robot"])
    urdf = robot.get("urdf")
    if urdf and urdf != robot.get("name") and not Path(urdf).is_absolute():
        robot["urdf"] = str((folder / urdf).resolve())
    return {**record, "robot": robot}


def write_calibration_report(out: str | Path) -> Path:
    """Write ``report.html`` of a ``pinocal calibrate`` folder: one file, its figures inline."""
    from pinocal.report.viewer import error_model_of

    out = Path(out)
    record = json.loads((out / "calibration.json").read_text())
    model = error_model_of(resolved(record, out))
    comparison = truth_of(record, model)
    figures = calibration_figures(record, model, comparison)
    return write_text_atomic(
        out / "report.html", calibration_report(record, figures, model, comparison)
    )


# --- plan ---------------------------------------------------------------------------------------


def planned_configurations(plan_csv: Path) -> tuple[list[str], list[list[Any]]]:
    """Header and rows of a plan file (``pose`` and one column per joint [rad or m])."""
    import csv

    with open(plan_csv, newline="", encoding="utf-8-sig") as stream:
        rows = list(csv.reader(stream))
    head, body = rows[0], rows[1:]
    return head, [[int(r[0]), *(float(v) for v in r[1:])] for r in body]


def plan_report(
    record: dict,
    configurations: tuple[list[str], list[list[Any]]],
    figures: list[tuple[str, str]],
) -> str:
    """The report of a plan.json record and its plan file (``figures``: (inline SVG, caption))."""
    planned, random = record["planned"], record["random"]
    units = planned.get("standard_error_units", {})
    n = record["n_poses"]

    from pinocal.plan.criteria import criterion_value, criterion_words

    name = record["criterion"]

    def prediction(label: str, a: dict) -> list[Any]:
        e = a["predicted_pose_error"]
        value = criterion_value(name, a["criterion"], root=False)
        return [label, e["position_rms_mm"], e["orientation_rms_mrad"], value, a["o1"]]

    head, rows = configurations
    sections = [
        "<h2>Setup</h2>",
        table(
            ["item", "value"],
            [
                ["robot", record.get("robot", "")],
                ["measured frame", record.get("measured_frame", "")],
                ["observation", record["observation"]],
                ["criterion", criterion_words(name)],
                ["configurations planned", n],
                ["existing configurations", record.get("n_existing", 0)],
                ["candidates (safe and visible)", record["n_candidates"]],
                ["identified parameters", len(record["identified"])],
                ["joint path length [rad or m]", record.get("joint_path_length", "")],
            ],
        ),
        f"<h2>Predicted error: planned against a random set of {n}</h2>",
        "<p>Predicted RMS pose error of the measured frame over the joint range, from the "
        "parameter covariance the configurations give (Cramér-Rao bound of the absolute "
        "formulation at the assumed noise); the random set is drawn from the same safe, visible "
        "candidates. It counts only what the calibration can identify (the aligned view: the "
        "pose against the truth expressed in the identified parameters).</p>",
        table(
            [
                "set",
                "position [mm]",
                "orientation [mrad]",
                f"criterion {name}",
                "O1 (dimensionless)",
            ],
            [prediction("planned", planned), prediction("random", random)],
        ),
        *[figure(svg, cap) for svg, cap in figures],
        "<h2>Predicted standard errors</h2>",
        table(
            ["parameter", "unit", "planned", "random", "random / planned"],
            [
                [
                    name,
                    units.get(name, ""),
                    planned["standard_errors"][name],
                    random["standard_errors"][name],
                    random["standard_errors"][name] / planned["standard_errors"][name]
                    if planned["standard_errors"][name]
                    else "",
                ]
                for name in record["identified"]
            ],
        ),
        f"<h2>Planned configurations ({len(rows)}, in visiting order)</h2>",
        "<p>Joint values as in the plan file [rad for revolute joints, m for prismatic]: drive "
        "the robot to each row in turn and record the measurement into the same file.</p>",
        table(head, rows),
    ]
    return page(f"pinocal plan: {record.get('robot', '')}", sections)


def write_plan_report(plan_csv: str | Path, record: dict | None = None) -> Path:
    """Write ``plan.html`` (one self-contained file) beside a plan file and its ``plan.json``.

    Args:
        plan_csv: The plan file ``pinocal plan`` wrote.
        record: Its plan.json content (read from ``<stem>.json`` beside it if None); an
            ``error_curve`` entry (:func:`pinocal.report.plan_curve.error_curve`) adds the plot
            of predicted error against N.

    Returns:
        The path of ``<stem>.html``.
    """
    from pinocal.report import plots

    plan_csv = Path(plan_csv)
    if record is None:
        record = json.loads(plan_csv.with_name(plan_csv.stem + ".json").read_text())
    figures = []
    if record.get("error_curve"):
        figures.append(
            (
                plots.plan_error_curve(record["error_curve"], record),
                "Predicted RMS pose error against the number of configurations, planned and "
                "random sets from one candidate pool; stars: this plan and its random set.",
            )
        )
    text = plan_report(record, planned_configurations(plan_csv), figures)
    return write_text_atomic(plan_csv.with_name(plan_csv.stem + ".html"), text)
