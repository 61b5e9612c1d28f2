"""The TALOS example: pinocal on real motion-capture data of a humanoid's torso and arm.

The data (``data/talos_mocap_2022-03``: three Qualisys sessions of 2022-03-15 recorded at LAAS-CNRS,
Apache-2.0, copyright CNRS and Toward SAS; see its NOTICE and NOTES.md) give, per static posture,
the nine joint angles of the torso and one arm and the poses of motion-capture bodies in the room:
``waist`` on the base and ``endeffector`` on the arm's last link. The base moves in the room during
a run, so the measurement is the end-effector body in the waist body, ``wMe = oMw⁻¹ · oMe``: a
``tool-in-tracker`` measurement whose "tracker" is the waist body. The robot model is
example-robot-data's ``talos_full_v2.urdf``, read where that package installed it (never copied
into pinocal: its header carries PAL Robotics' own terms).

:func:`run_example` converts the three sessions and runs ``pinocal calibrate`` on them:

- the left arm (1354) with 5-fold cross-validation and the default ladder of error models: each
  level's held-out errors and the default's pick, beside the publisher's figures;
- the right arm's 1418, whose end-effector body is relabelled in 14 rows: what pinocal reports,
  then the fit with ``--repair-flips``;
- the right arm's 1439, whose body is redefined mid-run: reported, exit status 1 (no calibration).
"""

from __future__ import annotations

import csv
import importlib.resources
import io
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from pinocal.exceptions import InvalidInput, PinocalError
from pinocal.io import (
    check_output_dir,
    csv_table,
    parse_number,
    read_text_file,
    staged_output_dir,
    write_text_atomic,
)

DATA = "talos_mocap_2022-03"
#: example-robot-data's loader whose URDF is ``talos_full_v2.urdf`` (the publisher's model).
ROBOT, URDF_FILE = "talos_full", "talos_full_v2.urdf"
WAIST, END_EFFECTOR = "waist", "endeffector"
POSE = ("x", "y", "z", "qx", "qy", "qz", "qw")  # a body's columns <body>_x ... [m], unit quaternion
FOLDS = 5
UNIT_TOLERANCE = 1e-6  # |quaternion norm - 1| accepted in a session file (written to ~1e-16)
#: Rows of 1418 (0-based) that NOTES.md lists as measured in a relabelled end-effector body.
FLIPPED_1418 = (7, 8, 9, 21, 22, 10, 14, 35, 36, 37, 38, 15, 16, 28)
LICENCE_FILES = ("LICENSE", "NOTICE", "NOTES.md")


@dataclass(frozen=True)
class Session:
    """One recorded session: ``name`` (its start time, e.g. ``1354``) and the arm it moved."""

    name: str
    side: str

    @property
    def source(self) -> str:
        """The published file's name."""
        return f"qualisys_2022-03-15-{self.name}_{self.side}_static_postures.csv"

    @property
    def converted(self) -> str:
        """The converted measurement file's name."""
        return f"{self.name}_{self.side}.csv"

    @property
    def frame(self) -> str:
        """The link the end-effector body rides on (pinocal's ``--frame``)."""
        return f"arm_{self.side}_7_link"


LEFT, FLIPS, CHANGE = Session("1354", "left"), Session("1418", "right"), Session("1439", "right")
SESSIONS = (LEFT, FLIPS, CHANGE)


@dataclass(frozen=True)
class Published:
    """One model of the publisher's study on 1354: position RMS of the end-effector body in the
    waist frame [mm], on the training rows (with the orientation RMS [deg]) and 5-fold held out."""

    model: str
    n_parameters: int
    train_mm: float
    train_deg: float
    cv_mm: float


PUBLISHED_SOURCE = (
    "the publisher's study, FIGAROH examples (github.com/thanhndv212/figaroh-examples: "
    "tests/golden/talos_mocap.json, docs/development/talos-mocap.md), as quoted in NOTES.md; "
    "their own 5-fold plan (seed 0) of the same 56 rows"
)
PUBLISHED = (
    Published("registration only", 12, 7.655, 2.015, 8.093),
    Published("full map (the publisher's choice)", 66, 6.883, 1.858, 5.389),
)

LEFT_HEADER = (
    "pinocal's model",
    "parameters",
    f"{FOLDS}-fold held-out position RMS [mm]",
    "held-out orientation RMS [mrad]",
    "score ± SE [mm] (used for the choice)",
)
PUBLISHED_HEADER = (
    "publisher's model",
    "parameters",
    "5-fold held-out position RMS [mm]",
    "training position RMS [mm] (orientation)",
)


@dataclass(frozen=True)
class Run:
    """One ``pinocal calibrate`` run of the example.

    Attributes:
        folder: Its output folder, relative to the example's folder.
        command: The command line, as run from the example's folder (``$TALOS_URDF`` for the URDF).
        exit_code: Its exit status (0 calibrated, 1 no calibration: see ``pinocal --help``).
        output: What it printed and logged (also in ``<folder>/output.txt``).
        record: Its ``calibration.json``.
    """

    folder: str
    command: str
    exit_code: int
    output: str
    record: dict


@dataclass(frozen=True)
class Example:
    """The example's runs and its report (``talos_example.md``)."""

    left: Run
    flips: Run
    repaired: Run
    change: Run
    report: str


def data_folder() -> Path:
    """The shipped data: the three sessions, LICENSE, NOTICE and NOTES.md."""
    return Path(str(importlib.resources.files("pinocal.examples"))) / "data" / DATA


def urdf_path() -> Path:
    """example-robot-data's ``talos_full_v2.urdf``, where that package installed it.

    Raises:
        FileNotFoundError: example-robot-data has no such file (saying what to install).
    """
    from pinocal.model.catalogue import example_robot_path

    path = example_robot_path(ROBOT)
    if path is None or path.name != URDF_FILE or not path.is_file():
        raise FileNotFoundError(
            f"the TALOS example needs {URDF_FILE} of example-robot-data (robot {ROBOT!r}), "
            f"found {path or 'none'}; pinocal's dependency example-robot-data-loaders installs "
            "it with example-robot-data (pip install example-robot-data)"
        )
    return path


def joint_names(side: str) -> tuple[str, ...]:
    """The nine calibrated joints, base to tip: the torso's two, then the arm's seven."""
    return ("torso_1_joint", "torso_2_joint", *(f"arm_{side}_{k}_joint" for k in range(1, 8)))


def body_pose(row: Mapping[str, float], body: str) -> pin.SE3:
    """``oMb``: a motion-capture body's pose in the room, from its ``<body>_x..qw`` columns (the
    quaternion as written: unit, see :func:`convert_text`)."""
    return pin.XYZQUATToSE3(np.array([row[f"{body}_{k}"] for k in POSE], dtype=float))


def tool_in_waist(row: Mapping[str, float]) -> pin.SE3:
    """``wMe = oMw⁻¹ · oMe``: the end-effector body's pose in the waist body (on the base)."""
    return body_pose(row, WAIST).inverse() * body_pose(row, END_EFFECTOR)


def _side(header: Sequence[str], source: str) -> str:
    sides = [s for s in ("left", "right") if f"arm_{s}_1_joint" in header]
    if len(sides) != 1:
        raise InvalidInput(
            f"{source}: expected the joints of one arm (arm_left_1_joint ... or "
            f"arm_right_1_joint ...); found {len(sides)} arms"
        )
    return sides[0]


def _check_unit(row: Mapping[str, float], line: int, source: str) -> None:
    for body in (WAIST, END_EFFECTOR):
        norm = float(np.linalg.norm([row[f"{body}_{k}"] for k in POSE[3:]]))
        if abs(norm - 1.0) > UNIT_TOLERANCE:
            raise InvalidInput(
                f"{source}: line {line}: the {body} quaternion has norm {norm:.9g}; expected a "
                f"unit quaternion (to {UNIT_TOLERANCE:g})"
            )


def convert_text(text: str, source: str = "<text>") -> str:
    """A TALOS session CSV as pinocal's ``tool-in-tracker`` measurement CSV.

    One row per static posture: ``pose`` (the plateau index), the nine joints [rad], and
    ``x, y, z, qx, qy, qz, qw``, the pose :func:`tool_in_waist` [m]. The bodies' quaternions are
    used as written, not renormalised: a change in their last bits can change which parameters
    the calibration estimates, and so its figures in the third digit.

    Raises:
        InvalidInput: Not such a file (the message names the missing columns or the cell), or
            a quaternion that is not unit.
    """
    bodies = tuple(f"{b}_{k}" for b in (WAIST, END_EFFECTOR) for k in POSE)
    header, rows = csv_table(text, source, ("plateau", *bodies), "one row per static posture")
    joints = joint_names(_side(header, source))
    columns = ("plateau", *joints, *bodies)
    missing = [c for c in joints if c not in header]
    if missing:
        raise InvalidInput(f"{source}: line 1: missing column(s) {', '.join(missing)}")
    index = {name: header.index(name) for name in columns}
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["pose", *joints, *POSE])
    for line, cells in enumerate(rows[1:], start=2):
        row = {c: parse_number(cells[k], c, line, source) for c, k in index.items()}
        _check_unit(row, line, source)
        xyzquat = pin.SE3ToXYZQUAT(tool_in_waist(row))
        values = [row[j] for j in joints] + list(xyzquat)
        writer.writerow([int(row["plateau"]), *(repr(float(v)) for v in values)])
    return buffer.getvalue()


def convert(source: str | Path, destination: str | Path) -> Path:
    """Write the session file ``source`` as a measurement file (:func:`convert_text`)."""
    text = read_text_file(source, "TALOS motion-capture file")
    return write_text_atomic(destination, convert_text(text, str(source)))


#: What runs ``pinocal calibrate ARGV`` and returns its exit status and all it printed
#: (:func:`pinocal.cli.example.calibrate_in_process`): the CLI gives it, so that this module, the
#: example's data and its report, imports nothing of the CLI.
Calibrate = Callable[[Sequence[str]], tuple[int, str]]


def _run(
    calibrate: Calibrate,
    folder: Path,
    final: Path,
    name: str,
    session: Session,
    urdf: Path,
    *extra: str,
) -> Run:
    """Calibrate ``session`` (converted in ``folder/data``) into ``folder/name``; ``folder`` is
    the staging folder of ``final``, whose name the output says."""
    data, out = Path("data") / session.converted, Path(name)
    argv = ["--urdf", str(urdf), "--frame", session.frame, "--observation", "tool-in-tracker"]
    argv += ["--data", str(folder / data), *extra, "--out", str(folder / out)]
    code, output = calibrate(argv)
    if code == 130:  # Ctrl-C in the run: stop the example too (its staging folder is removed)
        raise KeyboardInterrupt
    output = output.replace(str(folder), str(final))
    shown = [a.replace(str(folder) + "/", "") for a in argv]
    command = "pinocal calibrate " + " ".join(shown).replace(str(urdf), "$TALOS_URDF")
    record_path = folder / out / "calibration.json"
    if not record_path.is_file():
        raise PinocalError(
            f"the example's run {name} wrote no calibration (exit {code}):\n{output.strip()}"
        )
    write_text_atomic(folder / out / "output.txt", output)
    return Run(name, command, code, output, json.loads(record_path.read_text()))


def _write_data(folder: Path) -> None:
    """The converted sessions, with the data's LICENSE, NOTICE and NOTES.md."""
    source = data_folder()
    folder.mkdir(parents=True, exist_ok=True)
    for session in SESSIONS:
        convert(source / session.source, folder / session.converted)
    for name in LICENCE_FILES:
        write_text_atomic(folder / name, (source / name).read_text(encoding="utf-8"))


def run_example(
    out: str | Path, calibrate: Calibrate, seed: int = 0, force: bool = False
) -> Example:
    """Convert the sessions, run the four calibrations and write the report, into ``out``.

    ``out`` gets ``data/`` (the converted files with the data's licence), one folder per run
    (``1354_left_cv5``, ``1418_right``, ``1418_right_repaired``, ``1439_right``: each calibrate
    output with its ``output.txt``) and ``talos_example.md``: all of it, or nothing on an error.

    Args:
        out: The output folder (absent or empty, unless ``force``).
        calibrate: Runs ``pinocal calibrate`` on an argument list (:data:`Calibrate`).
        seed: Seeds the cross-validation folds (and every other random choice of the runs).
        force: Replace what ``out`` holds.

    Raises:
        InvalidInput: ``out`` exists and is not empty, without ``force``.
        FileNotFoundError: example-robot-data's TALOS model is not installed.
    """
    out = Path(out).absolute()
    check_output_dir(out, force)  # before the work, not after
    urdf = urdf_path()
    with staged_output_dir(out, force) as staging:
        _write_data(staging / "data")

        def run(name: str, session: Session, *extra: str) -> Run:
            return _run(calibrate, staging, out, name, session, urdf, *extra, "--seed", str(seed))

        runs = (
            run("1354_left_cv5", LEFT, "--cv", str(FOLDS)),
            run("1418_right", FLIPS),
            run("1418_right_repaired", FLIPS, "--repair-flips"),
            run("1439_right", CHANGE),
        )
        report = format_report(*runs, urdf=urdf, seed=seed)
        write_text_atomic(staging / "talos_example.md", report)
    return Example(*runs, report=report)


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """A Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


def left_rows(record: Mapping) -> list[list[str]]:
    """The ladder's held-out errors in ``record`` (calibration.json), the pick marked."""
    selection = record["model_selection"]
    rows = []
    for row in selection["rows"]:
        label = row["label"]
        if label == selection["chosen"]:
            label = f"**{label}** (the default's pick)"
        ori = row["orientation_rms_mrad"]
        se = row.get("score_se_mm")
        rows.append(
            [
                label,
                str(row["n_estimated"]),
                f"{row['position_rms_mm']:.3f}",
                "" if ori is None else f"{ori:.2f}",
                f"{row['score_mm']:.3f}" + ("" if se is None else f" ± {se:.3f}"),
            ]
        )
    return rows


def chosen_row(record: Mapping) -> Mapping:
    """The row of the default's pick in ``record``'s model selection."""
    selection = record["model_selection"]
    return next(r for r in selection["rows"] if r["label"] == selection["chosen"])


def _left_section(left: Run, seed: int) -> list[str]:
    fit = left.record["fit"]["residuals"]["calibrated"]
    chosen = chosen_row(left.record)
    published = [
        [p.model, str(p.n_parameters), f"{p.cv_mm:.3f}", f"{p.train_mm:.3f} ({p.train_deg}°)"]
        for p in PUBLISHED
    ]
    return [
        f"## Left arm, session {LEFT.name}: {left.record['n_configurations']} static postures",
        "",
        f"`{left.command}` (exit {left.exit_code})",
        "",
        f"pinocal, {FOLDS}-fold cross-validation (seed {seed}), every level of the default "
        "ladder (`--error-model auto`):",
        "",
        *_table(LEFT_HEADER, left_rows(left.record)),
        "",
        f"The default's pick, `{chosen['label']}`, fitted on all the rows: residual RMS "
        f"{fit['position_rms_mm']:.3f} mm, {fit['orientation_rms_mrad']:.2f} mrad. Why this "
        f"model: {left.record['model_selection']['reason']}.",
        "",
        f"Which figures are held out: each row's {FOLDS}-fold figure is held out for that model "
        "(each fold's configurations predicted by the fit of the others), but the default chose "
        "its pick by these same scores, so the pick's figure is also *used for the choice*: "
        "slightly optimistic (the lowest of several noisy scores), by about one standard error "
        "at most. A model named with `--error-model` is not chosen, and its figure is held out.",
        "",
        f"The publisher's figures ({PUBLISHED_SOURCE}):",
        "",
        *_table(PUBLISHED_HEADER, published),
        "",
        f"Held-out position RMS: pinocal's default {chosen['position_rms_mm']:.3f} mm, the "
        f"publisher's full map {PUBLISHED[-1].cv_mm:.3f} mm. The parameter counts differ in what "
        "they count: pinocal's counts leave out the waist body's pose in the base (6, estimated in "
        "every model).",
    ]


def _flips_section(flips: Run, repaired: Run) -> list[str]:
    clusters = flips.record["frame_clusters"]["clusters"]
    rows = sorted(k for c in clusters for k in c["rows"])
    missed = sorted(set(FLIPPED_1418) - set(rows))
    down = repaired.record["robust"]["downweighted"]
    fit = repaired.record["fit"]["residuals"]["calibrated"]
    noise = repaired.record["noise"]
    return [
        f"## Right arm, session {FLIPS.name}: rows measured in a relabelled body",
        "",
        f"NOTES.md: {len(FLIPPED_1418)} of {flips.record['n_configurations']} rows report the "
        "end-effector body in a rotated frame (another marker labelling).",
        "",
        f"`{flips.command}`: exit {flips.exit_code} (no calibration), pinocal says:",
        "",
        "```",
        *_stderr_lines(flips.output),
        "```",
        "",
        f"Its {len(clusters)} clusters hold {len(rows)} of the {len(FLIPPED_1418)} rows "
        f"(rows {', '.join(map(str, rows))}, 0-based)"
        + (f"; not in a cluster: row(s) {', '.join(map(str, missed))}." if missed else "."),
        "",
        f"`{repaired.command}`: exit {repaired.exit_code}; each cluster gets its own "
        f"measured-frame transform; model `{repaired.record['model_selection']['chosen']}` "
        "(leave-one-configuration-out); noise estimated "
        f"{noise['sigma_position_mm']:.3g} mm, {noise['sigma_angle_deg']:.3g} deg; fit residual "
        f"RMS {fit['position_rms_mm']:.3f} mm (max {fit['position_max_mm']:.1f} mm); "
        f"{len(down)} measurement(s) down-weighted by the robust loss"
        + "".join(f"; pose {_poses(d)}: {d['reason']}" for d in down)
        + (" (the residual RMS includes it)" if len(down) == 1 else "")
        + (" (the residual RMS includes them)" if len(down) > 1 else "")
        + ".",
    ]


def _change_section(change: Run) -> list[str]:
    clusters = change.record["frame_clusters"]["clusters"]
    kinds = sorted({c["kind"] for c in clusters})
    down = change.record["robust"]["downweighted"]
    return [
        f"## Right arm, session {CHANGE.name}: the body redefined mid-run",
        "",
        "NOTES.md: from plateau 10 on, the end-effector body's origin sits ~90° further round the "
        "wrist axis; each part is consistent on its own.",
        "",
        f"`{change.command}`: exit {change.exit_code}, pinocal says:",
        "",
        "```",
        *_stderr_lines(change.output),
        "```",
        "",
        _sentence(
            f"Found: {', '.join(kinds) or 'nothing'}"
            + "".join(f"; down-weighted, pose {_poses(d)}: {d['reason']}" for d in down)
        )
        + " Exit status 1 is the answer here, not a failure of the example: one measured frame "
        "cannot explain both parts, so pinocal writes no corrected URDF (calibrate each part on "
        "its own).",
    ]


def _sentence(text: str) -> str:
    """``text`` ending in a full stop (a reason may end in its own question mark)."""
    return text if text.endswith((".", "?", "!")) else text + "."


def _poses(downweighted: Mapping) -> str:
    return ", ".join(map(str, downweighted["configurations"]))


def _stderr_lines(output: str) -> list[str]:
    """The lines of a run's output from its first ``pinocal calibrate:`` message on."""
    lines = output.rstrip().splitlines()
    first = next((k for k, line in enumerate(lines) if line.startswith("pinocal ")), len(lines))
    return lines[first:]


def format_report(left: Run, flips: Run, repaired: Run, change: Run, urdf: Path, seed: int) -> str:
    """``talos_example.md``: the left arm's table beside the publisher's, then the right arm."""
    lines = [
        "# pinocal on real data: TALOS torso + arm, Qualisys motion capture, 2022-03-15",
        "",
        "Data: recorded at LAAS-CNRS on the TALOS humanoid, published in the FIGAROH examples "
        "(github.com/thanhndv212/figaroh-examples); Copyright 2022-2023 CNRS, Toward SAS; "
        "Apache-2.0 (`data/LICENSE`, `data/NOTICE`). Measured: the end-effector body "
        "(on arm_<side>_7_link) in the waist body (on the base), one row per static posture "
        "(`data/*.csv`).",
        "",
        f"Robot model: `TALOS_URDF={urdf}` (example-robot-data). Each run's folder holds its "
        "calibration.json, report.html and output.txt.",
        "",
        *_left_section(left, seed),
        "",
        *_flips_section(flips, repaired),
        "",
        *_change_section(change),
    ]
    return "\n".join(lines) + "\n"
