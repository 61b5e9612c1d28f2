"""The ``simulate`` and ``calibrate`` subcommands of the CLI."""

from __future__ import annotations

import argparse
import logging
import sys

from pinocal.cli.commands import help_of

log = logging.getLogger("pinocal")


def run_simulate(args: argparse.Namespace) -> int:
    """``pinocal simulate``: the job (:func:`pinocal.jobs.simulate.simulate_job`) on the options
    of the flags; prints what it wrote."""
    from pinocal.cli.table import values
    from pinocal.jobs.simulate import SimulateOptions, simulate_job

    files = simulate_job(SimulateOptions(**values(args, SimulateOptions)))
    if files.images is not None and not args.quiet:
        print(
            f"rendered {files.n_poses} x {files.repetitions} images ({files.images} files) and "
            f"joints.csv into {args.images}"
        )
    if files.holdout is not None and not args.quiet:
        print(f"wrote {files.n_holdout} held-out configurations to {files.holdout}")
    if not args.quiet:
        n = f"{files.n_poses} x {files.repetitions}"
        print(f"wrote {n} measurements to {files.data}; truth in {files.truth}")
    return 0


def add_simulate_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``simulate``, its options from the fields of its options dataclass
    (:mod:`pinocal.jobs.declare`)."""
    from pinocal.cli.table import add_options
    from pinocal.jobs.simulate_options import SimulateOptions

    sim = sub.add_parser("simulate", help=help_of("simulate"))
    add_options(sim, SimulateOptions)
    sim.set_defaults(run=run_simulate)


def add_calibrate_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``calibrate``, its options from the fields of its options dataclass."""
    from pinocal.cli.table import add_options
    from pinocal.jobs.calibrate_options import CalibrateOptions

    cal = sub.add_parser("calibrate", help=help_of("calibrate"))
    add_options(cal, CalibrateOptions)
    cal.set_defaults(run=run_calibrate)


def run_calibrate(args: argparse.Namespace) -> int:
    """``pinocal calibrate``: identify, write calibration.json and the corrected URDF
    (the job is :func:`pinocal.jobs.calibrate.calibrate_job`; this prints and exits)."""
    from pinocal.cli.table import values
    from pinocal.io import check_output_dir
    from pinocal.jobs.calibrate import CalibrateOptions, calibrate_job

    options = CalibrateOptions(**values(args, CalibrateOptions))  # checked: before any work
    check_output_dir(args.out, args.force)  # fail before the work, not after
    result = calibrate_job(options)
    # the inputs are kept in the folder that --force replaces
    inputs = (args.data, *(args.validate or ()), *(args.select_on or ()), args.truth)
    result.write(args.out, args.force, report=not args.no_report, keep=inputs)
    cal, record = result.calibration, result.record
    where = f"the record is in {args.out / 'calibration.json'}"
    if result.status == "implausible":
        print(f"pinocal calibrate: error: {result.message} ({where})", file=sys.stderr)
        return 1
    if cal.clusters and not cal.repaired:
        print(
            "pinocal calibrate: found rows measured in another frame (not a logger fault):\n"
            + "\n".join(f"  {c.words()}" for c in cal.clusters)
            + "\n  --repair-flips gives each cluster its own measured-frame transform.",
            file=sys.stderr,
        )
    if result.status in ("frame changed", "inconsistent"):
        print(f"pinocal calibrate: error: {result.message} ({where})", file=sys.stderr)
        return 1
    if not args.quiet:
        print(summary(record))
    if result.status == "not converged":
        print(f"pinocal calibrate: {result.message}")
    return result.exit_code


def _selection_lines(selection: dict | None, fitted: str) -> list[str]:
    """The ladder table of held-out errors, one line per candidate, and the pick.

    ``fitted`` is the label of the model the fit used: when it is not the table's pick (the user
    named ``--error-model``), the table is informational and the fitted row is the marked one.
    """
    if not selection:
        return []
    how = {
        "cv": f"{selection['folds']}-fold CV",
        "validate": "--validate",
        "loo": "leave-one-configuration-out, PRESS",
    }[selection["protocol"]]
    unit = selection.get("unit", "mm")
    picked = selection["chosen"] == fitted
    used = selection.get("used_for_choice") or []
    if used:
        how += ", used for the choice: " + ", ".join(used)
    lines = [f"held-out errors per error model ({how}, score [{unit}]: {selection['score']}):"]
    if selection.get("rule"):
        lines.append(f"  rule: {selection['rule']}")
    for row in selection["rows"]:
        ori = row["orientation_rms_mrad"]
        mark = ("chosen" if picked else "fitted") if row["label"] == fitted else ""
        se = row.get("score_se_mm")
        vs, vs_se = row.get("vs_chosen_mm"), row.get("vs_chosen_se_mm")
        lines.append(
            f"  {row['label']:<34} {row['n_estimated']:>3} parameters  score {row['score_mm']:.4f}"
            + (f" ± {se:.4f}" if se is not None else "")
            + f" {unit}"
            + (f" (vs chosen {vs:+.4f} ± {vs_se:.4f})" if vs_se is not None and not mark else "")
            + f"  {'reprojection' if unit == 'px' else 'position'}"  # px: image points
            f" {row['position_rms_mm']:.4f} {unit}"
            + (f"  orientation {ori:.4f} mrad" if ori is not None else "")
            + (f"  ({mark})" if mark else "")
        )
    other = selection.get("not_used_for_choice")
    if other:
        lines.append(
            f"  not used for the choice: {other['label']} leave-one-configuration-out score "
            f"{other['score_mm']:.4f}"
            + (f" ± {other['score_se_mm']:.4f}" if other.get("score_se_mm") is not None else "")
            + f" {unit} of the training data"
        )
    if picked:
        lines.append(f"best by held-out error: {selection['reason']}")
    else:
        lines.append(
            f"fitted: {fitted}, as --error-model asked (the table is for information; the "
            f"pick by held-out error would be {selection['reason']})"
        )
    return lines


def _session_lines(sessions: list[dict]) -> list[str]:
    """Each --validate / --select-on file: its errors, predicted band, and whether it chose."""
    from pinocal.report.sessions import band_words

    if not sessions:
        return []
    return ["per file (predicted: the fit's uncertainty and the noise, 95 % band):"] + [
        f"  {band_words(s)}" for s in sessions
    ]


def _errors_text(nominal: dict, calibrated: dict) -> str:
    if "pixel_rms_px" in calibrated:  # reprojection errors
        text = f"reprojection {nominal['pixel_rms_px']:.3f} -> {calibrated['pixel_rms_px']:.3f} px"
        if "target_rms_mm" in calibrated:
            text += (
                f" (at the target {nominal['target_rms_mm']:.3f} -> "
                f"{calibrated['target_rms_mm']:.3f} mm)"
            )
        return text
    text = f"position {nominal['position_rms_mm']:.3f} -> {calibrated['position_rms_mm']:.3f} mm"
    if "orientation_rms_mrad" in calibrated:
        text += (
            f", orientation {nominal['orientation_rms_mrad']:.3f} -> "
            f"{calibrated['orientation_rms_mrad']:.3f} mrad"
        )
    return text


def _noise_words(noise: dict, spec: str, observation: str) -> str:
    """A noise record in the kind's units: ``0.5 px``, ``0.8 mm`` or ``0.8 mm, 0.1 deg``."""
    from pinocal.observations.words import noise_words

    if "sigma_px" in noise:
        return f"{noise['sigma_px']:{spec}} px"
    return noise_words(noise["sigma_position_mm"], noise.get("sigma_angle_deg"), observation, spec)


def _goodness_lines(record: dict) -> list[str]:
    """The goodness of fit and the down-weighted measurements, for the summary."""
    lines = []
    g = record.get("goodness_of_fit")
    noise = record.get("noise") or {}
    kind = record["observation"]
    if g and noise.get("source") == "estimated":
        lines.append(
            f"noise: {_noise_words(noise, '.3g', kind)}, estimated from the fit's residual "
            f"({noise.get('n_rows')} rows; no --noise-* given and no repeated measurements): "
            "the standard errors use it"
        )
        if g.get("warning"):  # a large noise, consistent with the fit (logged as a warning)
            lines.append("  (larger than a calibration sensor's usual: see the warning above)")
        g = None  # the chi-square test of a noise the residual gave says nothing
    if g and g["dof"] > 0 and g["residual_scale"] == g["residual_scale"]:  # not NaN
        noise = _noise_words(g["assumed_noise"], "g", kind)
        text = (
            f"goodness of fit: residual {g['residual_scale']:.3g} x the assumed noise "
            f"({noise}; "
            f"chi2 {g['chi2']:.4g} / {g['dof']} dof, p = {g['p_value']:.2g})"
        )
        if g["estimated_noise"]:
            text += (
                f"; from the repetitions: noise {_noise_words(g['estimated_noise'], '.3g', kind)}, "
                f"residual {g['estimated_residual_scale']:.3g} x"
            )
        lines.append(text)
    if record.get("standard_errors_scaled_by", 1.0) != 1.0:
        lines.append(
            f"standard errors scaled by the residual ({record['standard_errors_scaled_by']:.3g})"
        )
    robust = record.get("robust")
    if robust and robust["loss"] != "off":
        down = robust["downweighted"]
        lines.append(
            f"robust {robust['loss']} loss (threshold {robust['threshold_noise_units']:g} noise "
            f"units): {len(down)} measurement(s) down-weighted"
            + (
                f" by {robust['iterations']} reweighted LM fit(s)"
                if robust.get("iterations")
                else ""
            )
            + (":" if down else "")
        )
        lines += [f"  {_downweighted_line(d)}" for d in down[:20]]
        if len(down) > 20:
            lines.append(f"  ... and {len(down) - 20} more (calibration.json)")
    return lines


def _compliance_lines(block: dict | None) -> list[str]:
    """The joint compliance taken: the URDF alone against the data, the joints held at 0."""
    from pinocal.fit.compliance import urdf_alone_words

    if not block:
        return []
    lines = []
    alone = urdf_alone_words(block)
    if alone:
        lines.append(f"joint compliance under gravity: {alone}")
    held = {j: why for j, why in block.get("held", {}).items() if "no effect" not in why}
    if held:
        lines.append("joint compliance held at 0 (not compensated with):")
        lines += [f"  {joint}: {why}" for joint, why in held.items()]
    return lines


def _downweighted_line(d: dict) -> str:
    which = " & ".join(str(c) for c in d["configurations"])
    return (
        f"pose {which}: {d['noise_units']:.3g} noise units, weight {d['weight']:.2g}: {d['reason']}"
    )


def _header(record: dict) -> str:
    """The summary's first line: robot, what was measured, how it was fitted, by which solver."""
    from pinocal.observations.words import formulation_words, solver_words, words
    from pinocal.report.labels import fitted_label

    kind = record["observation"]
    return (
        f"{record['robot']['name']}, {words(kind).measured} ({kind}): "
        f"{record['n_configurations']} configurations ({record['n_measurements']} measurements); "
        f"{fitted_label(record)} error model, {formulation_words(record['formulation'], kind)}; "
        f"solver {solver_words(record['method'])}: "
        f"{'converged' if record['success'] else 'NOT converged'} ({record['message']})"
    )


def summary(record: dict) -> str:
    """A short human-readable account of a calibration.json record."""
    from pinocal.observations.words import words
    from pinocal.report.labels import fitted_label

    fit = record["fit"]["residuals"]
    w = words(record["observation"])
    lines = [
        _header(record),
        f"identified {len(record['identified'])} parameters; dropped {len(record['dropped'])}: "
        + ", ".join(record["dropped"]),
        f"fit residual RMS: {_errors_text(fit['nominal'], fit['calibrated'])}",
        *_goodness_lines(record),
    ]
    predicted = record.get("predicted_error", {}).get("workspace")
    if predicted:
        lines.append(
            f"predicted RMS pose error of the {w.measured_frame} from the parameter covariance "
            f"(workspace): {predicted['position_rms_mm']:.3f} mm, "
            f"{predicted['orientation_rms_mrad']:.3f} mrad"
        )
    if record["validation"]:
        v = record["validation"]
        lines.append(
            f"held-out RMS of {w.measured} (--validate, not used for the choice): "
            + _errors_text(v["nominal"], v["calibrated"])
        )
        if "relative" in v:
            r = v["relative"]
            lines.append(
                "held-out relative pose RMS: " + _errors_text(r["nominal"], r["calibrated"])
            )
    lines += _session_lines(record.get("validation_files") or [])
    comparison = record.get("truth_comparison")
    if comparison:
        n, errors = comparison["reference"]["n_configurations"], comparison["errors"]
        for view in ("absolute", "aligned", "relative"):
            lines.append(
                f"against the truth, pose of the {w.measured_frame} at {n} reference "
                f"configurations ({view}): "
                + _errors_text(errors["nominal"][view], errors["identified"][view])
            )
    lines += _selection_lines(record.get("model_selection"), fitted_label(record))
    lines += _compliance_lines(record.get("compliance"))
    lines += [
        f"warning: {row['warning']}" for row in record.get("parameter_table", []) if row["warning"]
    ]
    if "corrected_urdf" in record:
        frame = record.get("corrected_frame", record.get("corrected_camera_frame"))
        lines.append(f"corrected URDF: {record['corrected_urdf']} ({w.measured_frame} {frame})")
    return "\n".join(lines)
