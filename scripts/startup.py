"""Start-up and end-to-end wall times of pinocal as a user sees them, each run as a process.

Rows (median of ``--runs``, default 5): ``python -c pass`` (the interpreter's floor),
``python -c "import pinocal"``, ``pinocal --help``, and ``pinocal calibrate`` on ur5 40 x 10
(simulated once first) with and without ``--no-report``. The breakdown of ``calibrate`` comes from
the stage wall times it writes in ``timing.json`` (robot, read, fit, urdf, report); "start-up" is
the rest (interpreter and imports). One ``python -X importtime`` run lists the heavy libraries it
loads, with their cumulative import times.

    python scripts/startup.py [--runs 5] [--out startup.md]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PYTHON = sys.executable
PINOCAL = [PYTHON, "-m", "pinocal.cli"]  # the console script is the same main()
STAGES = ("robot", "read", "fit", "urdf", "report")
HEAVY = (
    "numpy",
    "pinocchio",
    "scipy",
    "scipy.linalg",
    "scipy.stats",
    "scipy.optimize",
    "matplotlib",
)
HEAVY += ("matplotlib.pyplot", "yourdfpy", "trimesh", "numba", "tqdm", "example_robot_data")


def wall(cmd: list[str]) -> float:
    """Wall time of one process [s]; fails loudly if the command fails."""
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def median_wall(cmd: list[str], runs: int) -> float:
    wall(cmd)  # warm the file cache (and .pyc files) first
    return statistics.median(wall(cmd) for _ in range(runs))


def calibrate_rows(data: Path, out: Path, runs: int, no_report: bool) -> tuple[float, dict]:
    """Median wall time of ``pinocal calibrate`` and the median of each stage in timing.json."""
    cmd = [*PINOCAL, "calibrate", "--robot", "ur5", "--data", str(data), "--out", str(out)]
    cmd += ["--force", "-q"] + (["--no-report"] if no_report else [])
    wall(cmd)
    walls, stages = [], {name: [] for name in STAGES}
    for _ in range(runs):
        walls.append(wall(cmd))
        timing = json.loads((out / "timing.json").read_text()).get("stages_s", {})
        for name in STAGES:
            if name in timing:
                stages[name].append(timing[name])
    med = statistics.median(walls)
    breakdown = {name: statistics.median(v) for name, v in stages.items() if v}
    breakdown = {"start-up": med - sum(breakdown.values()), **breakdown}
    return med, breakdown


def heavy_imports(cmd: list[str]) -> dict[str, float]:
    """Cumulative import time [s] of each heavy library a command loads (one -X importtime run)."""
    proc = subprocess.run(
        [PYTHON, "-X", "importtime", *cmd[1:]], capture_output=True, text=True, check=True
    )
    found = {}
    for line in proc.stderr.splitlines():
        parts = line.split("|")
        if len(parts) != 3 or not parts[1].strip().isdigit():
            continue
        name = parts[2].strip()
        if name in HEAVY and name not in found:
            found[name] = int(parts[1]) * 1e-6
    return found


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="runs per row (median; default 5)")
    parser.add_argument("--out", type=Path, help="also write the table to this file")
    args = parser.parse_args()
    rows = [
        ("python -c pass", median_wall([PYTHON, "-c", "pass"], args.runs), ""),
        (
            'python -c "import pinocal"',
            median_wall([PYTHON, "-c", "import pinocal"], args.runs),
            "≤ 0.25",
        ),
        ("pinocal --help", median_wall([*PINOCAL, "--help"], args.runs), "≤ 0.3"),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "ur5.csv"
        simulate = [*PINOCAL, "simulate", "--robot", "ur5", "--n-poses", "40"]
        subprocess.run(
            [*simulate, "--repetitions", "10", "--seed", "0", "--out", str(data)],
            check=True,
            stdout=subprocess.DEVNULL,
        )
        breakdowns = {}
        for no_report in (False, True):
            label = "pinocal calibrate ur5 40 x 10" + (" --no-report" if no_report else "")
            med, breakdowns[label] = calibrate_rows(data, Path(tmp) / "cal", args.runs, no_report)
            rows.append((label, med, "≤ 0.8" if no_report else ""))
        cal = [*PINOCAL, "calibrate", "--robot", "ur5", "--data", str(data)]
        heavy = heavy_imports(
            [*cal, "--out", str(Path(tmp) / "cal"), "--force", "-q", "--no-report"]
        )
    lines = [f"median of {args.runs} runs, as processes ({sys.platform}, {PYTHON})", ""]
    lines += ["| command | wall [s] | target [s] |", "|---|---:|---:|"]
    lines += [f"| `{name}` | {t:.3f} | {target} |" for name, t, target in rows]
    for label, breakdown in breakdowns.items():
        lines += ["", f"breakdown of `{label}` [s]: "]
        lines += ["| " + " | ".join(breakdown) + " |", "|" + "---:|" * len(breakdown)]
        lines += ["| " + " | ".join(f"{v:.3f}" for v in breakdown.values()) + " |"]
    lines += ["", "heavy libraries loaded by `calibrate --no-report` (cumulative import time [s]):"]
    lines += [", ".join(f"{name} {t:.3f}" for name, t in heavy.items())]
    table = "\n".join(lines)
    print(table)
    if args.out:
        args.out.write_text(table + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
