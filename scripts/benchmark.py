"""Benchmark pinocal's solvers against the tools people would use instead.

One process, the same simulated data for every contender, median wall time of ``--runs`` runs
(time.perf_counter), and next to each time the accuracy it bought: the ``aligned`` reference error
(the truth in the identifiable parameters) at 20 independent reference configurations, max
position [mm] / max orientation [mrad]. Every row's data comes from explicit seeds
(``np.random.default_rng``). Rows:

- the paper's PSO (23 particles x 500 iterations) on paper case 2, evaluated by pinocal's batched
  cost (numba kernels, and the numpy fallback) and by the per-particle Pinocchio reference; and
  pyswarms' GlobalBestPSO with the same settings, given a numpy cost vectorised over particles
  (its intended use, the headline comparison), the per-particle cost, and pinocal's batched cost;
- Levenberg-Marquardt with pinocal's analytic Jacobian vs scipy ``least_squares`` with a
  finite-difference Jacobian (method 'lm'), scipy ``least_squares`` given pinocal's analytic
  Jacobian (methods 'lm' and 'trf'), pinocal's LM with the compiled engine (numba kernels for the
  kinematics and pose errors, ``Problem.with_engine("numba")``; ``auto`` takes it from 10,000
  configurations on, Pinocchio + numpy below), and vs FIGAROH (absolute poses with an estimated
  base);
- LM per observation kind on the ur5 (scripts/observations_study.py's seeded scenarios);
- scaling with the number of calibration configurations and with 6 vs 7 joints (``--skip-scaling``
  leaves them out);
- end-to-end commands timed as processes (scripts/startup.py's helpers): ``pinocal calibrate`` on
  ur5 40 x 10 with and without ``--no-report``, ``pinocal simulate`` of that file, ``pinocal demo``
  (``--skip-cli`` leaves them out).

Usage::

    python scripts/benchmark.py [--runs 5] [--reference-runs 5] [--skip-scaling] [--skip-cli]
        [--markdown scripts/benchmark_results.md] [--readme README.md]

pyswarms and FIGAROH are optional (``pip install pinocal[bench]``, ``pip install figaroh``); a
missing one is reported as such.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import logging
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.optimize import least_squares

from pinocal.fit.batch_cost import BatchCost
from pinocal.fit.identifiability import analyse
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.solvers import PSOOptions, calibrate
from pinocal.fit.solvers.pso import unit_scale
from pinocal.model.batch import numba_kernels
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.kinematics import Kinematics
from pinocal.model.robot import load_robot
from pinocal.observations.measurements import average_poses
from pinocal.report.validation import equivalent_truth, pose_errors, relative_poses, view_stats
from pinocal.simulation.camera import (
    random_configuration,
    sample_calibration_configurations,
    sample_reference_configurations,
    simulate_measurements,
)
from pinocal.simulation.scenario import paper_scenario

START, END = "<!-- benchmark:start -->", "<!-- benchmark:end -->"
NOTES = """\
How to read it:
- The PSO and LM rows use the same simulated measurements (space arm, paper case 2: 40
  configurations x 10 repetitions, seed 2) and the same cost, H = sum |dp|^2 + k_w |delta|^2
  (adjacent pairs); the "absolute poses" rows use the same data with the plate pose estimated
  (FIGAROH: base and tool). Every data set is drawn from explicit seeds (np.random.default_rng):
  the ur5 / panda scaling rows (seed 3), the 'kinds' rows (seed 400), the CLI rows (--seed 0).
- The headline PSO comparison is pyswarms given a numpy cost vectorised over particles, the use
  its API invites (pinocal's own numpy batched cost, so the cost is as fast as the numpy-fallback
  row): it separates pinocal's compiled cost from a good numpy one. "Per-particle" is pinocal's
  reference cost: one Pinocchio forward kinematics and one pin.log6 per configuration and particle
  (~0.2 ms per particle here), so 11,500 evaluations take seconds; pyswarms handed it is as slow
  as pinocal handed it, which says the cost dominates, not that pinocal's optimiser is faster.
  pyswarms' own swarm update is cheap (the row with pinocal's batched cost).
- The batched cost runs as numba kernels (pinocal.model.batch_numba: placements, forward kinematics,
  SE(3) logs and the weighted sum in one compiled pass, serial); they are compiled on first use
  and cached on disk, and every row's untimed warm-up run absorbs that. The numpy row is the
  vectorised fallback used when numba is missing. Each row is warmed up for 0.5 s (at least one
  run) before its timed runs: right after the first call, PSO runs are ~1.5x slower for ~0.3 s.
  The "N=40" scaling row is the same problem as the first PSO row, timed later. On this shared
  2-core VM the first row's median has ranged from 0.045 to 0.078 s between invocations of this
  script minutes apart, so every ratio to it moves by as much.
- pyswarms' initial swarm comes from np.random.default_rng(seed) here, but it draws its velocities
  and its r1, r2 from numpy's global generator (np.random.seed(seed) per run), pinocal from an
  explicit Generator, so their swarms differ; the accuracy columns show the paper's PSO settings
  are far from the least-squares optimum whichever implementation runs them.
- scipy least_squares with pinocal's analytic Jacobian: fun = Problem.residuals, jac = the
  Jacobian of Problem.residuals_and_jacobian (residuals recomputed, as a user would write it),
  scipy's default tolerances; it isolates pinocal's LM loop from its residual and Jacobian code.
- FIGAROH: its own scipy least_squares(method="lm") with finite differences on its own cost
  (calc_updated_fkm + SE(3) log residuals, position weight 1, orientation weight sqrt(k_w)), after
  its own QR parameter selection (time given in the note, not in the median). Its poses live in
  the plate frame, so its aligned figure takes the best rigid fit to the true base (generous); the
  relative view needs no gauge and compares like with like.
- CLI rows: each command run as a process (`python -m pinocal.cli ...`, the same main() as the
  `pinocal` console script) by scripts/startup.py's helpers, wall time from start to exit, one
  untimed run first, then the median of the runs. What was run: `pinocal simulate --robot ur5
  --n-poses 40 --repetitions 10 --seed 0 --out ur5.csv` (once, untimed), then `pinocal calibrate
  --robot ur5 --data ur5.csv --out cal --force -q [--no-report]`, `pinocal simulate ... --force`
  again (timed) and `pinocal demo --out demo --seed 0 --force -q`. Their notes give calibrate's
  stage medians from its timing.json; "start-up" is the rest (interpreter and imports).
- Times are wall-clock on a shared machine; the load average is in the header.
"""


@dataclass(frozen=True)
class Case:
    """Simulated data for one benchmark case.

    Attributes:
        label: Short description.
        problem: The adjacent-pair problem on the identifiable set.
        plate_problem: The same data in the ``plate`` formulation (estimated plate pose).
        p_true: Truth to compare with (for generic models, expressed on the identifiable set).
        reference_qs: Validation configurations, shape (20, nq).
    """

    label: str
    problem: Problem
    plate_problem: Problem
    p_true: np.ndarray
    reference_qs: np.ndarray


@dataclass(frozen=True)
class Row:
    """One line of the table."""

    group: str
    name: str
    times: list[float]
    position_mm: float
    orientation_mrad: float
    relative_position_mm: float
    relative_orientation_mrad: float
    note: str = ""

    @property
    def median(self) -> float:
        return statistics.median(self.times)


def space_arm_case(n: int, seed: int = 2) -> Case:
    """The paper's scenario with n calibration configurations x 10 repetitions."""
    scenario = paper_scenario()
    model = scenario.error_model
    rng = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)]
    qs = sample_calibration_configurations(model.robot, scenario.plate, n, rng[0])
    reference_qs = sample_reference_configurations(model.robot, 20, rng[1])
    true_robot = model.apply(scenario.p_true)
    data = simulate_measurements(true_robot, scenario.plate, qs, rng[2], scenario.noise, 10)
    return _case(f"space arm (6 joints, D-H), N={n}", model, data, scenario.p_true, reference_qs)


def generic_case(robot_name: str, n: int, seed: int = 3) -> Case:
    """A generic-model arm from example-robot-data with random injected errors (1 mm, 1 mrad)."""
    scenario = paper_scenario()
    model = GenericErrorModel(load_robot(robot_name))
    rng = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4)]
    robot_model = model.robot.model
    # seeded: uniform within the joint limits, from this case's own generators
    qs = np.array([random_configuration(model.robot, rng[1]) for _ in range(n)])
    reference_qs = np.array([random_configuration(model.robot, rng[3]) for _ in range(20)])
    p_true = rng[0].normal(0, 1e-3, model.size)
    data = simulate_measurements(
        model.apply(p_true), scenario.plate, qs, rng[2], scenario.noise, 10
    )
    joints = robot_model.njoints - 1
    return _case(
        f"{robot_name} ({joints} joints, generic), N={n}", model, data, p_true, reference_qs
    )


def _case(label, model, data, p_true, reference_qs) -> Case:
    k_w = default_kw(paper_scenario().noise)
    full = Problem(model, data, "adjacent", k_w=k_w)
    free = analyse(full).free
    problem = full.with_free(free)
    plate = Problem(model, data, "plate", k_w=k_w).with_free(
        analyse(Problem(model, data, "plate", k_w=k_w)).free
    )
    if isinstance(model, GenericErrorModel):
        p_true = equivalent_truth(model, p_true, free, reference_qs)
    return Case(label, problem, plate, p_true, reference_qs)


def accuracy(case: Case, parameters: list[np.ndarray], free: tuple[int, ...]) -> tuple[float, ...]:
    """Median over runs of the max position [mm] and orientation [mrad] reference errors, in the
    aligned and then the relative view."""
    model = case.problem.error_model
    values = []
    for p in parameters:
        stats = view_stats(model, case.p_true, p, case.reference_qs, free)
        a, r = stats["aligned"], stats["relative"]
        values.append(
            (a.position_max_mm, a.orientation_max_mrad, r.position_max_mm, r.orientation_max_mrad)
        )
    return tuple(float(v) for v in np.median(values, axis=0))


def timed(
    run: Callable[[int], np.ndarray], runs: int, warm_up_s: float = 0.5
) -> tuple[list[float], list[np.ndarray]]:
    """Wall times and results of ``runs`` calls run(seed), after untimed warm-up calls.

    The warm-up repeats run(0) until warm_up_s seconds have passed (at least once): it absorbs
    the numba kernels' compilation or cache loading, and the first few PSO runs after it, which
    on this machine are ~1.5x slower than the steady state for about 0.3 s.
    """
    start = time.perf_counter()
    run(0)
    while time.perf_counter() - start < warm_up_s:
        run(0)
    times, results = [], []
    for seed in range(runs):
        start = time.perf_counter()
        results.append(run(seed))
        times.append(time.perf_counter() - start)
    return times, results


# --- PSO -----------------------------------------------------------------------------------------


def pso_rows(case: Case, runs: int, reference_runs: int) -> list[Row]:
    problem, free = case.problem, case.problem.free
    rows = []

    def pinocal_pso(batched: bool) -> Callable[[int], np.ndarray]:
        def run(seed: int) -> np.ndarray:
            options = PSOOptions(batched=batched)
            return calibrate(
                problem, "pso", rng=np.random.default_rng(seed), pso=options
            ).parameters

        return run

    engine = BatchCost(problem).engine
    times, p = timed(pinocal_pso(True), runs)
    rows.append(
        Row("PSO", f"pinocal PSO, batched cost ({engine})", times, *accuracy(case, p, free))
    )
    if engine != "numpy":
        rows.append(numpy_pso_row(case, runs))
    times, p = timed(pinocal_pso(False), reference_runs)
    rows.append(
        Row("PSO", "same PSO, per-particle Pinocchio cost", times, *accuracy(case, p, free))
    )
    rows += pyswarms_rows(case, runs, reference_runs)
    return rows


def numpy_pso_row(case: Case, runs: int) -> Row:
    """The same PSO with the batched cost forced onto its numpy fallback."""
    problem = case.problem.with_free(case.problem.free)  # a fresh problem: its own cost cache
    # Problem.costs keeps its BatchCost in the instance dict; seed it with the numpy engine.
    object.__setattr__(problem, "_batch_cost", BatchCost(problem, engine="numpy"))
    times, p = timed(
        lambda seed: calibrate(problem, "pso", rng=np.random.default_rng(seed)).parameters, runs
    )
    return Row(
        "PSO", "same PSO, batched cost (numpy fallback)", times, *accuracy(case, p, problem.free)
    )


def pyswarms_rows(case: Case, runs: int, reference_runs: int) -> list[Row]:
    try:
        import pyswarms
    except ImportError as exc:
        return [Row("PSO", "pyswarms GlobalBestPSO", [float("nan")], *[np.nan] * 4, f"{exc}")]
    logging.getLogger("pyswarms").setLevel(logging.ERROR)
    problem, free = case.problem, case.problem.free
    options = PSOOptions()
    scale, centre = unit_scale(problem, options), problem.x0()

    def run_with(cost: Callable[[np.ndarray], np.ndarray]) -> Callable[[int], np.ndarray]:
        def run(seed: int) -> np.ndarray:
            # The initial swarm from this run's own Generator; pyswarms draws its velocities and
            # its r1, r2 from numpy's global generator, which only np.random.seed can seed.
            init = np.random.default_rng(seed).uniform(
                -options.search_range, options.search_range, (options.n_particles, problem.size)
            )
            np.random.seed(seed)
            optimizer = pyswarms.single.GlobalBestPSO(
                n_particles=options.n_particles,
                dimensions=problem.size,
                options={"c1": options.c1, "c2": options.c2, "w": options.inertia},
                velocity_clamp=(-options.v_max, options.v_max),
                init_pos=init,
            )
            with (
                contextlib.redirect_stdout(io.StringIO()),
                contextlib.redirect_stderr(io.StringIO()),
            ):
                _, best = optimizer.optimize(cost, iters=options.max_iterations, verbose=False)
            return problem.parameters(centre + best * scale)

        return run

    def per_particle(X: np.ndarray) -> np.ndarray:
        return problem.costs(centre + X * scale, batched=False)

    def batched(X: np.ndarray) -> np.ndarray:
        return problem.costs(centre + X * scale)

    # A numpy cost vectorised over the particles, the use pyswarms' API invites: the batched
    # engine forced onto numpy, on a fresh problem (Problem.costs caches its BatchCost).
    vector_problem = problem.with_free(free)
    object.__setattr__(vector_problem, "_batch_cost", BatchCost(vector_problem, engine="numpy"))

    def vectorised(X: np.ndarray) -> np.ndarray:
        return vector_problem.costs(centre + X * scale)

    version = getattr(pyswarms, "__version__", "?")
    times, p = timed(run_with(vectorised), runs)
    rows = [
        Row(
            "PSO",
            f"pyswarms {version} GlobalBestPSO, numpy cost vectorised over particles",
            times,
            *accuracy(case, p, free),
            "pyswarms' intended use: the headline comparison",
        )
    ]
    times, p = timed(run_with(per_particle), reference_runs)
    rows.append(
        Row(
            "PSO",
            f"pyswarms {version} GlobalBestPSO, per-particle cost",
            times,
            *accuracy(case, p, free),
            "a Python loop over particles: measures the cost function, not the optimiser",
        )
    )
    times, p = timed(run_with(batched), runs)
    rows.append(
        Row(
            "PSO",
            f"pyswarms {version} GlobalBestPSO, pinocal batched cost ({BatchCost(problem).engine})",
            times,
            *accuracy(case, p, free),
            "isolates pyswarms' own overhead",
        )
    )
    return rows


# --- least squares -------------------------------------------------------------------------------


def lm_rows(case: Case, runs: int, figaroh_runs: int) -> list[Row]:
    problem, free = case.problem, case.problem.free
    result = calibrate(problem, "lm")
    times, p = timed(lambda seed: calibrate(problem, "lm").parameters, runs)
    per_it = statistics.median(times) / max(result.nit, 1)
    rows = [
        Row(
            "LM",
            "pinocal LM, analytic Jacobian (adjacent pairs)",
            times,
            *accuracy(case, p, free),
            f"{result.nit} it, {per_it * 1e3:.2f} ms/it, {result.message}",
        )
    ]

    calls = [0]

    def residuals(x: np.ndarray) -> np.ndarray:
        calls[0] += 1
        return problem.residuals(x)

    def scipy_fd(seed: int) -> np.ndarray:
        calls[0] = 0
        fit = least_squares(residuals, problem.x0(), jac="2-point", method="lm")
        return problem.parameters(fit.x)

    times, p = timed(scipy_fd, runs)
    rows.append(
        Row(
            "LM",
            _scipy_name("lm", analytic=False),
            times,
            *accuracy(case, p, free),
            f"{calls[0]} residual evaluations (Jacobian columns included)",
        )
    )
    rows += scipy_analytic_rows(case, runs)
    plate, plate_free = case.plate_problem, case.plate_problem.free
    result = calibrate(plate, "lm")
    times, p = timed(lambda seed: calibrate(plate, "lm").parameters, runs)
    rows.append(
        Row(
            "LM",
            "pinocal LM, analytic Jacobian (absolute poses, estimated plate)",
            times,
            *accuracy(case, p, plate_free),
            f"{result.nit} it, {statistics.median(times) / max(result.nit, 1) * 1e3:.2f} ms/it",
        )
    )
    rows += compiled_lm_rows(case, runs)
    rows.append(figaroh_row(case, figaroh_runs))
    return rows


def compiled_lm_rows(case: Case, runs: int) -> list[Row]:
    """pinocal's LM with the compiled engine (numba kernels for the kinematics and pose errors;
    ``auto`` takes it from 10,000 configurations on), on the two problems of the rows above."""
    rows = []
    for problem, what in ((case.problem, "adjacent pairs"), (case.plate_problem, "absolute poses")):
        compiled = problem.with_engine("numba")
        result = calibrate(compiled, "lm")
        times, p = timed(lambda seed, c=compiled: calibrate(c, "lm").parameters, runs)
        per_it = statistics.median(times) / max(result.nit, 1)
        rows.append(
            Row(
                "LM",
                f"pinocal LM, analytic Jacobian, compiled engine ({what})",
                times,
                *accuracy(case, p, problem.free),
                f"{result.nit} it, {per_it * 1e3:.2f} ms/it",
            )
        )
    return rows


def _scipy_name(method: str, analytic: bool) -> str:
    jacobian = "pinocal's analytic Jacobian" if analytic else "finite-difference Jacobian"
    return f"scipy least_squares(method='{method}'), {jacobian}"


_SCIPY_STOP = {1: "gtol", 2: "ftol", 3: "xtol", 4: "ftol and xtol"}  # least_squares' status


def scipy_analytic_rows(case: Case, runs: int) -> list[Row]:
    """scipy ``least_squares`` handed pinocal's residuals and analytic Jacobian, as a user would.

    ``fun`` is :meth:`Problem.residuals`, ``jac`` the Jacobian half of
    :meth:`Problem.residuals_and_jacobian` (its residuals are recomputed and dropped: scipy asks
    for the two separately), scipy's default tolerances.
    """
    problem, free = case.problem, case.problem.free

    def jacobian(x: np.ndarray) -> np.ndarray:
        return problem.residuals_and_jacobian(x)[1]

    rows = []
    for method in ("lm", "trf"):

        def run(seed: int, method: str = method) -> np.ndarray:
            fit = least_squares(problem.residuals, problem.x0(), jac=jacobian, method=method)
            return problem.parameters(fit.x)

        fit = least_squares(problem.residuals, problem.x0(), jac=jacobian, method=method)
        times, p = timed(run, runs)
        rows.append(
            Row(
                "LM",
                _scipy_name(method, analytic=True),
                times,
                *accuracy(case, p, free),
                f"{fit.nfev} residual, {fit.njev} Jacobian evaluations, "
                f"stopped on {_SCIPY_STOP.get(fit.status, f'status {fit.status}')}",
            )
        )
    return rows


def figaroh_row(case: Case, runs: int) -> Row:
    """FIGAROH's geometric calibration on the same measurements, if FIGAROH is installed.

    Runs in a temporary working directory: importing FIGAROH opens ``report.log`` there.
    """
    here = os.getcwd()
    with tempfile.TemporaryDirectory() as folder:
        os.chdir(folder)
        try:
            return _figaroh_row(case, runs, Path(folder))
        finally:
            os.chdir(here)


def _figaroh_row(case: Case, runs: int, folder: Path) -> Row:
    name = "FIGAROH, scipy LM (absolute poses, estimated base and tool)"
    try:
        import figaroh  # noqa: F401
    except ImportError as exc:
        return Row("LM", name, [float("nan")], *[np.nan] * 4, f"not run: {exc}")
    try:
        return _figaroh(case, runs, folder, name)
    except Exception as exc:  # an external tool: report whatever stops it, plainly
        return Row(
            "LM", name, [float("nan")], *[np.nan] * 4, f"failed: {type(exc).__name__}: {exc}"
        )


def _figaroh(case: Case, runs: int, folder: Path, name: str) -> Row:
    """Write FIGAROH's CSV + unified YAML, calibrate, and score its model like pinocal's.

    FIGAROH measures a marker pose in a world frame: here the world is the plate and the marker
    is the camera, so each sample is ``cMt = tMc^-1`` as (x, y, z, roll, pitch, yaw). Its
    ``full_params`` model estimates the world-to-base pose, 6 placement errors per joint and the
    tool-to-marker pose, reduced by its own QR; the residual is its SE(3) log map with the same
    weights as pinocal (position 1, orientation sqrt(k_w)).
    """
    import pandas as pd
    from figaroh.calibration.base_calibration import BaseCalibration
    from figaroh.calibration.calibration_tools import calc_updated_fkm

    problem = case.plate_problem
    robot, measurements = problem.error_model.robot, problem.measurements
    joints = list(robot.model.names[1:])
    rows = []
    for q, tMc in zip(measurements.qs, measurements.tMc, strict=True):
        cMt = pin.SE3(tMc).inverse()
        rows.append([*cMt.translation, *pin.rpy.matrixToRpy(cMt.rotation), *q])
    columns = ["x1", "y1", "z1", "phix1", "phiy1", "phiz1", *joints]
    pd.DataFrame(rows, columns=columns).to_csv(folder / "data.csv", index=False)
    (folder / "config.yaml").write_text(
        _FIGAROH_CONFIG.format(
            joints=joints,
            tool=robot.camera_frame,
            last=joints[-1],
            data=folder / "data.csv",
            n=len(measurements),
        )
    )
    weight = float(np.sqrt(problem.k_w))

    calls = [0]

    class Calibration(BaseCalibration):
        def cost_function(self, var: np.ndarray) -> np.ndarray:
            calls[0] += 1
            poses = calc_updated_fkm(self.model, self.data, var, self.q_measured, self.calib_config)
            residuals = self._compute_logmap_residuals(self.PEE_measured, poses)
            return self.apply_measurement_weighting(residuals, pos_weight=1.0, orient_weight=weight)

    quiet = logging.getLogger("figaroh")
    quiet.setLevel(logging.ERROR)
    times, result, calibration, setup = [], None, None, []
    for _ in range(runs):
        sink = io.StringIO()
        with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
            start = time.perf_counter()
            calibration = Calibration(
                pin.RobotWrapper(robot.model.copy()), str(folder / "config.yaml")
            )
            calibration.calib_config.setdefault("known_baseframe", False)
            calibration.calib_config.setdefault("known_tipframe", False)
            calibration.initialize()
            setup.append(time.perf_counter() - start)
            start, calls[0] = time.perf_counter(), 0
            result, _ = calibration.solve_optimisation(max_iterations=1)
            times.append(time.perf_counter() - start)
    scores = _figaroh_scores(case, calibration, result.x)
    note = (
        f"{len(result.x)} parameters, {calls[0]} residual evaluations, FIGAROH "
        f"{_version('figaroh')}; its parameter selection (initialize) takes another "
        f"{statistics.median(setup):.2f} s; aligned = best rigid fit of its base (see text)"
    )
    return Row("LM", name, times, *scores, note)


_FIGAROH_CONFIG = """\
robot:
  name: space_arm
  properties:
    joints:
      active_joints: {joints}
tasks:
  calibration:
    enabled: true
    type: kinematic_calibration
    parameters:
      calibration_level: full_params
      include_non_geometric: false
      outlier_threshold: 1.0
    kinematics:
      base_frame: universe
      tool_frame: {tool}
    measurements:
      markers:
        - name: camera
          reference_joint: {last}
          measurable_dof: [true, true, true, true, true, true]
    data:
      source_file: {data}
      number_of_samples: {n}
"""


def _figaroh_scores(case: Case, calibration, x: np.ndarray) -> tuple[float, ...]:
    """FIGAROH's predicted camera poses at the reference configurations against the truth.

    Its poses are in the plate frame (through its estimated base), so the absolute comparison
    takes the best rigid transform between its frame and the robot base (Karcher mean of
    ``oMt_true oMt_model^-1``): at least as generous as pinocal's aligned view. The relative view
    needs no such choice.
    """
    from figaroh.calibration.calibration_tools import calc_updated_fkm

    config = dict(calibration.calib_config, NbSample=len(case.reference_qs))
    flat = calc_updated_fkm(calibration.model, calibration.data, x, case.reference_qs, config)
    values = flat.reshape(6, -1).T
    model = [pin.SE3(pin.rpy.rpyToMatrix(*v[3:]), v[:3]) for v in values]
    true = Kinematics(case.problem.error_model).poses(case.p_true, case.reference_qs)
    gauge = average_poses([t * m.inverse() for t, m in zip(true, model, strict=True)])
    aligned = pose_errors(true, [gauge * m for m in model])
    relative = pose_errors(relative_poses(true), relative_poses(model))
    return (
        float(aligned[0].max() * 1e3),
        float(aligned[1].max() * 1e3),
        float(relative[0].max() * 1e3),
        float(relative[1].max() * 1e3),
    )


def _numba_version() -> str:
    if numba_kernels() is None:
        return "not importable (numpy fallback)"
    return _version("numba")


def _version(package: str) -> str:
    from importlib.metadata import version

    return version(package)


# --- scaling -------------------------------------------------------------------------------------


def scaling_rows(runs: int) -> list[Row]:
    pso, lm = [], []
    cases = [space_arm_case(n) for n in (16, 40, 100, 400)]
    cases += [generic_case("ur5", 40), generic_case("panda", 40)]
    for case in cases:
        problem, free = case.problem, case.problem.free
        times, p = timed(
            lambda seed, problem=problem: (
                calibrate(problem, "pso", rng=np.random.default_rng(seed)).parameters
            ),
            runs,
        )
        n, iterations = len(problem.measurements), PSOOptions().max_iterations
        per = statistics.median(times) / (n * iterations) * 1e6
        pso.append(
            Row(
                "PSO scaling",
                case.label,
                times,
                *accuracy(case, p, free),
                f"{problem.size} unknowns, {per:.1f} us per configuration and iteration",
            )
        )
        result = calibrate(problem, "lm")
        times, p = timed(lambda seed, problem=problem: calibrate(problem, "lm").parameters, runs)
        lm.append(
            Row(
                "LM scaling",
                case.label,
                times,
                *accuracy(case, p, free),
                f"{result.nit} it, {statistics.median(times) / max(result.nit, 1) * 1e3:.2f} ms/it",
            )
        )
    return pso + lm


# --- report --------------------------------------------------------------------------------------


def table(rows: list[Row]) -> str:
    """A markdown table: median time, ratio to the group's first row, accuracy."""
    lines = [
        "| group | contender | median time [s] | runs | ratio | aligned pos / ori max "
        "[mm / mrad] | relative pos / ori max [mm / mrad] | note |",
        "|---|---|---:|---:|---:|---:|---:|---|",
    ]
    base: dict[str, float] = {}
    for row in rows:
        base.setdefault(row.group, row.median)
        ratio = row.median / base[row.group]
        lines.append(
            f"| {row.group} | {row.name} | {_fmt(row.median)} | {len(row.times)} | "
            f"{'' if np.isnan(ratio) else f'{ratio:.1f}x'} | "
            f"{_pair(row.position_mm, row.orientation_mrad)} | "
            f"{_pair(row.relative_position_mm, row.relative_orientation_mrad)} | {row.note} |"
        )
    return "\n".join(lines)


def _pair(a: float, b: float) -> str:
    """Two accuracy values as 'a / b' (3 decimals); 'n/a' for what was not measured."""
    if np.isnan(a) and np.isnan(b):
        return "n/a"
    return " / ".join("n/a" if np.isnan(v) else f"{v:.3f}" for v in (a, b))


def _fmt(t: float) -> str:
    return "n/a" if np.isnan(t) else f"{t:.4f}" if t < 1 else f"{t:.2f}"


def header(runs: int) -> str:
    return (
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, numpy {np.__version__}, pin {pin.__version__}, "
        f"numba {_numba_version()}, "
        f"load average at start {os.getloadavg()[0]:.1f}. "
        f"Median of {runs} runs (the per-particle and pyswarms-per-particle rows: see `runs`). "
        "Ratio: time / time of the first row of its group. Accuracy: median over the runs of the "
        "max reference errors at 20 independent configurations, aligned and relative views "
        "(the 'kinds' rows: held-out RMS in the sensor frame; the 'CLI' rows: wall time of the "
        "whole process, no accuracy)."
    )


def _faster(ratio: float) -> str:
    """A time ratio (theirs / ours) as "Nx faster" or "Nx slower", as measured."""
    return f"{ratio:.1f}x faster" if ratio >= 1 else f"{1 / ratio:.1f}x slower"


def targets(rows: list[Row]) -> str:
    """The issue's targets, checked against this run's medians."""
    by = {(row.group, row.name): row for row in rows}
    pso = next(row for row in rows if row.group == "PSO")  # pinocal's batched cost
    lm = by[("LM", "pinocal LM, analytic Jacobian (adjacent pairs)")]
    plate = by[("LM", "pinocal LM, analytic Jacobian (absolute poses, estimated plate)")]
    figaroh = [r for r in rows if r.name.startswith("FIGAROH")]

    def pyswarms(kind: str) -> Row | None:
        found = [r for r in rows if r.group == "PSO" and "pyswarms" in r.name and kind in r.name]
        return found[0] if found and not np.isnan(found[0].median) else None

    lines = [
        f"- PSO, paper case 2 (40 configurations, 23 x 500): {pso.median:.3f} s "
        f"(target <= 0.5 s: {'met' if pso.median <= 0.5 else 'NOT met'}).",
    ]
    if vectorised := pyswarms("vectorised over particles"):
        lines.append(
            "- Headline: vs pyswarms given a numpy cost vectorised over particles (its intended "
            f"use): pinocal {_faster(vectorised.median / pso.median)}, as measured."
        )
    if per_particle := pyswarms("per-particle cost"):
        ratio = per_particle.median / pso.median
        lines.append(
            f"- vs pyswarms on the per-particle cost: {_faster(ratio)} (former "
            f"target >= 50x: {'met' if ratio >= 50 else 'NOT met'}); a Python loop over particles "
            "against a compiled batched cost, so it compares cost functions, not optimisers."
        )
    if overhead := pyswarms("pinocal batched cost"):
        lines.append(
            f"- pyswarms given pinocal's batched cost: {overhead.median:.3f} s, "
            f"{overhead.median / pso.median:.1f}x pinocal's time (pyswarms' own overhead)."
        )
    lines.append(
        f"- LM, paper case 2, to convergence: {lm.median * 1e3:.1f} ms "
        f"(target <= 50 ms: {'met' if lm.median <= 0.05 else 'NOT met'})."
    )
    scipy = [
        f"'{method}' with {'pinocal analytic Jacobian' if analytic else 'finite differences'} "
        f"{row.median * 1e3:.1f} ms ({row.median / lm.median:.1f}x)"
        for method, analytic in (("lm", False), ("lm", True), ("trf", True))
        if (row := by.get(("LM", _scipy_name(method, analytic))))
    ]
    if scipy:
        lines.append(
            f"- scipy least_squares on the same problem (x pinocal LM's time): {'; '.join(scipy)}."
        )
    if figaroh and not np.isnan(figaroh[0].median):
        f = figaroh[0]
        better = (
            plate.relative_position_mm <= f.relative_position_mm
            and plate.relative_orientation_mrad <= f.relative_orientation_mrad
        )
        lines.append(
            "- vs FIGAROH on the same absolute measurements: pinocal LM "
            f"{plate.median * 1e3:.1f} ms vs {f.median * 1e3:.0f} ms "
            f"({f.median / plate.median:.0f}x faster), relative-view "
            f"accuracy {plate.relative_position_mm:.3f} / {plate.relative_orientation_mrad:.3f} vs "
            f"{f.relative_position_mm:.3f} / {f.relative_orientation_mrad:.3f} mm / mrad "
            f"({'equal or better' if better else 'WORSE'})."
        )
    scaling = [r for r in rows if r.group == "PSO scaling" and "space arm" in r.name]
    if len(scaling) >= 2:
        first, last = scaling[0], scaling[-1]
        n0, n1 = (int(r.name.rsplit("N=", 1)[1]) for r in (first, last))
        lines.append(
            f"- PSO cost vs configurations: {n1 / n0:.0f}x the configurations took "
            f"{last.median / first.median:.1f}x the time (linear or better: fixed per-iteration "
            "overhead is amortised)."
        )
    cli = [r for r in rows if r.group == "CLI"]
    if cli:
        first = cli[0]  # calibrate --no-report, the end-to-end target
        lines.append(
            f"- End-to-end `{first.name}`: {first.median:.2f} s as a process (target <= 0.8 s: "
            f"{'met' if first.median <= 0.8 else 'NOT met'}); "
            + "; ".join(f"`{r.name}` {r.median:.2f} s" for r in cli[1:])
            + "."
        )
    return "\n".join(lines)


def write_readme(path: Path, text: str) -> None:
    """Replace what is between the README's benchmark markers (append a section if absent)."""
    old = path.read_text() if path.exists() else ""
    if START in old and END in old:
        new = old[: old.index(START)] + f"{START}\n{text}\n{END}" + old[old.index(END) + len(END) :]
    else:
        new = old.rstrip() + f"\n\n## Benchmark\n\n{START}\n{text}\n{END}\n"
    path.write_text(new)


def kind_rows(runs: int) -> list[Row]:
    """LM per observation kind on the ur5, 40 configurations (seeded), hand-eye start included.

    The accuracy columns hold the held-out error in the sensor's frame (100 new noise-free
    configurations, frames from the fit): position RMS [mm] / orientation RMS [mrad]; there is no
    relative view for tracker data.
    """
    import observations_study as study

    rows = []
    for kind in study.KINDS:
        model, _, data, held = study.scenario("ur5", kind, 400)
        problem, result = study.fit(model, data, kind, study.NOISE[kind])

        def run(seed: int, model=model, data=data, kind=kind) -> np.ndarray:  # noqa: ANN001
            return study.fit(model, data, kind, study.NOISE[kind])[1].x

        times, _ = timed(run, runs)
        errors = study.sensor_errors(problem, result.x, held)
        rows.append(
            Row(
                "kinds",
                f"pinocal LM, {kind} (ur5, 40, start + identifiability + fit)",
                times,
                errors["position_rms_mm"],
                errors.get("orientation_rms_mrad", float("nan")),
                float("nan"),
                float("nan"),
                f"{result.nit} it, fit {result.time_s * 1e3:.1f} ms; held-out RMS, sensor frame",
            )
        )
    return rows


def cli_rows(runs: int) -> list[Row]:
    """End-to-end commands as a user runs them: one process each, wall time, ``runs`` after one
    untimed run, with scripts/startup.py's helpers. ``calibrate`` reads ur5 40 x 10 simulated by
    the ``simulate`` row (seed 0); ``demo`` runs the paper on the space arm (seed 0)."""
    import startup

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        data = folder / "ur5.csv"
        subprocess.run(startup.simulate_command(data), check=True, capture_output=True)
        for no_report in (True, False):
            times, breakdown = startup.calibrate_runs(data, folder / "cal", runs, no_report)
            stages = ", ".join(f"{name} {t:.3f}" for name, t in breakdown.items())
            rows.append(
                Row(
                    "CLI",
                    "pinocal calibrate --robot ur5 (40 x 10)" + " --no-report" * no_report,
                    times,
                    *[np.nan] * 4,
                    f"median stages [s] (timing.json; start-up = the rest): {stages}",
                )
            )
        simulate = startup.simulate_command(folder / "again.csv") + ["--force"]
        rows.append(
            Row(
                "CLI",
                "pinocal simulate --robot ur5 --n-poses 40 --repetitions 10 --seed 0",
                startup.walls(simulate, runs),
                *[np.nan] * 4,
                "writes the measurement CSV and its truth",
            )
        )
        rows.append(
            Row(
                "CLI",
                "pinocal demo --seed 0",
                startup.walls(startup.demo_command(folder / "demo"), runs),
                *[np.nan] * 4,
                "paper scenario, every method, report.html and figures",
            )
        )
    return rows


def all_rows(args: argparse.Namespace) -> list[Row]:
    """Every row of the table, in order."""
    case = space_arm_case(40)
    rows = pso_rows(case, args.runs, args.reference_runs)
    rows += lm_rows(case, max(args.runs, 20), args.runs)
    rows += kind_rows(args.runs)
    if not args.skip_scaling:
        rows += scaling_rows(args.runs)
    if not args.skip_cli:
        rows += cli_rows(args.runs)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="runs per contender (median)")
    parser.add_argument("--reference-runs", type=int, default=5, help="runs of the slow rows")
    parser.add_argument("--markdown", type=Path, help="also write the table to this file")
    parser.add_argument("--readme", type=Path, help="replace the README's benchmark section")
    parser.add_argument("--skip-scaling", action="store_true")
    parser.add_argument("--skip-cli", action="store_true", help="no end-to-end CLI rows")
    args = parser.parse_args(argv)
    logging.disable(logging.INFO)  # FIGAROH logs every config parse at INFO
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    started = time.perf_counter()
    here = os.getcwd()
    with tempfile.TemporaryDirectory() as scratch:
        os.chdir(scratch)  # pyswarms and FIGAROH write report.log into the working directory
        try:
            rows = all_rows(args)
        finally:
            os.chdir(here)
    text = header(args.runs) + "\n\n" + table(rows) + "\n\n" + targets(rows) + "\n\n" + NOTES
    text += f"\n\nCommand: `python scripts/benchmark.py {' '.join(argv or sys.argv[1:])}`"
    text += f" (total {time.perf_counter() - started:.0f} s)."
    print(text)
    if args.markdown:
        args.markdown.write_text(text + "\n")
    if args.readme:
        write_readme(args.readme, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
