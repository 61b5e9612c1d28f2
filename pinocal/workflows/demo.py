"""The paper's two cases on the space arm, with both solvers: what ``pinocal demo`` runs."""

from __future__ import annotations

import inspect
import logging
import time
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from pinocal.fit.identifiability import analyse
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.solvers import LMOptions, PSOOptions, calibrate
from pinocal.report.validation import ErrorStats, models_view_errors
from pinocal.simulation.camera import (
    sample_calibration_configurations,
    sample_reference_configurations,
    simulate_measurements,
)
from pinocal.simulation.scenario import Case, Scenario, paper_scenario

log = logging.getLogger(__name__)
METHODS = ("pso", "lm")
#: Relative rank threshold of :func:`pinocal.fit.identifiability.analyse` as the demo calls it.
RANK_TOL = inspect.signature(analyse).parameters["tol"].default


@dataclass(frozen=True)
class CaseRun:
    """Everything computed for one case, ready to report or plot."""

    case: Case
    seed: int
    problem: Problem
    identified: tuple[str, ...]
    unidentifiable: tuple[str, ...]
    reference_qs: np.ndarray
    results: dict  # method -> CalibrationResult
    calibration_errors: dict  # "nominal" | method -> (position [m], orientation [rad]) per pair
    reference_errors: dict  # "nominal" | method -> view -> (position, orientation) per pose
    singular_values: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    #: Wall time [s] of an untimed one-iteration PSO run first: numba's compilation or cache
    #: load (seconds in a fresh process), kept out of the PSO's own time_s.
    warm_up_s: float = 0.0


def run_case(
    scenario: Scenario,
    case: Case,
    seed: int,
    methods: tuple[str, ...] = METHODS,
    noise_scale: float = 1.0,
    pso: PSOOptions = PSOOptions(),
    lm: LMOptions = LMOptions(),
    show_progress: bool = False,
) -> CaseRun:
    """Simulate one case from ``seed`` and identify it with each method."""
    streams = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4)]
    model = scenario.error_model
    true_robot = model.apply(scenario.p_true)
    qs = sample_calibration_configurations(
        model.robot, scenario.plate, case.n_calibration, streams[0]
    )
    reference_qs = sample_reference_configurations(model.robot, case.n_reference, streams[1])
    noise = scenario.noise.scaled(noise_scale)
    measurements = simulate_measurements(
        true_robot, scenario.plate, qs, streams[2], noise, case.repetitions
    )
    full = Problem(model, measurements, "adjacent", k_w=default_kw(scenario.noise))
    ident = analyse(full)
    problem = full.with_free(ident.free)
    warm_up_s = _warm_up(problem, pso) if "pso" in methods else 0.0
    results = {
        m: calibrate(problem, m, rng=streams[3], pso=pso, lm=lm, show_progress=show_progress)
        for m in methods
    }
    calibration = {"nominal": _pair_errors(problem, problem.x0())}
    calibration.update({m: _pair_errors(problem, r.x) for m, r in results.items()})
    models = {"nominal": model.zeros(), **{m: r.parameters for m, r in results.items()}}
    reference = models_view_errors(model, scenario.p_true, models, reference_qs, ident.free)
    return CaseRun(
        case,
        seed,
        problem,
        ident.identified,
        ident.dropped,
        reference_qs,
        results,
        calibration,
        reference,
        ident.singular_values,
        warm_up_s,
    )


def _warm_up(problem: Problem, pso: PSOOptions) -> float:
    """Run the PSO once for one iteration (its own generator: the timed run's draws are
    untouched) so that compiling or loading its kernels is not counted as solving; its time [s]."""
    clock = time.perf_counter()
    calibrate(problem, "pso", rng=np.random.default_rng(0), pso=replace(pso, max_iterations=1))
    return time.perf_counter() - clock


def _pair_errors(problem: Problem, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    e = problem.errors(x)
    return np.linalg.norm(e[:, :3], axis=1), np.linalg.norm(e[:, 3:], axis=1)


def stats(errors: dict) -> dict[str, dict[str, float]]:
    """{view: ErrorStats dict} of per-pose errors."""
    return {view: ErrorStats.of(*pair).as_dict() for view, pair in errors.items()}


def case_record(scenario: Scenario, run: CaseRun) -> dict:
    """The results.json entry of one case."""
    model = scenario.error_model
    solvers = {}
    for m, result in run.results.items():
        solvers[m] = {
            "time_s": result.time_s,
            **({"warm_up_s": run.warm_up_s} if m == "pso" else {}),
            "nfev": result.nfev,
            "nit": result.nit,
            "success": result.success,
            "message": result.message,
            "cost_initial": result.initial_cost,
            "cost": result.cost,
            "cost_history": [float(c) for c in result.cost_history],
            "parameters": result.as_dict(),
            "reference": {
                "nominal": stats(run.reference_errors["nominal"]),
                "identified": stats(run.reference_errors[m]),
            },
        }
    return {
        "name": run.case.name,
        "n_calibration": run.case.n_calibration,
        "repetitions": run.case.repetitions,
        "n_reference": run.case.n_reference,
        "seed": run.seed,
        "formulation": run.problem.formulation,
        "k_w": run.problem.k_w,
        "identified": list(run.identified),
        "unidentifiable": list(run.unidentifiable),
        "true_errors": model.as_dict(scenario.p_true),
        "solvers": solvers,
        # What `pinocal view` and the report need: configurations [rad], the plate pose
        # (x, y, z, qx, qy, qz, qw) [m] and the identification Jacobian's singular values.
        "calibration_qs": run.problem.measurements.qs.tolist(),
        "reference_qs": run.reference_qs.tolist(),
        "plate_pose": pin.SE3ToXYZQUAT(scenario.plate.oMc).tolist(),
        "singular_values": [float(s) for s in run.singular_values],
        "rank_tol": RANK_TOL,
        "dropped_reasons": analyse(run.problem.with_free(range(model.size)), RANK_TOL).reasons,
    }


def run_demo(seed: int = 0, show_progress: bool = False) -> tuple[dict, list[CaseRun]]:
    """Both paper cases; returns the results.json content and the runs (for plots)."""
    scenario = paper_scenario()
    runs = []
    for index, case in enumerate(scenario.cases):
        log.info(
            "case %s: %d configurations x %d repetitions",
            case.name,
            case.n_calibration,
            case.repetitions,
        )
        runs.append(run_case(scenario, case, seed + index, show_progress=show_progress))
    results = {
        "robot": "space_arm",
        "seed": seed,
        "cases": [case_record(scenario, run) for run in runs],
        "units": results_units(scenario),
    }
    return results, runs


def results_units(scenario: Scenario) -> dict:
    """The ``units`` entry of results.json: the unit of every value without a unit suffix (keys
    ending in ``_mm``, ``_mrad`` or ``_s`` are in that unit)."""
    model = scenario.error_model
    return {
        "length": "m",
        "angle": "rad",
        "parameters": dict(zip(model.names, model.units, strict=True)),
        "applies_to": ["cases.true_errors", "cases.solvers.parameters"],
        "cost": "m^2: H = sum |dp|^2 + k_w |dtheta|^2 (cost_initial, cost, cost_history)",
        "k_w": "m^2/rad^2",
        "configurations": "rad (calibration_qs, reference_qs)",
        "plate_pose": "x, y, z [m], then the unit quaternion qx, qy, qz, qw",
        "singular_values": "m per unit of the parameter (residuals dp [m], sqrt(k_w) dtheta [m])",
        "warm_up_s": "s: the PSO's untimed first run (numba compiling or loading its kernels)",
    }


def format_table(results: dict) -> str:
    """A table like the paper's Table 5: reference errors, nominal vs identified, per view."""
    head = (
        f"{'case':6} {'solver':6} {'view':9} | {'pos max':>8} {'rms':>7} {'mean':>7} [mm] | "
        f"{'ori max':>8} {'rms':>7} {'mean':>7} [mrad]"
    )
    lines = [head, "-" * len(head)]
    for case in results["cases"]:
        for m, solver in case["solvers"].items():
            for view in ("absolute", "aligned", "relative"):
                for label in ("nominal", "identified"):
                    s = solver["reference"][label][view]
                    lines.append(
                        f"{case['name']:6} {m:6} {view:9} | {s['position_max_mm']:8.3f} "
                        f"{s['position_rms_mm']:7.3f} {s['position_mean_mm']:7.3f}      | "
                        f"{s['orientation_max_mrad']:8.3f} {s['orientation_rms_mrad']:7.3f} "
                        f"{s['orientation_mean_mrad']:7.3f}   {label}"
                    )
    return "\n".join(lines)
