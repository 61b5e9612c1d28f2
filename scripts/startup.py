"""Start-up and end-to-end wall times of pinocal as a user sees them, each run as a process.

Rows (median of ``--runs``, default 5): ``python -c pass`` (the interpreter's floor),
``python -c "import numpy, scipy.linalg, pinocchio"`` (the libraries any such tool loads),
``python -c "import pinocal"``, ``pinocal --help``, and ``pinocal calibrate`` on ur5 40 x 10
(simulated once first) with and without ``--no-report``; then the ratio of ``calibrate`` to the
libraries' import, as pairs of processes run one after the other (median of the pair ratios: a
machine busy in one pair is busy for both of its runs; issue 26 asks for ≤ 2.0 with the report),
and the same pairs' CPU-time ratios (user + system: on a loaded machine the wall times measure
the machine more than pinocal).
The row "+ pinocal's modules of calibrate" imports, after the libraries, every pinocal module a
``calibrate`` run with its report loads (listed by one run, in the order it loaded them); its
differences from the libraries' import, wall and CPU time, in pairs of processes, are the import
cost of pinocal's own modules.
The breakdown of ``calibrate`` comes from
the stage wall times it writes in ``timing.json`` (robot, read, fit, urdf, report); "start-up" is
the rest (interpreter and imports). One ``python -X importtime`` run lists the heavy libraries it
loads, with their cumulative import times. ``scripts/benchmark.py`` times its end-to-end CLI rows
with the same helpers (:func:`walls`, :func:`calibrate_runs` and the ``*_command`` builders).

    python scripts/startup.py [--runs 5] [--out startup.md] [--compare DIR]

``--compare`` times, in pairs, this pinocal's calibrate imports and calibrate against another
source tree's (``mkdir /tmp/main && git archive main | tar -x -C /tmp/main``): the ms a change
saves, on the same machine load.

Processes run as on a user's machine: with Python's bytecode cache (an installed package has its
``.pyc`` files; ``PYTHONDONTWRITEBYTECODE``, set in some sandboxes and CI images, would make every
run compile pinocal's sources again, ~0.1-0.2 s), kept in ``PYTHONPYCACHEPREFIX`` (a folder of the
temporary directory) so that the source tree is not written.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

PYTHON = sys.executable
PINOCAL = [PYTHON, "-m", "pinocal.cli"]  # the console script is the same main()
STAGES = ("robot", "read", "fit", "urdf", "write", "report")
LIBRARIES = [PYTHON, "-c", "import numpy, scipy.linalg, pinocchio"]
HEAVY = (
    "numpy",
    "pinocchio",
    "scipy",
    "scipy.linalg",
    "scipy.stats",
    "scipy.optimize",
    "matplotlib",
)
HEAVY += ("matplotlib.pyplot", "yourdfpy", "trimesh", "numba", "tqdm", "example_robot_data", "cv2")


PYCACHE = str(Path(tempfile.gettempdir()) / "pinocal-startup-pycache")  # reused: it is a cache
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
ENV["PYTHONPYCACHEPREFIX"] = PYCACHE


def env_of(root: Path | None) -> dict[str, str]:
    """:data:`ENV`, with the pinocal of the checkout ``root`` first on the path (None: as
    installed)."""
    return ENV if root is None else {**ENV, "PYTHONPATH": str(root.resolve())}


def wall(cmd: list[str], env: dict[str, str] = ENV) -> float:
    """Wall time of one process [s]; fails loudly if the command fails."""
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    return time.perf_counter() - start


def walls(cmd: list[str], runs: int) -> list[float]:
    """Wall times [s] of ``runs`` processes, after one untimed run (file cache, .pyc files)."""
    wall(cmd)
    return [wall(cmd) for _ in range(runs)]


def median_wall(cmd: list[str], runs: int) -> float:
    return statistics.median(walls(cmd, runs))


def simulate_command(out: Path, n: int = 40, repetitions: int = 10, seed: int = 0) -> list[str]:
    """``pinocal simulate`` of the ur5 with n configurations x repetitions, seeded, to out."""
    cmd = [*PINOCAL, "simulate", "--robot", "ur5", "--n-poses", str(n)]
    return cmd + ["--repetitions", str(repetitions), "--seed", str(seed), "--out", str(out)]


def calibrate_command(data: Path, out: Path, no_report: bool) -> list[str]:
    """``pinocal calibrate`` of the ur5 from data into out (overwritten), quiet."""
    cmd = [*PINOCAL, "calibrate", "--robot", "ur5", "--data", str(data), "--out", str(out)]
    return cmd + ["--force", "-q"] + (["--no-report"] if no_report else [])


def demo_command(out: Path, seed: int = 0) -> list[str]:
    """``pinocal demo`` (the paper on the space arm, report included) into out, quiet."""
    return [*PINOCAL, "demo", "--out", str(out), "--seed", str(seed), "--force", "-q"]


def calibrate_runs(data: Path, out: Path, runs: int, no_report: bool) -> tuple[list[float], dict]:
    """Wall times [s] of ``runs`` ``pinocal calibrate`` processes (after one untimed run) and the
    median of each stage in timing.json, with "start-up" (the rest of the median wall time) first.
    """
    cmd = calibrate_command(data, out, no_report)
    wall(cmd)
    times, stages = [], {name: [] for name in STAGES}
    for _ in range(runs):
        times.append(wall(cmd))
        timing = json.loads((out / "timing.json").read_text()).get("stages_s", {})
        for name in STAGES:
            if name in timing:
                stages[name].append(timing[name])
    med = statistics.median(times)
    breakdown = {name: statistics.median(v) for name, v in stages.items() if v}
    breakdown = {"start-up": med - sum(breakdown.values()), **breakdown}
    return times, breakdown


def loaded_modules(data: Path, out: Path, env: dict[str, str] = ENV) -> list[str]:
    """pinocal's modules that ``pinocal calibrate`` (with its report) loads, in the order it
    loaded them (one run, in a process of its own)."""
    argv = calibrate_command(data, out, no_report=False)[3:]
    code = (
        f"import sys\nfrom pinocal.cli import main\nassert main({argv!r}) == 0\n"
        "print(' '.join(m for m in sys.modules if m.split('.')[0] == 'pinocal'))"
    )
    proc = subprocess.run([PYTHON, "-c", code], capture_output=True, text=True, check=True, env=env)
    return proc.stdout.split()


def modules_command(modules: list[str]) -> list[str]:
    """The libraries' import, then ``modules``."""
    return [*LIBRARIES[:2], f"{LIBRARIES[2]}\nimport {', '.join(modules)}"]


def in_process_command(modules: list[str]) -> list[str]:
    """The libraries' import, then (timed in the process, printed on stderr: wall and CPU [s])
    ``modules`` and ``pinocal calibrate --help``'s parser: pinocal's own start-up, without the
    interpreter's and the libraries' noise."""
    code = (
        f"{LIBRARIES[2]}\nimport sys, time\nwall, cpu = time.perf_counter(), time.process_time()\n"
        f"import {', '.join(modules)}\nfrom pinocal.cli import main\n"
        "try:\n    main(['calibrate', '--help'])\nexcept SystemExit:\n    pass\n"
        "print(time.perf_counter() - wall, time.process_time() - cpu, file=sys.stderr)"
    )
    return [*LIBRARIES[:2], code]


def in_process(cmd: list[str], env: dict[str, str] = ENV, which: int = 1) -> float:
    """The time [s] an :func:`in_process_command` prints (``which``: 0 wall, 1 CPU)."""
    proc = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env)
    return float(proc.stderr.split()[which])


def cpu(cmd: list[str], env: dict[str, str] = ENV) -> float:
    """CPU time (user + system) of one process [s]: less of the machine's load than its wall."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime


def cpu_ratio_pairs(cmd: list[str], baseline: list[str], pairs: int) -> list[float]:
    """CPU-time ratios cmd / baseline of ``pairs`` pairs of processes (after one untimed run of
    each), each pair run back to back."""
    cpu(cmd), cpu(baseline)
    return [cpu(cmd) / cpu(baseline) for _ in range(pairs)]


def difference_pairs(
    measure: Callable[[list[str]], float], cmd: list[str], baseline: list[str], pairs: int
) -> list[float]:
    """``measure(cmd) - measure(baseline)`` [s] of ``pairs`` pairs of processes run back to back
    (``measure``: :func:`wall` or :func:`cpu`), after one untimed run of each."""
    measure(cmd), measure(baseline)
    return [measure(cmd) - measure(baseline) for _ in range(pairs)]


def ratio_pairs(cmd: list[str], baseline: list[str], pairs: int) -> list[float]:
    """Wall-time ratios cmd / baseline of ``pairs`` pairs of processes (after one untimed run
    of each), each pair run back to back."""
    wall(cmd), wall(baseline)
    ratios = []
    for _ in range(pairs):
        ratios.append(wall(cmd) / wall(baseline))
    return ratios


def heavy_imports(cmd: list[str]) -> dict[str, float]:
    """Cumulative import time [s] of each heavy library a command loads (one -X importtime run)."""
    proc = subprocess.run(
        [PYTHON, "-X", "importtime", *cmd[1:]], capture_output=True, text=True, check=True, env=ENV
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


def _pair(
    measure: Callable[..., float], this: list[str], that: tuple[list[str], dict], swap: bool
) -> tuple[float, float]:
    """``measure`` of ``this`` and of ``that`` (a command and its environment), one after the
    other; ``swap``: ``that`` first (alternate pairs: neither goes first always)."""
    if swap:
        second = measure(*that)
        return measure(this), second
    first = measure(this)
    return first, measure(*that)


def compare_lines(root: Path, data: Path, out: Path, runs: int) -> list[str]:
    """This pinocal against the source tree ``root``'s (e.g. ``git archive`` of main): the import
    of the modules each one's ``calibrate`` loads, and ``calibrate`` with its report, in ``runs``
    pairs of processes run back to back (each first in every other pair), wall and CPU time."""
    envs = (ENV, env_of(root))
    modules = [loaded_modules(data, out, env) for env in envs]
    rows = {
        "import of calibrate's modules": [modules_command(m) for m in modules],
        "the same and the parser, in process": [in_process_command(m) for m in modules],
        "pinocal calibrate ur5 40 x 10": [calibrate_command(data, out, no_report=False)] * 2,
    }
    lines = [
        "",
        f"this tree against --compare {root} ({len(modules[0])} against {len(modules[1])} "
        f"pinocal modules), median of {runs} pairs [ms]:",
        "| command | time | this | --compare | this - --compare |",
        "|---|---|---:|---:|---:|",
    ]
    for label, (this, that) in rows.items():
        measures = (("wall", wall), ("CPU", cpu))
        if "in process" in label:
            measures = (("wall", functools.partial(in_process, which=0)), ("CPU", in_process))
        for name, measure in measures:
            measure(this), measure(that, envs[1])
            pairs = [_pair(measure, this, (that, envs[1]), k % 2 == 1) for k in range(runs)]
            a, b = (statistics.median(v) * 1e3 for v in zip(*pairs, strict=True))
            d = statistics.median(x - y for x, y in pairs) * 1e3
            lines.append(f"| `{label}` | {name} | {a:.0f} | {b:.0f} | {d:+.0f} |")
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="runs per row (median; default 5)")
    parser.add_argument("--out", type=Path, help="also write the table to this file")
    parser.add_argument(
        "--compare",
        type=Path,
        metavar="DIR",
        help="also time calibrate's imports and calibrate against the pinocal of this source "
        "tree (e.g. main's), in pairs",
    )
    args = parser.parse_args()
    rows = [
        ("python -c pass", median_wall([PYTHON, "-c", "pass"], args.runs), ""),
        (
            'python -c "import pinocal"',
            median_wall([PYTHON, "-c", "import pinocal"], args.runs),
            "≤ 0.25",
        ),
        ("pinocal --help", median_wall([*PINOCAL, "--help"], args.runs), "≤ 0.3"),
        (
            'python -c "import numpy, scipy.linalg, pinocchio"',
            median_wall(LIBRARIES, args.runs),
            "",
        ),
    ]
    ratios, cpu_ratios = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "ur5.csv"
        subprocess.run(simulate_command(data), check=True, stdout=subprocess.DEVNULL, env=ENV)
        modules = loaded_modules(data, Path(tmp) / "cal")
        rows.append(
            (
                f"+ pinocal's {len(modules)} modules of calibrate",
                median_wall(modules_command(modules), args.runs),
                "",
            )
        )
        own = {
            f: difference_pairs(f, modules_command(modules), LIBRARIES, args.runs)
            for f in (wall, cpu)
        }
        breakdowns = {}
        for no_report in (False, True):
            label = "pinocal calibrate ur5 40 x 10" + (" --no-report" if no_report else "")
            times, breakdowns[label] = calibrate_runs(data, Path(tmp) / "cal", args.runs, no_report)
            rows.append((label, statistics.median(times), "≤ 0.8" if no_report else ""))
        for no_report in (False, True):
            label = "pinocal calibrate ur5 40 x 10" + (" --no-report" if no_report else "")
            cmd = calibrate_command(data, Path(tmp) / "cal", no_report)
            ratios[label] = ratio_pairs(cmd, LIBRARIES, args.runs)
            cpu_ratios[label] = cpu_ratio_pairs(cmd, LIBRARIES, args.runs)
        heavy = heavy_imports(calibrate_command(data, Path(tmp) / "cal", no_report=True))
        compared = (
            []
            if args.compare is None
            else compare_lines(args.compare, data, Path(tmp) / "cal", args.runs)
        )
    lines = [f"median of {args.runs} runs, as processes ({sys.platform}, {PYTHON})", ""]
    lines += ["| command | wall [s] | target [s] |", "|---|---:|---:|"]
    lines += [f"| `{name}` | {t:.3f} | {target} |" for name, t, target in rows]
    for label, breakdown in breakdowns.items():
        lines += ["", f"breakdown of `{label}` [s]: "]
        lines += ["| " + " | ".join(breakdown) + " |", "|" + "---:|" * len(breakdown)]
        lines += ["| " + " | ".join(f"{v:.3f}" for v in breakdown.values()) + " |"]
    for kind, found in (("wall", ratios), ("CPU", cpu_ratios)):
        lines += ["", f"{kind}-time ratio to the libraries' import, median of {args.runs} pairs:"]
        lines += ["| command | ratio | pairs | target |", "|---|---:|---|---:|"]
        for label, r in found.items():
            pairs = ", ".join(f"{v:.2f}" for v in r)
            target = "" if "no-report" in label else "≤ 2.0"
            lines.append(f"| `{label}` | {statistics.median(r):.2f} | {pairs} | {target} |")
    lines += [
        "",
        f"import of pinocal's {len(modules)} modules of calibrate after the libraries, median of "
        f"{args.runs} pairs: {statistics.median(own[wall]) * 1e3:+.0f} ms wall, "
        f"{statistics.median(own[cpu]) * 1e3:+.0f} ms CPU",
    ]
    lines += ["", "heavy libraries loaded by `calibrate --no-report` (cumulative import time [s]):"]
    lines += [", ".join(f"{name} {t:.3f}" for name, t in heavy.items())]
    lines += compared
    table = "\n".join(lines)
    print(table)
    if args.out:
        args.out.write_text(table + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
