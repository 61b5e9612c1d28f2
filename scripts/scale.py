"""How ``pinocal calibrate`` scales with the number of configurations: time and peak memory.

For N configurations of the UR5 (target-in-camera, 1 measurement each) and the plate and adjacent
formulations: the end-to-end wall time and peak resident memory of ``pinocal calibrate`` (fit,
covariance, goodness of fit, robust loss, corrected URDF, report) measured by ``/usr/bin/time -v``
in a fresh process, its stage times from timing.json, and where the fit's time goes (the
library steps timed in this process).

Configurations: visible ones sampled once, then repeated with a small joint jitter (±2 deg), so
that 10,000 need no 10,000-fold visibility search.

Usage: python scripts/scale.py [--n 400 2000 10000] [--markdown]

``--stages`` (issue 26's speed target) instead times plain ``pinocal calibrate`` (the model ladder
included) of one data set, by stage, as ratios against baselines measured in the same run:

- the libraries' import (``python -c "import numpy, scipy.linalg, pinocchio"``, a process);
- the solve: one Levenberg-Marquardt fit of the generic model to the data (in this process);

then the end-to-end wall and CPU time of the ``calibrate`` process (``--runs``, median) and of
the same command on another source tree (``--compare DIR``, e.g. an older commit's ``git
archive``, on ``PYTHONPATH``: before and after in one run), and the inclusive wall time and call
count of each library step of one ``calibrate`` run in this process. BLAS runs one thread
(``OPENBLAS_NUM_THREADS=1`` unless set): on a loaded 2-core machine OpenBLAS's spinning threads
make a 54,000 x 48 product 300 times slower, which measures the machine, not pinocal.

    python scripts/scale.py --stages --data ur5_9000.csv [--compare DIR] [--runs 3]

(``ur5_9000.csv`` from ``pinocal simulate --robot ur5 --n-poses 9000 --repetitions 1 --seed 0
--out ur5_9000.csv``; without ``--data``, 9,000 configurations made as above.)
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy: see the docstring

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PINOCAL = [sys.executable, "-m", "pinocal.cli"]


def make_data(path: Path, n: int, seed: int = 0) -> None:
    """A measurement file of n configurations of the UR5 with random errors (1 repetition)."""
    from pinocal.model.robot import load_robot
    from pinocal.observations.datafile import write_measurements
    from pinocal.simulation.camera import (
        NoiseModel,
        sample_calibration_configurations,
        simulate_raw,
    )
    from pinocal.workflows.pipeline import make_error_model, place_plate, random_errors

    robot = load_robot("ur5")
    model = make_error_model(robot, "generic")
    rng = np.random.default_rng(seed)
    p_true = random_errors(model, rng, 1e-3, np.deg2rad(0.2))
    plate = place_plate(robot, rng)
    base = sample_calibration_configurations(robot, plate, min(n, 200), rng)
    qs = base[rng.integers(len(base), size=n)] + rng.uniform(
        -1, 1, (n, base.shape[1])
    ) * np.deg2rad(2)
    low, high = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    qs = np.clip(qs, low, high)
    raw = simulate_raw(model.apply(p_true), plate, qs, rng, NoiseModel(), 1)
    write_measurements(path, qs, raw, robot)


def run_cli(data: Path, out: Path, formulation: str) -> dict:
    """Wall time [s], peak RSS [MB], exit code and stage times of one calibrate process."""
    args = ["/usr/bin/time", "-v", *PINOCAL, "calibrate", "--robot", "ur5", "--data", str(data)]
    args += ["--formulation", formulation, "--out", str(out), "--force", "-q"]
    done = subprocess.run(args, capture_output=True, text=True, cwd=ROOT)
    wall = re.search(r"Elapsed \(wall clock\) time.*: (?:(\d+):)?(\d+):([\d.]+)", done.stderr)
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", done.stderr)
    h, m, s = (float(g) if g else 0.0 for g in wall.groups())
    timing_path = out / "timing.json"
    stages = json.loads(timing_path.read_text()).get("stages_s", {}) if timing_path.exists() else {}
    return {
        "code": done.returncode,
        "wall_s": 3600 * h + 60 * m + s,
        "peak_mb": int(rss.group(1)) / 1024,
        "stages": stages,
        "stderr": [line for line in done.stderr.splitlines() if "error" in line][:1],
    }


def profile(data: Path, formulation: str) -> dict[str, float]:
    """Wall time [s] of each library step of a calibration, in this process."""
    from pinocal.fit.goodness import assess
    from pinocal.fit.identifiability import analyse, consistent_problem
    from pinocal.fit.problem import Problem, default_kw
    from pinocal.fit.robust import RobustOptions, robust_calibrate
    from pinocal.fit.uncertainty import covariance
    from pinocal.model.robot import load_robot
    from pinocal.observations.datafile import read_measurements
    from pinocal.simulation.camera import NoiseModel
    from pinocal.workflows.pipeline import (
        PREDICT_SEED,
        check_identifiable,
        make_error_model,
        predicted_errors,
        start_parameters,
    )

    out, clock = {}, [time.perf_counter()]

    def lap(name: str) -> None:
        now = time.perf_counter()
        out[name] = now - clock[0]
        clock[0] = now

    robot = load_robot("ur5")
    model = make_error_model(robot, "generic")
    noise = NoiseModel()
    measurements = read_measurements(data, robot)
    lap("read")
    p0 = start_parameters(model, measurements, "target-in-camera", "hand-eye")
    lap("hand-eye start")
    full = Problem(model, measurements, formulation, None, default_kw(noise), p0)
    ident = analyse(consistent_problem(full))
    check_identifiable(full, ident, np.random.default_rng(0))
    lap("identifiability")
    fit = robust_calibrate(full.with_free(ident.free), noise, RobustOptions("huber"))
    lap("LM + robust (huber)")
    uncertainty = covariance(fit.problem, fit.result.x, noise)
    lap("covariance")
    assess(fit.problem, fit.result.x, noise, uncertainty.residual_scale)
    lap("goodness of fit")
    predicted_errors(fit.problem, fit.result.x, uncertainty, np.random.default_rng(PREDICT_SEED))
    lap("predicted errors")
    return out


#: The library steps of ``calibrate`` timed by :func:`stage_profile` (module, function), in the
#: order they first run; the times are inclusive (a ladder fit contains its start and its robust
#: fit), and every module that imported a function by name is patched too.
STEPS = (
    ("pinocal.workflows.pipeline", "check_configurations"),
    ("pinocal.workflows.noise_estimate", "estimate_noise"),
    ("pinocal.workflows.crossval", "choose"),
    ("pinocal.workflows.ladder", "fit"),
    ("pinocal.workflows.select_loo", "loo_row"),
    ("pinocal.workflows.pipeline", "run_calibration"),
    ("pinocal.workflows.noise_estimate", "fit_noise"),
    ("pinocal.workflows.start", "start_parameters"),
    ("pinocal.fit.identifiability", "analyse"),
    ("pinocal.fit.precision", "precise_set"),
    ("pinocal.fit.robust", "robust_calibrate"),
    ("pinocal.fit.solvers.lm", "solve_lm"),
    ("pinocal.fit.uncertainty", "covariance"),
    ("pinocal.fit.uncertainty", "whitened_noise_blocks"),
    ("pinocal.fit.goodness", "assess"),
    ("pinocal.workflows.pipeline", "frame_clusters"),
    ("pinocal.workflows.errors", "predicted_errors"),
)
LABELS = {"choose": "the ladder (choose)", "fit": "ladder fits (ladder.fit)"}


def cpu_children() -> float:
    """CPU time [s] (user + system) of the finished child processes so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def calibrate_process(data: Path, out: Path, pythonpath: str | None = None) -> dict:
    """Wall and CPU time [s] of one plain ``pinocal calibrate`` process, and its stages."""
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    cmd = [*PINOCAL, "calibrate", "--robot", "ur5", "--data", str(data), "--out", str(out)]
    cpu, start = cpu_children(), time.perf_counter()
    # cwd: out's folder, not the checkout (``-m`` puts the cwd first on sys.path: PYTHONPATH
    # would lose to the checkout's own pinocal)
    subprocess.run(
        [*cmd, "--force", "-q"], check=True, cwd=out.parent, env=env, capture_output=True
    )
    wall = time.perf_counter() - start
    stages = json.loads((out / "timing.json").read_text()).get("stages_s", {})
    return {"wall_s": wall, "cpu_s": cpu_children() - cpu, "stages": stages}


def import_baseline(runs: int) -> tuple[float, float]:
    """Median wall and CPU time [s] of the libraries' import (``scripts/startup.py``'s
    baseline), after one untimed run."""
    cmd = [sys.executable, "-c", "import numpy, scipy.linalg, pinocchio"]
    walls, cpus = [], []
    for _ in range(runs + 1):
        cpu, start = cpu_children(), time.perf_counter()
        subprocess.run(cmd, check=True)
        walls.append(time.perf_counter() - start)
        cpus.append(cpu_children() - cpu)
    return statistics.median(walls[1:]), statistics.median(cpus[1:])


def solve_baseline(data: Path) -> float:
    """CPU time [s] of one LM fit of the generic model to the data (plate, no robust loss),
    the faster of two (the first also loads what the process had not loaded yet)."""
    from pinocal.fit.problem import Problem
    from pinocal.fit.solvers.lm import solve_lm
    from pinocal.model.robot import load_robot
    from pinocal.observations.datafile import read_measurements
    from pinocal.workflows.pipeline import make_error_model

    robot = load_robot("ur5")
    problem = Problem(make_error_model(robot, "generic"), read_measurements(data, robot), "plate")
    times = []
    for _ in range(2):
        start = time.process_time()
        solve_lm(problem)
        times.append(time.process_time() - start)
    return min(times)


def stage_profile(data: Path, out: Path) -> tuple[float, dict[str, tuple[float, int]]]:
    """CPU time [s] of one ``calibrate`` in this process, and each of :data:`STEPS`' inclusive
    CPU time [s] and calls (CPU, not wall: a loaded machine's waits are not pinocal's)."""
    from pinocal.cli import main

    argv = ["calibrate", "--robot", "ur5", "--data", str(data), "--out", str(out), "--force"]
    modules = ("pinocal.jobs.calibrate", "pinocal.cli.calibrate")
    return profiled(STEPS, modules, lambda: main([*argv, "-q"]))


def profiled(
    steps: tuple[tuple[str, str], ...], modules: tuple[str, ...], run: Callable[[], object]
) -> tuple[float, dict[str, tuple[float, int]]]:
    """CPU time [s] of ``run()`` in this process, and each step's (``(module, function)``)
    inclusive CPU time [s] and calls, every pinocal module's reference to it timed (``modules``:
    imported first, so that their references exist). scripts/simulate_scale.py uses it too."""
    import importlib

    for module in {m for m, _ in steps} | set(modules):
        importlib.import_module(module)
    totals: dict[str, list[float]] = {}

    def timed(name: str, function):  # noqa: ANN001, ANN202
        @functools.wraps(function)
        def wrapper(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
            start = time.process_time()
            try:
                return function(*args, **kwargs)
            finally:
                entry = totals.setdefault(name, [0.0, 0])
                entry[0] += time.process_time() - start
                entry[1] += 1

        return wrapper

    patched = []
    for module_name, name in steps:
        original = getattr(sys.modules[module_name], name)
        wrapper = timed(name, original)
        for module in [m for k, m in sys.modules.items() if k.startswith("pinocal")]:
            if getattr(module, name, None) is original:
                patched.append((module, name, original))
                setattr(module, name, wrapper)
    start = time.process_time()
    try:
        run()
    finally:
        for module, name, original in patched:
            setattr(module, name, original)
    cpu = time.process_time() - start
    return cpu, {name: (t, int(n)) for name, (t, n) in totals.items()}


def stages_table(args: argparse.Namespace) -> int:
    """``--stages``: the module docstring's table, printed as markdown."""
    with tempfile.TemporaryDirectory() as tmp:
        data = None if args.data is None else args.data.resolve()  # the processes run elsewhere
        if data is None:
            data = Path(tmp) / "ur5.csv"
            make_data(data, args.n[0])
        imports, imports_cpu = import_baseline(max(args.runs, 3))
        solve = solve_baseline(data)
        trees = {"this tree": None}
        if args.compare is not None:
            trees[f"--compare {args.compare}"] = str(args.compare)
        runs: dict[str, list[dict]] = {label: [] for label in trees}
        for _ in range(args.runs):  # interleaved: a busy machine is busy for both
            for label, path in trees.items():
                runs[label].append(calibrate_process(data, Path(tmp) / "cal", path))
        wall, steps = stage_profile(data, Path(tmp) / "profile")
    lines = [
        f"data: {data}; OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; "
        f"baselines: libraries' import {imports:.3f} s wall, {imports_cpu:.3f} s CPU; the solve "
        f"(one LM fit, generic) {solve:.3f} s CPU",
        "",
        "| `pinocal calibrate` process | wall [s] | CPU [s] | wall / import | CPU / import CPU "
        "| CPU / solve | fit stage [s] |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for label, found in runs.items():
        w = statistics.median(r["wall_s"] for r in found)
        c = statistics.median(r["cpu_s"] for r in found)
        fit = statistics.median(r["stages"].get("fit", float("nan")) for r in found)
        lines.append(
            f"| {label} (median of {len(found)}) | {w:.2f} | {c:.2f} | {w / imports:.1f} "
            f"| {c / imports_cpu:.1f} | {c / solve:.1f} | {fit:.2f} |"
        )
    lines += ["", f"one `calibrate` in this process: {wall:.2f} s CPU", ""]
    lines += ["| step (inclusive) | calls | CPU [s] | / solve | share |"]
    lines += ["|---|---:|---:|---:|---:|"]
    for _, name in STEPS:
        if name in steps:
            t, n = steps[name]
            label = LABELS.get(name, name)
            lines.append(f"| {label} | {n} | {t:.2f} | {t / solve:.1f} | {t / wall:.0%} |")
    print("\n".join(lines))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[400, 2000, 10000])
    parser.add_argument("--formulations", nargs="+", default=["plate", "adjacent"])
    parser.add_argument("--stages", action="store_true", help="the by-stage table (docstring)")
    parser.add_argument("--data", type=Path, help="--stages: the measurement file (ur5)")
    parser.add_argument("--compare", type=Path, help="--stages: another source tree to time")
    parser.add_argument("--runs", type=int, default=1, help="--stages: calibrate processes each")
    args = parser.parse_args(argv)
    if args.stages:
        if args.data is None:
            args.n = [9000]
        return stages_table(args)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.n:
            data = Path(tmp) / f"ur5_{n}.csv"
            start = time.perf_counter()
            make_data(data, n)
            print(f"N = {n}: data in {time.perf_counter() - start:.1f} s", file=sys.stderr)
            for formulation in args.formulations:
                cli = run_cli(data, Path(tmp) / f"out_{n}_{formulation}", formulation)
                steps = profile(data, formulation)
                rows.append((n, formulation, cli, steps))
                print(f"  {formulation}: {cli['wall_s']:.1f} s", file=sys.stderr, flush=True)
    head = ("N", "formulation", "exit", "wall [s]", "peak RSS [MB]", "stages [s] (CLI)")
    print("| " + " | ".join((*head, "fit steps [s] (library)")) + " |")
    print("|---|---|---|---|---|---|---|")
    for n, formulation, cli, steps in rows:
        stages = ", ".join(f"{k} {v:.2f}" for k, v in cli["stages"].items())
        fit = ", ".join(f"{k} {v:.2f}" for k, v in steps.items())
        print(
            f"| {n} | {formulation} | {cli['code']} | {cli['wall_s']:.1f} | {cli['peak_mb']:.0f} "
            f"| {stages} | {fit} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
