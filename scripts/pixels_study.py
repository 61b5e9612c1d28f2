"""Images to calibration, measured on the paper's space arm with a rendered chessboard.

    python scripts/pixels_study.py [--seeds 20] [--n-poses 15]

Per seed: random visible configurations; the true camera renders the 9x6 chessboard (2 cm
squares, plumb_bob distortion, blur 0.7 px, grey noise 2/255); ``detect`` finds the corners; then

- ``pixels``: reprojection residuals fitted directly (identifiability, then LM);
- ``PnP + target-in-camera``: OpenCV PnP pose per image, fitted as tMc with the plate formulation
  and the default weights (what a user without the pixels kind would do);

once with the true intrinsics and once with focal lengths 2% off, where the pixels kind runs with
and without ``estimate_intrinsics``. The held-out error is the camera-pose error at 100 new
configurations in the aligned view (pinocal.report.validation). Markdown tables on stdout.
"""

from __future__ import annotations

import argparse

import numpy as np
import pinocchio as pin

from pinocal.fit.identifiability import analyse
from pinocal.fit.problem import Problem
from pinocal.fit.solvers import calibrate
from pinocal.model.robot import camera_pose
from pinocal.observations.measurements import Measurements
from pinocal.observations.pixels import pnp_poses
from pinocal.report.validation import view_stats
from pinocal.simulation.camera import (
    Visibility,
    sample_calibration_configurations,
    sample_reference_configurations,
)
from pinocal.simulation.pixels import centred
from pinocal.simulation.scenario import paper_scenario
from pinocal.vision.detect import detect
from pinocal.vision.intrinsics import Intrinsics
from pinocal.vision.pixelfile import PixelMeasurements
from pinocal.vision.projection import project
from pinocal.vision.render import render, texture
from pinocal.vision.targets import chessboard

CAMERA = Intrinsics(
    960, 720, 800.0, 802.0, 481.0, 359.0, "plumb_bob", (-0.1, 0.05, 1e-3, -5e-4, 0.01)
)
VISIBILITY = Visibility(min_distance=0.4, max_distance=0.9, max_view_angle=np.deg2rad(10.0))


def observe(scenario, target, board, qs, rng):
    """Render and detect at qs; detection errors [px] and the detections."""
    true_robot = scenario.error_model.apply(scenario.p_true)
    data = true_robot.model.createData()
    oMt = centred(target, scenario.plate.oMc)
    errors, config, point, uv, kept = [], [], [], [], []
    for q in qs:
        cMt = camera_pose(true_robot, data, q).actInv(oMt)
        detection = detect(render(target, CAMERA, cMt, rng, board=board), target)
        if not detection.ok:
            continue
        index = target.index(detection.ids)
        truth = project(CAMERA, target.points[index] @ cMt.rotation.T + cMt.translation)
        errors.append(np.linalg.norm(detection.uv - truth, axis=1))
        config += [len(kept)] * len(index)
        point += list(index)
        uv.append(detection.uv)
        kept.append(q)
    m = PixelMeasurements(
        np.array(kept), np.array(config), np.array(point), np.vstack(uv),
        np.ones(len(config), dtype=int), target, CAMERA, true_robot.joint_names,
    )  # fmt: skip
    return np.concatenate(errors), m


def held_out(scenario, problem, reference):
    """Aligned-view stats of the LM fit of ``problem`` after identifiability."""
    ident = analyse(problem)
    result = calibrate(problem.with_free(ident.free), "lm")
    stats = view_stats(scenario.error_model, scenario.p_true, result.parameters, reference,
                       ident.free)["aligned"]  # fmt: skip
    return stats.position_rms_mm, stats.orientation_rms_mrad


def pnp_problem(scenario, m: PixelMeasurements):
    """target-in-camera (plate formulation) on the PnP poses of the detections."""
    poses = pnp_poses(m)
    index = sorted(poses)
    tMc = np.array([poses[k].homogeneous for k in index])
    data = Measurements(m.qs[index], tMc, np.ones(len(index), dtype=int), m.joint_names)
    return Problem(scenario.error_model, data, "plate")


def run_seed(scenario, target, board, seed, n_poses):
    rng = np.random.default_rng(seed)
    robot = scenario.error_model.robot
    qs = sample_calibration_configurations(robot, scenario.plate, n_poses, rng, VISIBILITY)
    reference = sample_reference_configurations(robot, 100, rng)
    errors, m = observe(scenario, target, board, qs, rng)
    wrong = CAMERA.scaled(1.02)
    out = {"detected": len(m), "median_px": np.median(errors), "max_px": errors.max()}
    fits = {
        "pixels": m,
        "pixels, intrinsics 2% off": m.with_intrinsics(wrong),
        "pixels, intrinsics 2% off, estimated": m.with_intrinsics(wrong, True),
    }
    for label, data in fits.items():
        out[label] = held_out(scenario, Problem(scenario.error_model, data, "plate",
                                                observation="pixels"), reference)  # fmt: skip
    out["PnP + target-in-camera"] = held_out(scenario, pnp_problem(scenario, m), reference)
    out["PnP + target-in-camera, intrinsics 2% off"] = held_out(
        scenario, pnp_problem(scenario, m.with_intrinsics(wrong)), reference
    )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--n-poses", type=int, default=15)
    args = parser.parse_args()
    scenario = paper_scenario()
    target = chessboard((9, 6), 0.02)
    board = texture(target)
    runs = [run_seed(scenario, target, board, s, args.n_poses) for s in range(args.seeds)]
    n = sum(r["detected"] for r in runs)
    print(f"{args.seeds} seeds x {args.n_poses} configurations ({n} detected), "
          f"{CAMERA.width}x{CAMERA.height} px, 9x6 chessboard 2 cm\n")  # fmt: skip
    print("| detection error vs true projection | median [px] | max [px] |")
    print("|---|---|---|")
    med = np.median([r["median_px"] for r in runs])
    print(f"| rendered images, findChessboardCornersSB | {med:.3f} | "
          f"{max(r['max_px'] for r in runs):.3f} |\n")  # fmt: skip
    print("| method | held-out position RMS [mm], median (max) over seeds | "
          "orientation RMS [mrad], median (max) |")  # fmt: skip
    print("|---|---|---|")
    labels = [k for k in runs[0] if isinstance(runs[0][k], tuple)]
    for label in labels:
        p = np.array([r[label][0] for r in runs])
        o = np.array([r[label][1] for r in runs])
        print(f"| {label} | {np.median(p):.4f} ({p.max():.4f}) | "
              f"{np.median(o):.4f} ({o.max():.4f}) |")  # fmt: skip


if __name__ == "__main__":
    pin.seed(0)
    main()
