"""Monte Carlo study of the paper's case 2 (40 x 10, 20 reference configurations) over seeds.

For each seed it simulates the case once and identifies it with LM, the paper's literal PSO, and
PSO variants; it prints, per solver, the median [min, max] over seeds of the aligned reference
errors and compares them with the paper's Table 5 (2.744 mm, 2.255 mrad).

Usage: python scripts/paper_study.py [--seeds 10] [--first-seed 0] [--case case2]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from tqdm import tqdm

from pinocal.fit.solvers import PSOOptions
from pinocal.report.validation import ErrorStats
from pinocal.simulation.scenario import paper_scenario
from pinocal.workflows.demo import run_case

PAPER = {"case1": None, "case2": (2.744, 2.255)}
VARIANTS = {
    "pso (paper: w 0.72, 500 it)": ("pso", PSOOptions()),
    "pso, w 0.9->0.4, 2000 it": (
        "pso",
        PSOOptions(inertia=0.9, inertia_end=0.4, max_iterations=2000),
    ),
    "pso+lm (paper PSO, then LM)": ("pso+lm", PSOOptions()),
    # What the mm / mrad scaling does: the same PSO in SI units (Vmax 2.1 m or rad per step).
    "pso in SI units (m, rad)": (
        "pso",
        PSOOptions(length_unit=1.0, angle_unit=1.0, search_range=0.01),
    ),
    "pso in 0.1 mm / 0.1 mrad units": (
        "pso",
        PSOOptions(length_unit=1e-4, angle_unit=1e-4, search_range=100.0),
    ),
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--case", default="case2", choices=("case1", "case2"))
    args = parser.parse_args(argv)
    scenario = paper_scenario()
    case = next(c for c in scenario.cases if c.name == args.case)
    rows: dict[str, list[ErrorStats]] = {"lm": [], "nominal": []}
    rows.update({label: [] for label in VARIANTS})
    for seed in tqdm(range(args.first_seed, args.first_seed + args.seeds), desc="seeds"):
        run = run_case(scenario, case, seed, methods=("lm",))
        rows["lm"].append(ErrorStats.of(*run.reference_errors["lm"]["aligned"]))
        rows["nominal"].append(ErrorStats.of(*run.reference_errors["nominal"]["aligned"]))
        for label, (method, options) in VARIANTS.items():
            variant = run_case(scenario, case, seed, methods=(method,), pso=options)
            rows[label].append(ErrorStats.of(*variant.reference_errors[method]["aligned"]))
        print(
            f"seed {seed}: lm {rows['lm'][-1].position_max_mm:.3f} mm, "
            + ", ".join(
                f"{k.split(' ')[0]} {v[-1].position_max_mm:.3f}"
                for k, v in rows.items()
                if k in VARIANTS
            ),
            flush=True,
        )
    print(
        f"\n{case.name}: {case.n_calibration} x {case.repetitions}, {case.n_reference} reference "
        f"configurations, seeds {args.first_seed}..{args.first_seed + args.seeds - 1}, "
        "aligned view, median [min, max] over seeds"
    )
    print(f"{'solver':32} {'max position [mm]':>26} {'max orientation [mrad]':>26}")
    for label, stats in rows.items():
        pos = np.array([s.position_max_mm for s in stats])
        ori = np.array([s.orientation_max_mrad for s in stats])
        print(f"{label:32} {_summary(pos):>26} {_summary(ori):>26}")
    if PAPER[case.name]:
        print(
            f"{'paper (Table 5, one run)':32} {PAPER[case.name][0]:>26.3f} "
            f"{PAPER[case.name][1]:>26.3f}"
        )
    return 0


def _summary(values: np.ndarray) -> str:
    return f"{np.median(values):.3f} [{values.min():.3f}, {values.max():.3f}]"


if __name__ == "__main__":
    sys.exit(main())
