"""Does the default's model choice survive its own noise? Simulated geometric truths, plain flags.

For each robot and seed: ``pinocal simulate`` (a geometric truth, no compliance), then
``pinocal calibrate --truth`` with plain flags (the default ladder, ``--compliance auto``), and
each single rung (``--error-model frames|offsets|dh|generic --compliance off``). Even seeds have
40 postures, odd seeds 15-20 postures with 1 mm noise (the weak case). The figures are the
position errors against the truth at the reference configurations [mm]: ``relative`` (between
pairs of reference configurations, no gauge at all: what the calibration predicts) and ``aligned``
(the unidentifiable gauge taken from the truth; it penalises a model that leaves out an
identifiable parameter which the others absorb, so it can disagree with the relative view), and
``base-aligned`` (after the best constant base change: no gauge, and comparable between a fit
under a prior and one without, which the aligned view is not; :func:`_base_aligned_mm`).

The targets (issue 26): compliance taken in at most 1 run of 50; where taken, the truth error not
more than 5 % above ``--compliance off``'s; and per robot, the default's mean truth error within 5 %
of the best single rung's.

Usage: python scripts/selection_study.py [--seeds 10] [--robots ur5,panda,xarm7,so101,tiago]
       [--markdown]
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

import numpy as np

from pinocal.cli import main as pinocal
from pinocal.fit import path

RUNGS = ("frames", "offsets", "dh", "generic")


def _tiago() -> list[str]:
    """TIAGo's arm by its URDF (head, wheels and gripper are side branches), tracker data."""
    from pinocal.model.catalogue import example_robot_path

    return ["--urdf", str(example_robot_path("tiago")), "--frame", "arm_tool_link"]


#: name: (robot arguments, observation arguments)
ROBOTS = {
    "ur5": (lambda: ["--robot", "ur5"], []),
    "panda": (lambda: ["--robot", "panda"], []),
    "xarm7": (lambda: ["--robot", "xarm7"], []),
    "so101": (lambda: ["--robot", "so101"], []),
    "tiago": (_tiago, ["--observation", "tool-in-tracker"]),
}


def simulate_arguments(seed: int) -> list[str]:
    """Even seeds: 40 postures x 3 at the default noise; odd: 15-20 x 1 at 1 mm, 0.1 deg."""
    if seed % 2 == 0:
        return ["--n-poses", "40", "--repetitions", "3", "--seed", str(seed)]
    n = 15 + (seed // 2) % 6
    return ["--n-poses", str(n), "--repetitions", "1", "--noise-mm", "1", "--seed", str(seed)]


def _quiet(argv: list[str]) -> int:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return pinocal(argv)


def _calibrate(common: list[str], data: Path, out: Path, flags: list[str]) -> dict | None:
    """The record of one calibrate run (None if it wrote none)."""
    argv = [
        "calibrate",
        *common,
        "--data",
        str(data),
        "--truth",
        str(data.with_suffix(".truth.json")),
    ]
    _quiet([*argv, "--out", str(out), "--force", "--no-report", "-q", *flags])
    path = out / "calibration.json"
    return json.loads(path.read_text()) if path.exists() else None


#: The truth view of the table (``--view``).
VIEW = {"view": "relative"}


def _truth_mm(record: dict | None, view: str | None = None) -> float:
    if record is None or "truth_comparison" not in record:
        return float("nan")
    errors = record["truth_comparison"]["errors"]["identified"]
    return float(errors[view or VIEW["view"]]["position_rms_mm"])


def _base_aligned_mm(record: dict | None, common: list[str]) -> float:
    """The position error against the truth after the best constant base change [mm]: the
    aligned view's question (the calibration's own error, no gauge) without its equivalent
    truth, which a fit under a prior does not share (every parameter estimated, the near-gauge
    ones held at nominal by the prior, where the equivalent truth of the noise-free fit puts
    them elsewhere: a constant base misalignment the aligned view then counts)."""
    from pinocal.model.error_models.by_name import make_error_model
    from pinocal.model.kinematics import Kinematics
    from pinocal.model.robot import load_robot
    from pinocal.report.truth import in_truth_model
    from pinocal.report.validation import base_aligned_errors

    if record is None or "truth_comparison" not in record:
        return float("nan")
    if (record.get("model_selection") or {}).get("chosen_compliance"):  # not a geometry alone
        return float("nan")
    source = common[common.index("--robot" if "--robot" in common else "--urdf") + 1]
    frame = common[common.index("--frame") + 1] if "--frame" in common else None
    robot = load_robot(source, frame)
    model = make_error_model(robot, record["error_model"])
    generic, estimate, _ = in_truth_model(model, record["parameters"], record["identified"])
    qs = np.array(record["truth_comparison"]["reference"]["qs"])
    kinematics = Kinematics(generic)
    true = kinematics.poses(generic.vector(_known(generic, record["true_parameters"])), qs)
    fitted = kinematics.poses(generic.vector(_known(generic, estimate)), qs)
    position, _, _ = base_aligned_errors(list(true), list(fitted))
    return 1e3 * float(np.sqrt(np.mean(position**2)))


def _known(model, values: dict) -> dict:  # noqa: ANN001
    return {k: v for k, v in values.items() if k in model.names}


def run(name: str, seed: int, folder: Path) -> dict:
    """One robot and seed: the default's pick and truth error, and every single rung's."""
    robot, observation = ROBOTS[name]
    common = [*robot(), *observation]
    data = folder / f"{name}-{seed}.csv"
    code = _quiet(["simulate", *common, *simulate_arguments(seed), "--out", str(data), "--force"])
    assert code == 0, f"simulate {name} seed {seed} failed"
    default = _calibrate(common, data, folder / "default", [])
    selection = (default or {}).get("model_selection") or {}
    taken = bool(selection.get("chosen_compliance"))
    row = {
        "robot": name,
        "seed": seed,
        "chosen": selection.get("chosen"),
        "compliance": taken,
        "default_mm": _truth_mm(default),
        "off_mm": float("nan"),
        "aligned": {"default": _truth_mm(default, "aligned")},
        "base_aligned": {"default": _base_aligned_mm(default, common)},
    }
    if taken:
        row["off_mm"] = _truth_mm(_calibrate(common, data, folder / "off", ["--compliance", "off"]))
    for rung in RUNGS:
        flags = ["--error-model", rung, "--compliance", "off"]
        record = _calibrate(common, data, folder / rung, flags)
        row[rung] = _truth_mm(record)
        row["aligned"][rung] = _truth_mm(record, "aligned")
        row["base_aligned"][rung] = _base_aligned_mm(record, common)
    return row


def summarise(rows: list[dict], markdown: bool) -> list[str]:
    """Per robot: the default's mean truth error, each rung's, the ratio to the best; then the
    compliance counts."""
    head = ["robot", "runs", "default [mm]", *[f"{r} [mm]" for r in RUNGS], "best", "ratio", "met"]
    head += ["aligned: default / best rung [mm]", "base-aligned: default / best rung [mm]"]
    lines = []
    if markdown:
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    else:
        lines.append("  ".join(head))
    for name in dict.fromkeys(r["robot"] for r in rows):
        mine = [r for r in rows if r["robot"] == name]
        default = float(np.nanmean([r["default_mm"] for r in mine]))
        means = {rung: float(np.nanmean([r[rung] for r in mine])) for rung in RUNGS}
        best = min(means, key=lambda k: means[k])
        ratio = default / means[best]
        aligned = {
            k: float(np.nanmean([r["aligned"][k] for r in mine])) for k in ("default", *RUNGS)
        }
        best_aligned = min(aligned[r] for r in RUNGS)
        based = {
            k: float(np.nanmean([r["base_aligned"][k] for r in mine]))
            for k in ("default", *RUNGS)
        }
        cells = [name, str(len(mine)), f"{default:.3f}", *[f"{means[r]:.3f}" for r in RUNGS]]
        cells += [best, f"{ratio:.3f}", "yes" if ratio <= 1.05 else "NO"]
        cells += [f"{aligned['default']:.3f} / {best_aligned:.3f}"]
        cells += [f"{based['default']:.3f} / {min(based[r] for r in RUNGS):.3f}"]
        lines.append(("| " + " | ".join(cells) + " |") if markdown else "  ".join(cells))
    taken = [r for r in rows if r["compliance"]]
    target = max(1, len(rows) // 50)
    lines.append(f"compliance taken in {len(taken)} of {len(rows)} runs (target <= {target})")
    for r in taken:
        ratio = r["default_mm"] / r["off_mm"]
        lines.append(
            f"  {r['robot']} seed {r['seed']}: {r['chosen']}, truth {r['default_mm']:.3f} mm "
            f"against {r['off_mm']:.3f} with --compliance off ({ratio:.3f}; "
            f"{'met' if ratio <= 1.05 else 'NOT met'})"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    """Run the study and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="seeds per robot (default 10)")
    parser.add_argument("--robots", default=",".join(ROBOTS), help="comma-separated robots")
    parser.add_argument("--markdown", action="store_true", help="a markdown table")
    parser.add_argument("--json", type=Path, help="also write the rows to this JSON file")
    parser.add_argument(
        "--view", choices=("relative", "aligned"), default="relative", help="the table's view"
    )
    parser.add_argument(
        "--subset",
        choices=path.METHODS,
        default=path.METHOD,
        help="which parameters each level estimates: path (the data's subset, the default) or "
        "cap (the former fixed cap on each standard error), to compare",
    )
    args = parser.parse_args(argv)
    VIEW["view"] = args.view
    path.METHOD = args.subset
    rows = []
    clock = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.robots.split(","):
            for seed in range(args.seeds):
                row = run(name, seed, Path(tmp))
                rows.append(row)
                print(
                    f"{name} seed {seed}: {row['chosen']}, default {row['default_mm']:.3f} mm, "
                    + ", ".join(f"{r} {row[r]:.3f}" for r in RUNGS),
                    file=sys.stderr,
                    flush=True,
                )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    print("\n".join(summarise(rows, args.markdown)))
    print(f"({time.perf_counter() - clock:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
