"""simulate + calibrate (through the CLI) on every robot of pinocal's robots list; a markdown table.

For each robot: ``pinocal simulate`` (40 poses, ``--holdout`` configurations of the same robot),
then ``pinocal calibrate --validate`` on the held-out file, in a temporary folder. The table has
the measured frame chosen, the calibrated joints, both exit codes and the held-out relative-pose
error (RMS, position and orientation) of the calibrated and the nominal model.

Usage: python scripts/arms_table.py [--noise-free] [--holdout 20] [--robots ur5,kinova]
    [--groups embedded,arms,short chains]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import time
from pathlib import Path

from pinocal.cli import main as pinocal
from pinocal.model.catalogue import calibratable_robots
from pinocal.model.robot import load_robot


def run(name: str, folder: Path, noise: list[str], holdout: int) -> dict:
    """Simulate and calibrate one robot; the row of the table."""
    robot = load_robot(name)
    data = folder / f"{name}.csv"
    common = ["--robot", name]
    err = io.StringIO()
    start = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        simulate = pinocal(
            ["simulate", *common, "--holdout", str(holdout), *noise, "--out", str(data)]
        )
        calibrate = -1
        if simulate == 0:
            held = data.with_name(f"{name}.holdout.csv")
            out = folder / f"{name}-cal"
            calibrate = pinocal(
                ["calibrate", *common, "--data", str(data), "--validate", str(held)]
                + ["--out", str(out), "--quiet"]
            )
    row = {
        "robot": name,
        "frame": robot.camera_frame,
        "joints": robot.joint_names,
        "locked": robot.locked,
        "simulate": simulate,
        "calibrate": calibrate,
        "time_s": time.perf_counter() - start,
        "error": err.getvalue().strip().splitlines()[-1:] if simulate or calibrate else [],
    }
    record = folder / f"{name}-cal" / "calibration.json"
    if calibrate in (0, 1) and record.is_file():
        row["validation"] = _validation(json.loads(record.read_text()))
    return row


def _validation(record: dict) -> dict | None:
    """The held-out errors of calibration.json, {nominal, calibrated: {position_rms_mm, ...}}."""
    held = record.get("validation")
    if not isinstance(held, dict):
        return None
    return {k: held[k] for k in ("nominal", "calibrated") if isinstance(held.get(k), dict)}


def _figure(stats: dict | None, key: str) -> str:
    value = None if stats is None else stats.get(key)
    if value is None:  # unit-suffixed or nested keys in later schema versions
        value = next((v for k, v in (stats or {}).items() if k.startswith(key.split("_")[0])), None)
    return "–" if value is None else f"{value:.3g}"


def table(rows: list[dict]) -> str:
    """The markdown table of the rows."""
    lines = [
        "| robot | measured frame | calibrated joints | locked | exit simulate / calibrate "
        "| held-out RMS pos [mm] / ori [mrad], calibrated | nominal | time [s] |",
        "|---|---|---|---|---|---|---|---:|",
    ]
    for row in rows:
        v = row.get("validation") or {}
        cal, nom = v.get("calibrated"), v.get("nominal")
        joints = f"{len(row['joints'])}: {', '.join(row['joints'])}"
        lines.append(
            f"| {row['robot']} | {row['frame']} | {joints} | {', '.join(row['locked']) or '–'} "
            f"| {row['simulate']} / {row['calibrate']} "
            f"| {_figure(cal, 'position_rms_mm')} / {_figure(cal, 'orientation_rms_mrad')} "
            f"| {_figure(nom, 'position_rms_mm')} / {_figure(nom, 'orientation_rms_mrad')} "
            f"| {row['time_s']:.1f} |"
        )
    failures = [row for row in rows if row["simulate"] or row["calibrate"]]
    for row in failures:
        lines.append(f"\n{row['robot']}: {' '.join(row['error'])}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--noise-free", action="store_true", help="no camera noise")
    parser.add_argument("--holdout", type=int, default=20, help="held-out configurations")
    parser.add_argument("--robots", help="comma-separated names (default: the robots list)")
    parser.add_argument("--groups", default="embedded,arms,short chains", help="list groups")
    args = parser.parse_args(argv)
    groups = calibratable_robots()
    wanted = [g.strip() for g in args.groups.split(",")]
    names = args.robots.split(",") if args.robots else [n for g in wanted for n in groups[g]]
    noise = ["--noise-mm", "0", "--noise-deg", "0"] if args.noise_free else []
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            rows.append(run(name, Path(tmp), noise, args.holdout))
            print(f"{name}: exit {rows[-1]['simulate']} / {rows[-1]['calibrate']}", file=sys.stderr)
    print(
        f"Noise: {'none' if args.noise_free else 'default (0.8 mm, 0.1 deg per axis)'}; "
        f"40 poses x 10 repetitions; {args.holdout} held-out configurations.\n"
    )
    print(table(rows))
    return int(any(row["simulate"] or row["calibrate"] for row in rows))


if __name__ == "__main__":
    sys.exit(main())
