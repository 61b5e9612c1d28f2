"""Deliberately broken but well-formed data sets, and what ``pinocal calibrate`` says of each.

Every file parses; each is wrong the way real data go wrong (joint units or order, the frame,
the observation kind, the noise, gross outliers). For each: the exit code and first line of the
message with the default robust loss (huber) and with ``--robust off``, and the held-out position
error of the calibrated model (from calibration.json, also written when the fit is rejected).

Usage: python scripts/broken_data.py [--markdown] [--n-poses N]
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import json
import logging
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from pinocal.cli import main as pinocal
from pinocal.model.robot import load_robot

ROBOT = "ur5"
FLIP = pin.SE3(pin.utils.rotate("z", np.pi), np.zeros(3))  # about the plate normal
Rows = list[list[str]]


@dataclass(frozen=True)
class Case:
    """A broken data set: an edit of the clean file's rows and extra calibrate arguments."""

    name: str
    edit: Callable[[Rows, np.random.Generator], Rows] | None = None
    args: tuple[str, ...] = ()
    data: str = "camera"  # which clean file: camera (target-in-camera) or tracker


def _joint_columns(head: list[str]) -> list[int]:
    names = load_robot(ROBOT).joint_names
    return [head.index(name) for name in names]


def _degrees(rows: Rows, rng: np.random.Generator) -> Rows:
    columns = _joint_columns(rows[0])
    for row in rows[1:]:
        for i in columns:
            row[i] = repr(float(np.rad2deg(float(row[i]))))
    return rows


def _swapped(rows: Rows, rng: np.random.Generator) -> Rows:
    a, b = _joint_columns(rows[0])[3:5]  # wrist_1 and wrist_2 (the same limits)
    for row in rows[1:]:
        row[a], row[b] = row[b], row[a]
    return rows


def _bad_configurations(rows: Rows, rng: np.random.Generator) -> list[int]:
    ids = sorted({int(row[0]) for row in rows[1:]})
    count = max(1, round(0.05 * len(ids)))
    return sorted(int(k) for k in rng.choice(ids[:-1], count, replace=False))


def _flips(rows: Rows, rng: np.random.Generator) -> Rows:
    head, bad = rows[0], set(_bad_configurations(rows, rng))
    quat = [head.index(c) for c in ("qx", "qy", "qz", "qw")]
    for row in rows[1:]:
        if int(row[0]) in bad:
            x, y, z, w = (float(row[i]) for i in quat)
            turned = pin.Quaternion(w, x, y, z) * pin.Quaternion(FLIP.rotation)
            for i, v in zip(quat, (turned.x, turned.y, turned.z, turned.w), strict=True):
                row[i] = repr(float(v))
    return rows


def _neighbours(rows: Rows, rng: np.random.Generator) -> Rows:
    columns, bad = _joint_columns(rows[0]), set(_bad_configurations(rows, rng))
    first = {}
    for row in rows[1:]:
        first.setdefault(int(row[0]), row)
    for row in rows[1:]:
        if int(row[0]) in bad:
            nxt = first[int(row[0]) + 1]
            for i in columns:
                row[i] = nxt[i]
    return rows


def _wild_row(rows: Rows, rng: np.random.Generator) -> Rows:
    row = rows[1 + int(rng.integers(len(rows) - 1))]
    x = rows[0].index("x")
    row[x] = repr(float(row[x]) + 0.05)  # one repetition 50 mm off
    return rows


CASES = (
    Case("clean"),
    Case("joints in degrees", _degrees),
    Case("two joint columns swapped", _swapped),
    Case("wrong camera frame (wrist_2_link)", None, ("--frame", "wrist_2_link")),
    Case(
        "tool-in-tracker data fitted as target-in-camera",
        None,
        ("--observation", "target-in-camera"),
        "tracker",
    ),
    Case(
        "target-in-camera data fitted as tool-in-tracker",
        None,
        ("--observation", "tool-in-tracker"),
    ),
    Case("noise assumed 10x too small", None, ("--noise-mm", "0.08", "--noise-deg", "0.01")),
    Case("5% target flips (180 deg about the normal)", _flips),
    Case("5% joints of the neighbouring configuration", _neighbours),
    Case("a single wild row (one repetition +50 mm)", _wild_row),
)


def simulate(folder: Path, kind: str, n: int) -> tuple[Path, Path]:
    """Clean calibration and held-out files of ``kind``."""
    path = folder / f"{kind}.csv"
    observation = "target-in-camera" if kind == "camera" else "tool-in-tracker"
    args = ["simulate", "--robot", ROBOT, "--observation", observation, "--n-poses", str(n)]
    args += ["--repetitions", "3", "--holdout", "30", "--seed", "1", "--out", str(path)]
    with contextlib.redirect_stdout(io.StringIO()):
        assert pinocal(args) == 0
    return path, path.with_name(f"{kind}.holdout.csv")


def run(case: Case, files: dict, folder: Path, robust: str) -> dict:
    """Calibrate one case; its exit code, first message line and held-out error."""
    data, holdout = files[case.data]
    if case.edit is not None:
        rows = case.edit(list(csv.reader(data.open())), np.random.default_rng(7))
        data = folder / f"{abs(hash(case.name))}.csv"
        with data.open("w", newline="") as f:
            csv.writer(f).writerows(rows)
    out = folder / f"out-{abs(hash((case.name, robust)))}"
    observation = "target-in-camera" if case.data == "camera" else "tool-in-tracker"
    args = ["calibrate", "--robot", ROBOT, "--observation", observation, *case.args]
    args += ["--data", str(data), "--validate", str(holdout), "--robust", robust]
    args += ["--out", str(out), "--force", "-q"]
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
        try:
            code: int | str = pinocal(args)
        except Exception as exc:  # noqa: BLE001 (a crash is a row of the table: a bug to show)
            return {"code": "crash", "message": f"crash: {type(exc).__name__}: {exc}",
                    "held_out_mm": None}
    errors = [line for line in stderr.getvalue().splitlines() if "error:" in line]
    record_path = out / "calibration.json"
    record = json.loads(record_path.read_text()) if record_path.exists() else None
    if errors:
        message = errors[0].split("error: ", 1)[1]
    elif record is not None:
        down = len((record.get("robust") or {}).get("downweighted", []))
        scale = record["goodness_of_fit"]["residual_scale"]
        message = f"ok: residual {scale:.2f} x noise, {down} down-weighted"
    else:
        message = ""
    held = None
    if record is not None and record.get("validation"):
        held = record["validation"]["calibrated"]["position_rms_mm"]
    return {"code": code, "message": message, "held_out_mm": held}


def table(results: list[tuple[str, dict, dict]], markdown: bool) -> str:
    head = ["data set", "exit", "exit (off)", "held-out mm", "held-out mm (off)", "message"]
    rows = [
        [
            name,
            str(a["code"]),
            str(b["code"]),
            "-" if a["held_out_mm"] is None else f"{a['held_out_mm']:.3f}",
            "-" if b["held_out_mm"] is None else f"{b['held_out_mm']:.3f}",
            a["message"][:110],
        ]
        for name, a, b in results
    ]
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    return "\n".join(
        "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in [head, *rows]
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", action="store_true", help="print a markdown table")
    parser.add_argument("--n-poses", type=int, default=40, help="configurations (default 40)")
    args = parser.parse_args(argv)
    logging.disable(logging.WARNING)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        files = {kind: simulate(folder, kind, args.n_poses) for kind in ("camera", "tracker")}
        results = []
        for case in CASES:
            a = run(case, files, folder, "huber")
            b = run(case, files, folder, "off")
            results.append((case.name, a, b))
            print(f"{case.name}: {a['code']} / {b['code']}", file=sys.stderr, flush=True)
    print(table(results, args.markdown))
    return 0


if __name__ == "__main__":
    sys.exit(main())
