"""Human labels of a calibration.json record, shared by the summary, the report and the viewer.

The kind's own words (measured frame, sensor, units) come from
:mod:`pinocal.observations.words` by the record's ``observation``; this module adds what depends
on the record: which error model was fitted, and the tables of sensor-frame errors in the kind's
units (px for image points, no angle for marker positions).
"""

from __future__ import annotations

from typing import Any

from pinocal.observations.words import Words, words


def record_words(record: dict) -> Words:
    """The vocabulary of the record's observation kind (target-in-camera for old records)."""
    return words(record.get("observation", "target-in-camera"))


def fitted_label(record: dict) -> str:
    """The label of the model that was fitted, as the model-selection rows name it
    (``dh``, ``generic (D-H directions) + compliance``, ``generic + prior 1.5 mm, 0.15 deg``)."""
    level = record.get("error_model", "generic")
    directions = record.get("robot", {}).get("directions")
    label = level if directions is None else f"{level} ({directions})"
    label += " + compliance" if record.get("compliance") else ""
    prior = record.get("prior")
    return label if not prior else f"{label} + prior {prior['label']}"


def sensor_stats_table(
    label: str, by_model: dict[str, dict[str, float]], view: str
) -> tuple[list[str], list[list[Any]]]:
    """Head and rows of sensor-frame errors {model: stats} in their own units.

    Pixel records (``pixel_*_px``, and ``target_*_mm`` at the target) give px columns; pose and
    point records give position [mm] and, if present, orientation [mrad] columns.
    """
    first = next(iter(by_model.values()), {})
    if "pixel_rms_px" in first:
        columns = [("pixel_max_px", "max [px]"), ("pixel_rms_px", "RMS [px]")]
        if "target_rms_mm" in first:
            columns += [("target_max_mm", "at the target max [mm]"),
                        ("target_rms_mm", "at the target RMS [mm]")]  # fmt: skip
    else:
        columns = [(f"position_{s}_mm", f"pos {n} [mm]") for s, n in STATS]
        columns += [(f"orientation_{s}_mrad", f"ori {n} [mrad]") for s, n in STATS]
        columns = [c for c in columns if any(c[0] in stats for stats in by_model.values())]
    head = ["solver", "view", "model", *(name for _, name in columns)]
    rows = [
        [label, view, model, *(stats.get(key, "–") for key, _ in columns)]
        for model, stats in by_model.items()
    ]
    return head, rows


STATS = (("max", "max"), ("rms", "RMS"), ("mean", "mean"))
