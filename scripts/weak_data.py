"""Weak data sets through the CLI: simulate + calibrate with plain flags, and whether the result is
one a physicist would sign.

For each case: ``pinocal simulate`` (with ``--holdout``), then ``pinocal calibrate --truth``
with no other flag; the table has the exit code, LM's iterations, the largest estimate of the arm
(the measured frame's mount excepted) [mm, mrad], the position error against the truth
(absolute and relative views, nominal -> identified) [mm], and the predicted workspace error
[mm]. The targets (issue 19): exit 0, every estimate within 30 mm / 50 mrad, absolute error no
worse than nominal, relative at least 2x better, predicted <= 5 mm.

Which figures chose: none of the table's. The default chooses by leave-one-configuration-out
errors of the training data; the figures against the truth are at other (reference)
configurations and were not used for the choice.

Usage: python scripts/weak_data.py [--markdown] [--cases so101-1,xarm7-tracker]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
from pathlib import Path

from pinocal.cli import main as pinocal

#: name: (robot, simulate arguments)
CASES = {
    "so101-1": ("so101", ["--n-poses", "30", "--repetitions", "3", "--seed", "1"]),
    "so101-2": ("so101", ["--n-poses", "30", "--repetitions", "3", "--seed", "2"]),
    "so101-3": ("so101", ["--n-poses", "30", "--repetitions", "3", "--seed", "3"]),
    "xarm7-tracker": (
        "xarm7",
        ["--observation", "tool-in-tracker", "--n-poses", "40", "--repetitions", "3"]
        + ["--seed", "5"],
    ),
    "kinova": ("kinova", ["--n-poses", "30", "--repetitions", "3", "--seed", "1"]),
    "z1": ("z1", ["--n-poses", "30", "--repetitions", "3", "--seed", "1"]),
    "panda-1-marker": (
        "panda",
        ["--observation", "point-in-tracker", "--n-markers", "1", "--n-poses", "40"]
        + ["--repetitions", "3", "--seed", "1"],
    ),
}


def observation(arguments: list[str]) -> list[str]:
    """The ``--observation`` flag of the simulate arguments, for calibrate."""
    if "--observation" not in arguments:
        return []
    i = arguments.index("--observation")
    return arguments[i : i + 2]


def run(name: str, folder: Path) -> dict:
    """Simulate and calibrate one case; its row."""
    robot, arguments = CASES[name]
    data = folder / f"{name}.csv"
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        code = pinocal(
            ["simulate", "--robot", robot, *arguments, "--holdout", "10", "--out", str(data)]
        )
        assert code == 0, f"simulate {name} failed"
        out = folder / f"{name}-cal"
        code = pinocal(
            ["calibrate", "--robot", robot, *observation(arguments), "--data", str(data)]
            + ["--truth", str(data.with_name(f"{name}.truth.json")), "--out", str(out)]
            + ["--no-report", "--quiet"]
        )
    record = json.loads((out / "calibration.json").read_text())
    lengths = [
        abs(r["estimate"]) * 1e3
        for r in record["parameter_table"]
        if r["unit"] == "m" and "_mount." not in r["name"]
    ]
    angles = [
        abs(r["estimate"]) * 1e3
        for r in record["parameter_table"]
        if r["unit"] == "rad" and "_mount." not in r["name"]
    ]
    errors = record["truth_comparison"]["errors"]
    return {
        "case": name,
        "exit": code,
        "nit": record["fit"]["nit"],
        "estimated": len(record["estimated"]),
        "max_length_mm": max(lengths, default=0.0),
        "max_angle_mrad": max(angles, default=0.0),
        "absolute": [errors[k]["absolute"]["position_rms_mm"] for k in ("nominal", "identified")],
        "relative": [errors[k]["relative"]["position_rms_mm"] for k in ("nominal", "identified")],
        "predicted_mm": record["predicted_error"]["workspace"]["position_rms_mm"],
        "noise": record["noise"],
        "error_model": record["error_model"],
    }


def verdict(row: dict) -> bool:
    """Whether a row meets the issue's targets."""
    (a0, a1), (r0, r1) = row["absolute"], row["relative"]
    return (
        row["exit"] == 0
        and row["max_length_mm"] <= 30
        and row["max_angle_mrad"] <= 50
        and a1 <= a0
        and r1 <= r0 / 2
        and row["predicted_mm"] <= 5
    )


def main(argv: list[str] | None = None) -> int:
    """Run the cases and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default=",".join(CASES), help="comma-separated case names")
    parser.add_argument("--markdown", action="store_true", help="a markdown table")
    args = parser.parse_args(argv)
    head = (
        "| case | exit | LM it | model (estimated) | max length / angle [mm, mrad] | "
        "absolute nominal -> calibrated [mm] | relative [mm] | predicted [mm] | met |"
    )
    print(head if args.markdown else head.replace("|", " "))
    if args.markdown:
        print("|" + "---|" * 9)
    failed = 0
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.cases.split(","):
            row = run(name, Path(tmp))
            ok = verdict(row)
            failed += not ok
            (a0, a1), (r0, r1) = row["absolute"], row["relative"]
            print(
                f"| {name} | {row['exit']} | {row['nit']} | {row['error_model']} "
                f"({row['estimated']}) | {row['max_length_mm']:.2f} / "
                f"{row['max_angle_mrad']:.2f} | {a0:.3f} -> {a1:.3f} | {r0:.3f} -> {r1:.3f} | "
                f"{row['predicted_mm']:.3f} | {'yes' if ok else 'NO'} |",
                flush=True,
            )
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
