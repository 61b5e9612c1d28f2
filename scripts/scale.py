"""How ``pinocal calibrate`` scales with the number of configurations: time and peak memory.

For N configurations of the UR5 (target-in-camera, 1 measurement each) and the plate and adjacent
formulations: the end-to-end wall time and peak resident memory of ``pinocal calibrate`` (fit,
covariance, goodness of fit, robust loss, corrected URDF, report) measured by ``/usr/bin/time -v``
in a fresh process, its stage times from timing.json, and where the fit's time goes (the
library steps timed in this process).

Configurations: visible ones sampled once, then repeated with a small joint jitter (±2 deg), so
that 10,000 need no 10,000-fold visibility search.

Usage: python scripts/scale.py [--n 400 2000 10000] [--markdown]
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[400, 2000, 10000])
    parser.add_argument("--formulations", nargs="+", default=["plate", "adjacent"])
    args = parser.parse_args(argv)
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
