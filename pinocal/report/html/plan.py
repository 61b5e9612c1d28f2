"""plan.html of ``pinocal plan``: the planned configurations against a random set."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pinocal.io import write_text_atomic
from pinocal.report.html.pieces import figure, page, table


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
