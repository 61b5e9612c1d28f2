"""How ``pinocal simulate`` scales with the number of configurations, and whether it still writes
what another source tree writes.

For each N of ``--n`` (default 1000 3000 9000), ``pinocal simulate --robot ur5 --n-poses N
--repetitions 1 --seed 0`` as a process (wall and CPU time, median of ``--runs``), as ratios
against baselines measured in the same run:

- the libraries' import (``python -c "import numpy, scipy.linalg, pinocchio"``, a process);
- the work: in this process, the N configurations' measurements (Pinocchio's camera pose and the
  noise of each, ``simulate_raw``) and the file's text (``format_measurements``), CPU time: what
  any simulate of N configurations does, the search for configurations that see the target aside;

then the CPU time of each step of one simulate in this process (inclusive: the plate's placement,
the search, the measurements, the text) and, with ``--compare DIR`` (another source tree, e.g. an
older commit's ``git archive``, run on ``PYTHONPATH``), the same command on it (``--compare-runs``,
default 1: the old search took minutes), its ratio to this tree's, and whether every file both
wrote is byte-identical (md5).

``--cases`` (with ``--compare``) runs :data:`CASES` on both trees: robots (ur5, panda, so101,
space_arm, TIAGo's two chains), every observation kind, repetitions, compliance, payload,
held-out files, mount errors, pixels with rendered images; each line says whether all files
written are identical, and the two trees' wall times. BLAS runs one thread
(``OPENBLAS_NUM_THREADS=1`` unless set), as in ``scripts/scale.py``.

    git archive <commit> | tar -x -C /tmp/old
    python scripts/simulate_scale.py --compare /tmp/old [--runs 3] [--n 9000] [--cases]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy: see scripts/scale.py

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PINOCAL = [sys.executable, "-m", "pinocal.cli"]
LIBRARIES = [sys.executable, "-c", "import numpy, scipy.linalg, pinocchio"]
#: The steps of one simulate timed in this process (module, function), in the order they run.
STEPS = (
    ("pinocal.workflows.pipeline", "place_plate"),
    ("pinocal.simulation.camera", "sample_calibration_configurations"),
    ("pinocal.workflows.pipeline", "simulate_raw"),
    ("pinocal.observations.datafile", "format_measurements"),
)
UR5 = ("--robot", "ur5")
TIAGO = ("--robot", "tiago", "--frame", "xtion_rgb_optical_frame", "--target-frame")
#: ``--cases``: name and flags (``{px}``: the pixels kind's target and intrinsics, ``{out}``:
#: the case's folder).
CASES = (
    ("ur5 400 x 3, held out", (*UR5, "--n-poses", "400", "--repetitions", "3", "--seed", "1",
                               "--holdout", "50")),
    ("ur5 compliance 2", (*UR5, "--n-poses", "300", "--repetitions", "1", "--seed", "2",
                          "--compliance-scale", "2")),
    ("ur5 payload", (*UR5, "--n-poses", "200", "--compliance-scale", "1", "--payload-kg", "2",
                     "--payload-com", "0,0,0.05", "--seed", "3")),
    ("ur5 mount, offset", (*UR5, "--n-poses", "200", "--seed", "6", "--mount-error-deg", "1",
                           "--offset", "0,0,0.05,0,0,0.1")),
    ("panda", ("--robot", "panda", "--n-poses", "400", "--repetitions", "1", "--seed", "0")),
    ("panda offsets x 2", ("--robot", "panda", "--n-poses", "300", "--repetitions", "2",
                           "--seed", "5", "--error-model", "offsets")),
    ("so101 x 3", ("--robot", "so101", "--n-poses", "300", "--repetitions", "3", "--seed", "0")),
    ("so101 held out", ("--robot", "so101", "--n-poses", "200", "--seed", "7", "--holdout", "30")),
    ("space_arm dh", ("--robot", "space_arm", "--error-model", "dh", "--n-poses", "300",
                      "--seed", "0")),
    ("space_arm x 2", ("--robot", "space_arm", "--n-poses", "300", "--seed", "4",
                       "--repetitions", "2")),
    ("ur5 tool-in-tracker", (*UR5, "--observation", "tool-in-tracker", "--n-poses", "500",
                             "--seed", "0", "--repetitions", "2")),
    ("ur5 tool-in-tracker compliance", (*UR5, "--observation", "tool-in-tracker", "--n-poses",
                                        "300", "--seed", "9", "--compliance-scale", "2")),
    ("panda point-in-tracker", ("--robot", "panda", "--observation", "point-in-tracker",
                                "--n-poses", "300", "--n-markers", "4", "--seed", "1")),
    ("ur5 pixels, held out", (*UR5, "--observation", "pixels", "{px}", "--n-poses", "200",
                              "--seed", "0", "--holdout", "20")),
    ("ur5 pixels all views x 2", (*UR5, "--observation", "pixels", "{px}", "--all-views",
                                  "--n-poses", "200", "--seed", "2", "--repetitions", "2")),
    ("ur5 pixels images", (*UR5, "--observation", "pixels", "{px}", "--n-poses", "4", "--seed",
                           "1", "--repetitions", "1", "--images", "{out}/img")),
    ("tiago two chains", (*TIAGO, "arm_tool_link", "--target-offset", "0,0,0,1.619,0,-1.716",
                          "--n-poses", "100", "--seed", "3", "--error-model", "offsets")),
)  # fmt: skip


def cpu_children() -> float:
    """CPU time [s] (user + system) of the finished child processes so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run(args: list[str], folder: Path, pythonpath: str | None = None) -> dict:
    """Wall and CPU time [s] of one process run in ``folder`` (made empty first), and the md5 of
    every file it wrote there."""
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    if folder.exists():
        subprocess.run(["rm", "-rf", str(folder)], check=True)
    folder.mkdir(parents=True)
    cpu, start = cpu_children(), time.perf_counter()
    # cwd: the output folder, not the checkout (``-m`` puts the cwd first on sys.path, where a
    # checkout's own pinocal would win over PYTHONPATH)
    done = subprocess.run(args, cwd=folder, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} exited {done.returncode}: {done.stderr[-500:]}")
    files = sorted(p for p in folder.rglob("*") if p.is_file())
    digest = {str(p.relative_to(folder)): hashlib.md5(p.read_bytes()).hexdigest() for p in files}
    return {"wall_s": wall, "cpu_s": cpu_children() - cpu, "md5": digest}


def simulate_args(n: int, out: Path) -> list[str]:
    """The issue's command at N configurations."""
    flags = [*UR5, "--n-poses", str(n), "--repetitions", "1", "--seed", "0"]
    return [*PINOCAL, "simulate", *flags, "--out", str(out / "data.csv"), "-q"]


def import_baseline(runs: int) -> tuple[float, float]:
    """Median wall and CPU time [s] of the libraries' import, after one untimed run."""
    with tempfile.TemporaryDirectory() as tmp:
        found = [run(LIBRARIES, Path(tmp) / "x", str(ROOT)) for _ in range(runs + 1)][1:]
    return statistics.median(r["wall_s"] for r in found), statistics.median(
        r["cpu_s"] for r in found
    )


def work_baseline(data: Path) -> float:
    """CPU time [s] of the measurements and the text of the configurations of ``data`` (a
    simulate's file), with its truth's plate, the faster of two."""
    import pinocchio as pin

    from pinocal.model.robot import load_robot
    from pinocal.observations.datafile import format_measurements, read_measurements
    from pinocal.simulation.camera import NoiseModel, Plate, simulate_raw

    robot = load_robot("ur5")
    qs = read_measurements(data, robot).qs
    truth = json.loads(data.with_name(data.stem + ".truth.json").read_text())
    plate = Plate(pin.XYZQUATToSE3(np.array(truth["plate_pose"])))
    times = []
    for seed in range(2):
        start = time.process_time()
        raw = simulate_raw(robot, plate, qs, np.random.default_rng(seed), NoiseModel(), 1)
        format_measurements(qs, raw, robot)
        times.append(time.process_time() - start)
    return min(times)


def step_profile(n: int, out: Path) -> tuple[float, dict[str, tuple[float, int]]]:
    """CPU time [s] of one simulate of n in this process, and each of :data:`STEPS`' inclusive
    CPU time [s] and calls (scripts/scale.py's profiler)."""
    from scale import profiled

    from pinocal.cli import main

    out.mkdir(parents=True, exist_ok=True)
    argv = [*simulate_args(n, out)[len(PINOCAL) :], "--force"]
    return profiled(tuple(STEPS), ("pinocal.jobs.simulate",), lambda: main(argv))


def scale_table(args: argparse.Namespace, tmp: Path) -> list[str]:
    """The docstring's table for each N, and the steps of the largest."""
    imports, imports_cpu = import_baseline(max(args.runs, 3))
    lines = [
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; baseline: libraries' "
        f"import {imports:.3f} s wall, {imports_cpu:.3f} s CPU",
        "",
        "| N | tree | runs | wall [s] | CPU [s] | CPU / import | work CPU [s] "
        "| CPU / (import + work) | CPU / this tree's | files identical |",
        "|---:|---|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for n in args.n:
        mine = [
            run(simulate_args(n, tmp / f"new{n}"), tmp / f"new{n}", str(ROOT))
            for _ in range(args.runs)
        ]
        work = work_baseline(tmp / f"new{n}" / "data.csv")
        rows = [("this tree", mine)]
        if args.compare is not None:
            old = [
                run(simulate_args(n, tmp / f"old{n}"), tmp / f"old{n}", str(args.compare))
                for _ in range(args.compare_runs)
            ]
            rows.append((f"--compare {args.compare}", old))
        cpu_mine = statistics.median(r["cpu_s"] for r in mine)
        for label, found in rows:
            wall = statistics.median(r["wall_s"] for r in found)
            cpu = statistics.median(r["cpu_s"] for r in found)
            same = "" if found is mine else str(found[0]["md5"] == mine[0]["md5"])
            lines.append(
                f"| {n} | {label} | {len(found)} | {wall:.2f} | {cpu:.2f} | "
                f"{cpu / imports_cpu:.1f} | {work:.2f} | {cpu / (imports_cpu + work):.1f} | "
                f"{cpu / cpu_mine:.1f} | {same} |"
            )
    cpu, steps = step_profile(max(args.n), tmp / "profile")
    lines += ["", f"one simulate of {max(args.n)} in this process: {cpu:.2f} s CPU", ""]
    lines += ["| step (inclusive) | calls | CPU [s] | share |", "|---|---:|---:|---:|"]
    for _, name in STEPS:
        if name in steps:
            t, k = steps[name]
            lines.append(f"| {name} | {k} | {t:.2f} | {t / cpu:.0%} |")
    return lines


def pixel_files(folder: Path) -> list[str]:
    """``--target`` and ``--intrinsics`` of the tests' chessboard and camera, written in folder."""
    sys.path.insert(0, str(ROOT / "tests"))
    from conftest import PIXEL_CAMERA, PIXEL_TARGET

    folder.mkdir(parents=True, exist_ok=True)
    (folder / "target.json").write_text(json.dumps(PIXEL_TARGET))
    (folder / "cam.yaml").write_text(PIXEL_CAMERA)
    return ["--target", str(folder / "target.json"), "--intrinsics", str(folder / "cam.yaml")]


def cases_table(compare: Path, tmp: Path) -> list[str]:
    """Each of :data:`CASES` on both trees: identical files or not, and the wall times."""
    px = pixel_files(tmp / "camera")
    lines = ["", "| case | files | identical | wall [s] | --compare wall [s] |"]
    lines.append("|---|---:|---|---:|---:|")
    for k, (name, flags) in enumerate(CASES):
        found = []
        for side, path in (("new", str(ROOT)), ("old", str(compare))):
            out = tmp / f"case{k}" / side
            argv = []
            for flag in flags:
                argv += px if flag == "{px}" else [flag.replace("{out}", str(out))]
            command = [*PINOCAL, "simulate", *argv, "--out", str(out / "data.csv"), "-q"]
            found.append(run(command, out, path))
        new, old = found
        same = new["md5"] == old["md5"]
        lines.append(
            f"| {name} | {len(new['md5'])} | {same} | {new['wall_s']:.2f} | {old['wall_s']:.2f} |"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[1000, 3000, 9000])
    parser.add_argument("--runs", type=int, default=1, help="simulate processes per N")
    parser.add_argument("--compare", type=Path, help="another source tree, on PYTHONPATH")
    parser.add_argument("--compare-runs", type=int, default=1, help="its processes per N")
    parser.add_argument("--cases", action="store_true", help="CASES on both trees (--compare)")
    args = parser.parse_args(argv)
    if args.cases and args.compare is None:
        parser.error("--cases needs --compare DIR")
    if args.compare is not None:
        args.compare = args.compare.resolve()
    with tempfile.TemporaryDirectory() as tmp:
        lines = scale_table(args, Path(tmp))
        if args.cases:
            lines += cases_table(args.compare, Path(tmp))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
