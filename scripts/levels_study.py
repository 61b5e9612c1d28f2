"""Issue 11 study: does ``--error-model auto`` pick the true level, does a prior help, the ladder.

1. ur5 and panda, truth drawn from each level (1 mm / 0.2 deg per parameter), tool-in-tracker data,
   40 configurations, 5-fold CV: how often ``auto`` picks the true level, or a smaller one whose
   held-out score is within one paired standard error of the true level's (the rule of
   :func:`pinocal.workflows.crossval.pick`).
2. 15 configurations (point-in-tracker, 3 markers), generic truth: held-out error with a prior at
   the truth's tolerances (1 mm, 0.2 deg) against no prior.
3. The ladder on the lift arm (robots/lift_arm: prismatic torso lift + 7 revolute joints),
   point-in-tracker, 40 training and 60 new held-out configurations.

Held-out errors are RMS over held-out entries in the tracker frame, with the fixed frames of the
fit; "model error" is against noise-free held-out data (the truth), "measured" against noisy
data (what a user sees). Sensor noise 0.8 mm per axis, 0.1 deg per angle, 1 repetition.
Which figures chose: the 5-fold CV scores are what ``auto`` chose by (*used for the choice*); the
"new held-out" configurations of sections 2 and 3 were never seen by the fit or the choice.

Usage: python scripts/levels_study.py [--seeds 10] [--out levels_study.md]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from pinocal.fit.scores import paired
from pinocal.model.error_models.levels import LEVELS
from pinocal.model.robot import load_robot
from pinocal.observations.datafile import format_measurements, format_points, parse_measurements
from pinocal.simulation.camera import NoiseModel, Plate
from pinocal.simulation.sensors import default_tracker, random_markers
from pinocal.workflows.crossval import ONE_SE, Candidate, fit, ladder, select
from pinocal.workflows.pipeline import (
    make_error_model,
    random_errors,
    sensor_errors,
    simulate_dataset,
)

LIFT_ARM = Path(__file__).resolve().parents[1] / "robots" / "lift_arm" / "lift_arm.urdf"
NOISE, EXACT = NoiseModel(), NoiseModel(0.0, 0.0)


def dataset(robot, level, kind, seed):  # noqa: ANN001, ANN201
    """A scenario: truth from ``level``, a tracker, markers, and a sampler of data sets."""
    rng = np.random.default_rng(seed)
    frame = Plate(default_tracker(robot, rng))
    markers = random_markers(3, rng) if kind == "point-in-tracker" else None
    truth = make_error_model(robot, level)
    p_true = random_errors(truth, rng, 1e-3, np.deg2rad(0.2))

    def sample(n: int, noise: NoiseModel = NOISE, qs: np.ndarray | None = None):  # noqa: ANN202
        data = simulate_dataset(truth, p_true, frame, n, 1, noise, rng, kind, markers, qs)
        fmt = format_points if kind == "point-in-tracker" else format_measurements
        return parse_measurements(fmt(data.qs, data.raw, robot), robot, observation=kind)

    return sample


def auto_study(robots: dict, seeds: int, out: list[str]) -> None:
    kind = "tool-in-tracker"
    out += [
        f"## 1. `auto` against the true level ({kind}, 40 configurations, 5-fold CV, "
        f"the one-SE rule; the scores were used for the choice)",
        "",
        "| robot | truth | picks (per seed) | true level, or smaller within 1 paired SE | mean "
        "CV score per level [mm] (frames, offsets, dh, generic; used for the choice) |",
        "|---|---|---|---|---|",
    ]
    for name, robot in robots.items():
        for level in LEVELS:
            picks, ok, scores = [], 0, []
            for seed in range(seeds):
                data = dataset(robot, level, kind, 100 + seed)(40)
                sel = select(robot, data, kind, NOISE, ladder(None), np.random.default_rng(seed), 5)
                score = {row.candidate.level: row.score_mm for row in sel.rows}
                by_level = {row.candidate.level: row for row in sel.rows}
                pick = sel.best.level
                d, se = paired(by_level[level].scores, by_level[pick].scores)
                smaller_tied = LEVELS.index(pick) < LEVELS.index(level) and d <= ONE_SE * se
                ok += pick == level or smaller_tied
                picks.append(pick)
                scores.append([score[lv] for lv in LEVELS])
            mean = ", ".join(f"{s:.3f}" for s in np.mean(scores, axis=0))
            out.append(f"| {name} | {level} | {' '.join(picks)} | {ok}/{seeds} | {mean} |")
            print(out[-1], flush=True)
    out.append("")


def prior_study(robots: dict, seeds: int, out: list[str]) -> None:
    from pinocal.fit.prior import PriorSpec

    kind, spec = "point-in-tracker", PriorSpec(1e-3, np.deg2rad(0.2))
    out += [
        f"## 2. Prior (1 mm, 0.2 deg) against none: generic truth, 15 configurations, {kind}",
        "",
        "| robot | model error, no prior [mm] | with prior [mm] | seeds where the prior is "
        "lower | measured held-out, no prior [mm] | with prior [mm] |",
        "|---|---|---|---|---|---|",
    ]
    for name, robot in robots.items():
        model_err = {None: [], "prior": []}
        measured = {None: [], "prior": []}
        for seed in range(seeds):
            sample = dataset(robot, "generic", kind, 200 + seed)
            train = sample(15)
            noisy = sample(60)
            exact = sample(60, EXACT, noisy.qs)
            for label, prior in ((None, None), ("prior", spec)):
                problem, x = fit(robot, Candidate("generic", prior), train, kind, "plate", NOISE)
                model_err[label].append(sensor_errors(problem, x, exact)["position_rms_mm"])
                measured[label].append(sensor_errors(problem, x, noisy)["position_rms_mm"])
        wins = int(np.sum(np.array(model_err["prior"]) < np.array(model_err[None])))
        out.append(
            f"| {name} | {np.mean(model_err[None]):.3f} | {np.mean(model_err['prior']):.3f} | "
            f"{wins}/{seeds} | {np.mean(measured[None]):.3f} | {np.mean(measured['prior']):.3f} |"
        )
        print(out[-1], flush=True)
    out.append("")


def ladder_study(out: list[str]) -> None:
    from pinocal.fit.prior import PriorSpec

    robot = load_robot(LIFT_ARM, "tool0")
    kind = "point-in-tracker"
    sample = dataset(robot, "generic", kind, 300)
    train, noisy = sample(40), sample(60)
    exact = sample(60, EXACT, noisy.qs)
    sel = select(
        robot,
        train,
        kind,
        NOISE,
        ladder(PriorSpec(1e-3, np.deg2rad(0.2))),
        np.random.default_rng(0),
        5,
    )
    out += [
        "## 3. Ladder on the lift arm (prismatic torso lift + 7 revolute), generic truth, "
        f"{kind}, 40 training, 60 new held-out configurations",
        "",
        "| level | estimated | 5-fold CV score ± SE [mm] (used for the choice) | new held-out "
        "measured [mm] | new held-out model error [mm] |",
        "|---|---|---|---|---|",
    ]
    for row in sel.rows:
        problem, x = fit(robot, row.candidate, train, kind, "plate", NOISE)
        measured = sensor_errors(problem, x, noisy)["position_rms_mm"]
        model = sensor_errors(problem, x, exact)["position_rms_mm"]
        out.append(
            f"| {row.candidate.label} | {row.n_estimated} | {row.score_mm:.3f} ± "
            f"{row.score_se_mm:.3f} | {measured:.3f} | "
            f"{model:.3f} |"
        )
        print(out[-1], flush=True)
    out += ["", f"auto: {sel.reason}", ""]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--out", type=Path, help="also write the tables (markdown) here")
    parser.add_argument("--only", choices=("auto", "prior", "ladder"))
    args = parser.parse_args(argv)
    robots = {name: load_robot(name) for name in ("ur5", "panda")}
    start = time.perf_counter()
    out = ["# Error-model levels, priors, model selection (scripts/levels_study.py)", ""]
    if args.only in (None, "auto"):
        auto_study(robots, args.seeds, out)
    if args.only in (None, "prior"):
        prior_study(robots, args.seeds, out)
    if args.only in (None, "ladder"):
        ladder_study(out)
    out.append(f"({time.perf_counter() - start:.0f} s)")
    print("\n".join(out))
    if args.out:
        args.out.write_text("\n".join(out) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
