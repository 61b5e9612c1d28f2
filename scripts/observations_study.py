"""Every observation kind, measured: noise-free recovery, accuracy against the statistical limit,
why the frame of the noise matters, and the hand-eye start.

    python scripts/observations_study.py [--seeds 20]

Tables (markdown) on stdout:

1. Noise-free: max held-out error of 100 new configurations after calibration (ur5, panda).
2. With noise (tracker points: 0.1 mm per coordinate; pose kinds: 0.8 mm / 0.1 deg): RMS held-out
   position error in the sensor frame (noise-free held-out data, so it is the estimation error),
   Monte Carlo over seeds, against the covariance's prediction and the Cramér-Rao bound.
3. The same tool-in-tracker data fitted as tool-in-tracker and as target-in-camera (tMc := wMf^-1,
   what a user of the camera-only tool would do): held-out error in the tracker frame.
4. The hand-eye start: true mount turned 90 / 180 deg, LM iterations and held-out error from the
   hand-eye start and from the nominal mount.
5. LM wall time per kind (ur5, 40 configurations), median of 5.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from pinocal.fit.identifiability import analyse, consistent_problem
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.solvers import calibrate
from pinocal.fit.uncertainty import covariance
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.robot import load_robot
from pinocal.observations.measurements import Measurements
from pinocal.simulation.camera import NoiseModel, Plate
from pinocal.simulation.sensors import default_tracker, random_markers
from pinocal.workflows.pipeline import (
    mount_columns,
    place_plate,
    random_errors,
    sensor_errors,
    simulate_dataset,
    start_parameters,
)

KINDS = ("target-in-camera", "tool-in-tracker", "point-in-tracker")
NOISE = {
    "target-in-camera": NoiseModel(0.8e-3, np.deg2rad(0.1)),
    "tool-in-tracker": NoiseModel(0.8e-3, np.deg2rad(0.1)),
    "point-in-tracker": NoiseModel(0.1e-3, np.deg2rad(0.1)),
}
MODELS: dict[str, GenericErrorModel] = {}


def model_of(robot: str) -> GenericErrorModel:
    if robot not in MODELS:
        MODELS[robot] = GenericErrorModel(load_robot(robot))
    return MODELS[robot]


def scenario(robot: str, kind: str, seed: int, n: int = 40, reps: int = 1, noise=None):  # noqa: ANN001
    """Calibration and noise-free held-out data of one seeded robot."""
    model = model_of(robot)
    rng = np.random.default_rng(seed)
    p_true = random_errors(model, rng, 1e-3, np.deg2rad(0.2))
    if kind == "target-in-camera":
        frame = place_plate(model.apply(p_true), rng)
    else:
        frame = Plate(default_tracker(model.robot, rng))
    markers = random_markers(3, rng) if kind == "point-in-tracker" else None
    noise = NOISE[kind] if noise is None else noise
    data = simulate_dataset(model, p_true, frame, n, reps, noise, rng, kind, markers)
    held = simulate_dataset(model, p_true, frame, 100, 1, NoiseModel(0, 0), rng, kind, markers)
    return model, p_true, data.measurements(), held.measurements()


def fit(model, measurements, kind, noise, start="hand-eye"):  # noqa: ANN001, ANN201
    p0 = start_parameters(model, measurements, kind, start)
    full = Problem(model, measurements, "plate", None, default_kw(noise), p0, kind)
    problem = full.with_free(analyse(consistent_problem(full)).free)
    return problem, calibrate(problem, "lm")


def noise_free_table() -> None:
    print("\n## 1. Noise-free: max held-out error, 100 new configurations\n")
    print("| robot | kind | identified | held-out max position [mm] | orientation [mrad] |")
    print("|---|---|---|---|---|")
    for robot in ("ur5", "panda"):
        for kind in KINDS:
            model, _, data, held = scenario(robot, kind, 1, noise=NoiseModel(0, 0))
            problem, result = fit(model, data, kind, NOISE[kind])
            e = sensor_errors(problem, result.x, held)
            ori = e.get("orientation_max_mrad")
            ori = "—" if ori is None else f"{ori:.1e}"
            print(
                f"| {robot} | {kind} | {len(problem.free)} | {e['position_max_mm']:.1e} | {ori} |"
            )


def predicted_rms(problem, x, C, held) -> float:  # noqa: ANN001
    """RMS held-out position error the covariance C of x predicts [mm] (first order)."""
    H = Problem(
        problem.error_model,
        held,
        "plate",
        problem.free,
        problem.k_w,
        problem.p0,
        problem.observation,
    )
    object.__setattr__(H, "_reference", problem._reference)  # frames carried over from the fit
    _, J = H.residuals_and_jacobian(x)
    dim = problem.kind.dim
    J = J.reshape(-1, dim, J.shape[1])[:, :3]  # position rows (weight 1)
    cov = np.einsum("kij,jl,kml->kim", J, C, J)
    return float(np.sqrt(np.mean(np.trace(cov, axis1=1, axis2=2)))) * 1e3


def noisy_table(seeds: int) -> None:
    print(f"\n## 2. With noise: held-out position RMS in the sensor frame, {seeds} seeds\n")
    print(
        "| robot | kind | Monte Carlo RMS [mm] | predicted (covariance) [mm] | "
        "Cramér-Rao [mm] | MC / predicted |"
    )
    print("|---|---|---|---|---|---|")
    for robot in ("ur5", "panda"):
        for kind in KINDS:
            squares, predicted, bound = [], [], []
            for seed in range(seeds):
                model, _, data, held = scenario(robot, kind, 100 + seed, reps=1)
                problem, result = fit(model, data, kind, NOISE[kind])
                e = sensor_errors(problem, result.x, held)
                squares.append(e["position_rms_mm"] ** 2)
                C = covariance(problem, result.x, NOISE[kind]).covariance
                predicted.append(predicted_rms(problem, result.x, C, held) ** 2)
                info = cramer_rao(problem, result.x, NOISE[kind])
                bound.append(predicted_rms(problem, result.x, info, held) ** 2)
            mc, pr, cr = (float(np.sqrt(np.mean(v))) for v in (squares, predicted, bound))
            print(f"| {robot} | {kind} | {mc:.4f} | {pr:.4f} | {cr:.4f} | {mc / pr:.2f} |")


def cramer_rao(problem, x, noise) -> np.ndarray:  # noqa: ANN001
    """(J^T Sigma^-1 J)^-1 of the unweighted errors, the noise mapped through the kind's model."""
    from pinocal.fit.uncertainty import noise_covariance, noise_jacobian

    r, J = problem.residuals_and_jacobian(x)
    w = problem._weights(len(r) // problem.kind.dim)
    Je = J / w[:, None]
    D = noise_jacobian(problem, x)
    S = D @ noise_covariance(problem, noise) @ D.T
    return np.linalg.inv(Je.T @ np.linalg.solve(S, Je))


def frame_table(seeds: int) -> None:
    print(
        f"\n## 3. tool-in-tracker data, fitted in the right and the wrong frame ({seeds} seeds)\n"
    )
    print("| robot | fitted as | held-out RMS position [mm] | orientation [mrad] |")
    print("|---|---|---|---|")
    for robot in ("ur5", "panda"):
        rows = {"tool-in-tracker": [], "target-in-camera (tMc := wMf^-1)": []}
        for seed in range(seeds):
            model, _, data, held = scenario(robot, "tool-in-tracker", 200 + seed)
            noise = NOISE["tool-in-tracker"]
            problem, result = fit(model, data, "tool-in-tracker", noise)
            rows["tool-in-tracker"].append(sensor_errors(problem, result.x, held))
            inverted = Measurements(data.qs, np.linalg.inv(data.tMc), data.repetitions)
            camera, res = fit(model, inverted, "target-in-camera", noise)
            # Predict the tracker's reading: wMf = (oMt)^-1 oMf with oMt the fitted "target".
            tracker = Problem(
                model, data, "plate", camera.free, camera.k_w, camera.p0, "tool-in-tracker"
            )
            object.__setattr__(tracker, "_reference", camera.nuisance(res.x))
            xt = np.concatenate([res.x[: len(camera.free)], np.zeros(6)])
            rows["target-in-camera (tMc := wMf^-1)"].append(sensor_errors(tracker, xt, held))
        for name, errors in rows.items():
            pos = np.sqrt(np.mean([e["position_rms_mm"] ** 2 for e in errors]))
            ori = np.sqrt(np.mean([e["orientation_rms_mrad"] ** 2 for e in errors]))
            print(f"| {robot} | {name} | {pos:.4f} | {ori:.4f} |")


def hand_eye_table() -> None:
    print("\n## 4. Hand-eye start, ur5, true mount turned about x (noise as in table 2)\n")
    print("| kind | mount error | start | LM iterations | success | held-out RMS [mm] |")
    print("|---|---|---|---|---|---|")
    for kind in ("tool-in-tracker", "target-in-camera"):
        for degrees in (90.0, 180.0):
            model = model_of("ur5")
            rng = np.random.default_rng(300)
            p_true = random_errors(model, rng, 1e-3, np.deg2rad(0.2))
            turn = pin.SE3(pin.rpy.rpyToMatrix(np.deg2rad(degrees), 0, 0), np.zeros(3))
            cols = mount_columns(model)
            p_true[cols] = pin.log6(turn * pin.exp6(p_true[cols])).vector
            if kind == "target-in-camera":
                frame = place_plate(model.apply(p_true), rng)
            else:
                frame = Plate(default_tracker(model.robot, rng))
            data = simulate_dataset(model, p_true, frame, 40, 1, NOISE[kind], rng, kind)
            held = simulate_dataset(model, p_true, frame, 100, 1, NoiseModel(0, 0), rng, kind)
            for start in ("hand-eye", "nominal"):
                problem, result = fit(model, data.measurements(), kind, NOISE[kind], start)
                e = sensor_errors(problem, result.x, held.measurements())
                print(
                    f"| {kind} | {degrees:.0f} deg | {start} | {result.nit} | {result.success} "
                    f"| {e['position_rms_mm']:.4f} |"
                )


def timing_table() -> None:
    print("\n## 5. LM wall time per kind, ur5, 40 configurations (median of 5)\n")
    print("| kind | LM time [ms] | iterations | per iteration [ms] |")
    print("|---|---|---|---|")
    for kind in KINDS:
        model, _, data, _ = scenario("ur5", kind, 400)
        times, nits = [], []
        for _ in range(5):
            start = time.perf_counter()
            _, result = fit(model, data, kind, NOISE[kind])
            times.append(result.time_s)
            nits.append(result.nit)
            del start
        t, n = float(np.median(times)) * 1e3, int(np.median(nits))
        print(f"| {kind} | {t:.1f} | {n} | {t / max(n, 1):.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20, help="Monte Carlo seeds (default 20)")
    args = parser.parse_args()
    noise_free_table()
    noisy_table(args.seeds)
    frame_table(args.seeds)
    hand_eye_table()
    timing_table()


if __name__ == "__main__":
    main()
