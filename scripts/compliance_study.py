"""Joint compliance under gravity (issue 22): predicted against Monte Carlo, and compensation.

For each robot (URDF inertias, a 2 kg payload off the wrist axes): a generic geometric truth
(1 mm, 0.2 deg) plus compliance of ~1 mrad RMS deflection per joint, a tracker, 40 calibration and
20 reference configurations, all fixed; only the tracker noise changes with the seed
(``--noise-mm``, ``--noise-deg``, one measurement per configuration). Each seed is fitted with
geometry + compliance (the identifiable set at the truth, LM). Printed per robot:

- the held-out (reference) RMS pose error the covariance predicts (seed 0's fit, aligned view:
  against the equivalent truth) against the Monte Carlo RMS over the seeds, and their ratio;
- the compliance recovered: the RMS over seeds of (estimate - truth) / standard error per joint
  (about 1 if the standard errors are right);
- ``pinocal compensate`` (:func:`pinocal.compliance.compensate`) with seed 0's calibration at the
  reference configurations as targets: the measured pose of the *true* arm at the compensated
  commands against the pose the calibration asks for, RMS [mm, mrad], beside the same without
  compensation (the arm left to bend).

Usage: python scripts/compliance_study.py [--seeds 20] [--robots ur10,panda]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import pinocchio as pin

from pinocal.compliance import compensate, compliance_of
from pinocal.fit.identifiability import analyse, consistent_problem
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.solvers import calibrate
from pinocal.fit.uncertainty import covariance, predicted_pose_rms
from pinocal.model.error_models import GenericErrorModel, Payload
from pinocal.model.kinematics import Kinematics
from pinocal.model.robot import load_robot
from pinocal.report.validation import equivalent_truth, model_errors
from pinocal.simulation.camera import NoiseModel, Plate, sample_reference_configurations
from pinocal.simulation.compliance import inject_compliance
from pinocal.simulation.sensors import default_tracker
from pinocal.workflows.pipeline import random_errors, simulate_dataset, start_parameters

PAYLOAD = Payload(2.0, (0.03, -0.02, 0.08))
KIND = "tool-in-tracker"


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


def _measured(oMw: pin.SE3, poses) -> np.ndarray:  # noqa: ANN001
    """The tracker's view of poses: wMt = oMw^-1 oMt, shape (N, 4, 4)."""
    return np.array([oMw.actInv(T).homogeneous for T in poses])


def _gap(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """RMS position [mm] and rotation [mrad] between two stacks of poses."""
    position = np.linalg.norm(a[:, :3, 3] - b[:, :3, 3], axis=1)
    pairs = zip(a[:, :3, :3], b[:, :3, :3], strict=True)
    angle = [np.linalg.norm(pin.log3(Ra.T @ Rb)) for Ra, Rb in pairs]
    return 1e3 * _rms(position), 1e3 * _rms(np.array(angle))


def calibrate_seed(problem: Problem, noise: NoiseModel):  # noqa: ANN201
    """(problem, LM result, covariance of the unknowns) of one seed's data."""
    result = calibrate(problem, "lm")
    return problem, result, covariance(problem, result.x, noise).covariance


def study(name: str, seeds: int, noise: NoiseModel) -> dict:
    rng = np.random.default_rng(2200)
    geometric = GenericErrorModel(load_robot(name))
    p_geometric = random_errors(geometric, rng, 1e-3, np.deg2rad(0.2))
    model, p_true = inject_compliance(geometric, p_geometric, rng, 1.0, PAYLOAD)
    plate = Plate(default_tracker(model.robot, rng))
    qs = sample_reference_configurations(model.robot, 40, rng)
    reference = sample_reference_configurations(model.robot, 20, rng)
    k_w = default_kw(noise)

    def problem_of(seed: int) -> Problem:
        data = simulate_dataset(
            model, p_true, plate, 40, 1, noise, np.random.default_rng(seed), KIND, None, qs
        ).measurements()
        p0 = start_parameters(model, data, KIND, "hand-eye")
        return Problem(model, data, "plate", None, k_w, p0, KIND)

    free = analyse(consistent_problem(problem_of(0))).free
    p_star = equivalent_truth(model, p_true, free, qs)
    compliance = [i for i in free if i >= model.n_geometric]
    fits = [calibrate_seed(problem_of(seed).with_free(free), noise) for seed in range(seeds)]
    problem, result, C = fits[0]  # seed 0's covariance, as a calibration would report it
    predicted = predicted_pose_rms(problem, result.x, C, reference)
    squared, z = [], []
    for _, fitted, C_seed in fits:
        position, orientation = model_errors(model, p_star, fitted.parameters, reference)
        squared.append((np.mean(position**2), np.mean(orientation**2)))
        se = np.sqrt(np.diag(C_seed))[[free.index(i) for i in compliance]]
        z.append((fitted.parameters[compliance] - p_true[compliance]) / se)
    observed = np.sqrt(np.mean(squared, axis=0))
    p = result.parameters
    calibrated = compliance_of(model, p)
    commands = compensate(model.robot, calibrated, reference)
    oMw_fit, oMw_true = problem.plate_pose(result.x), plate.oMc
    wanted = _measured(oMw_fit, Kinematics(geometric).poses(p[: model.n_geometric], reference))
    truth = Kinematics(model)
    reached = _measured(oMw_true, truth.poses(p_true, commands))
    bent = _measured(oMw_true, truth.poses(p_true, reference))
    return {
        "robot": name,
        "estimated": len(free),
        "predicted": (1e3 * predicted[0], 1e3 * predicted[1]),
        "observed": (1e3 * observed[0], 1e3 * observed[1]),
        "z_rms": np.sqrt(np.mean(np.square(z), axis=0)),
        "joints": [model.names[i].removesuffix(".compliance") for i in compliance],
        "compensated": _gap(reached, wanted),
        "uncompensated": _gap(bent, wanted),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--robots", default="ur10,panda")
    parser.add_argument("--noise-mm", type=float, default=0.05)
    parser.add_argument("--noise-deg", type=float, default=0.01)
    args = parser.parse_args(argv)
    noise = NoiseModel(args.noise_mm * 1e-3, float(np.deg2rad(args.noise_deg)))
    print(
        f"{args.seeds} noise seeds, 40 x 1 tool-in-tracker, noise {args.noise_mm} mm, "
        f"{args.noise_deg} deg; truth: 1 mm / 0.2 deg generic + ~1 mrad compliance, 2 kg payload"
    )
    print(
        f"{'robot':6} {'est.':>4} | held-out RMS: {'pred mm':>8} {'MC mm':>8} {'ratio':>6} "
        f"{'pred mrad':>9} {'MC mrad':>8} {'ratio':>6} | compensated mm, mrad | "
        "uncompensated mm, mrad"
    )
    for name in args.robots.split(","):
        r = study(name, args.seeds, noise)
        (pp, po), (op, oo) = r["predicted"], r["observed"]
        print(
            f"{name:6} {r['estimated']:4} | {'':13} {pp:8.4f} {op:8.4f} {pp / op:6.3f} "
            f"{po:9.4f} {oo:8.4f} {po / oo:6.3f} | {r['compensated'][0]:8.4f} "
            f"{r['compensated'][1]:8.4f} | {r['uncompensated'][0]:8.3f} "
            f"{r['uncompensated'][1]:8.3f}",
            flush=True,
        )
        z = ", ".join(f"{j} {v:.2f}" for j, v in zip(r["joints"], r["z_rms"], strict=True))
        print(f"       compliance RMS (estimate - truth) / SE over seeds: {z}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
