"""report.html of ``pinocal calibrate``: the setup, the fit, the figures, the tables."""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any

import numpy as np

from pinocal.io import write_text_atomic
from pinocal.report.html.pieces import (
    RELATIVE_TEXT,
    STATS_HEAD,
    VIEWS_TEXT,
    figure,
    identifiability_section,
    page,
    parameter_rows,
    stats_rows,
    table,
    text_of,
)
from pinocal.report.html.sections import (
    EQUIVALENT_TEXT,
    compliance_section,
    held_out_files_section,
    selection_section,
    significance_section,
    truth_table,
)
from pinocal.report.labels import sensor_stats_table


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
        if g.get("warning"):  # a large estimated noise, consistent: the sensor it suggests
            sections.append(f"<p><b>Warning:</b> {html.escape(g['warning'])}.</p>")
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
    sections += held_out_files_section(record.get("validation_files"))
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
        "<h2>Is it still good?</h2>",
        "<p><code>pinocal check DIR --data new.csv</code> tests this calibration on a few new "
        "measurements (<code>pinocal plan --for check</code> plans them): each run is a line of "
        "<code>checks.jsonl</code> in this folder, and its history, error against date with the "
        "predicted band, is drawn in <code>checks.html</code> beside this report (once a check "
        "has run).</p>",
        "<h2>Figures</h2>",
        *[figure(svg, cap) for svg, cap in figures],
    ]
    return page(f"pinocal calibrate: {robot.get('name', '')}", sections)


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
    from pinocal.report.record_model import error_model_of

    out = Path(out)
    record = json.loads((out / "calibration.json").read_text())
    model = error_model_of(resolved(record, out))
    comparison = truth_of(record, model)
    figures = calibration_figures(record, model, comparison)
    return write_text_atomic(
        out / "report.html", calibration_report(record, figures, model, comparison)
    )
