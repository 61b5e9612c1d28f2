"""The front door of planning: which configurations to record, safe and most informative.

:func:`plan_calibration` draws a pool of safe visible configurations
(:mod:`pinocal.plan.candidates`), finds the parameters they can identify
(:func:`pinocal.fit.identifiability.analyse`, the test ``calibrate`` applies), computes each
candidate's information (:mod:`pinocal.plan.information`), selects N by a greedy start and
exchanges on the chosen criterion (:mod:`pinocal.plan.select`), orders them for short joint
motion (:mod:`pinocal.plan.tour`), and predicts the result of the plan and of a random set of the
pool of the same size: parameter standard errors (the Cramér-Rao bound of the ``plate``
formulation), the RMS pose error they leave over the joint range, and the held-out error: the RMS
position error in the sensor's frame, with the fixed frame as estimated too, at the reference
configurations (the pool's first, independent uniform samples of the safe visible set: where the
arm will be used in view), which the ``pose`` criterion minimises (its reference configurations
are held apart from the selection).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.fit.identifiability import Identifiability, analyse, minimum_configurations
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.uncertainty import predicted_pose_rms
from pinocal.model.error_models.base import ErrorModel
from pinocal.model.robot import Robot, camera_pose
from pinocal.observations import POSE_KINDS, Nuisance
from pinocal.plan import criteria
from pinocal.plan.candidates import (
    CAMERA_KIND,
    Candidates,
    Setup,
    candidate_pool,
)
from pinocal.plan.information import Blocks, exact_measurements, fixed_frame, information_blocks
from pinocal.plan.select import Selection, select
from pinocal.plan.self_collision import collision_checker
from pinocal.plan.tour import joint_distances, path_length, tour
from pinocal.simulation.camera import NoiseModel, random_configuration

REFERENCE_SIZE = 200  # reference configurations of the held-out error (the pool's uniform part)
SEED_SHARE = 25  # one pool configuration in SEED_SHARE is found by rejection, the rest by chains
IDENTIFY_SAMPLE = 300  # pool configurations used to find the identifiable parameters
WORKSPACE_SEED = 20111087  # the predicted pose error's configurations (as calibrate's)
WORKSPACE_SIZE = 100


@dataclass(frozen=True)
class Assessment:
    """What the information of a set of configurations predicts.

    Attributes:
        criterion: The criterion's value (see :func:`pinocal.plan.criteria.value`; scaled units).
        o1: Smallest singular value of the whitened, scaled Jacobian.
        log_det: log det of the parameter information (scaled units).
        standard_errors: Predicted standard error of each identified parameter [m or rad].
        position_rms: Predicted RMS measured-frame position error over the joint range [m].
        orientation_rms: The same for orientation [rad].
        held_out_rms: Predicted RMS position error in the sensor's frame at the reference
            configurations, fixed frame as estimated [m] (module docstring).
    """

    criterion: float
    o1: float
    log_det: float
    standard_errors: np.ndarray
    position_rms: float
    orientation_rms: float
    held_out_rms: float


@dataclass(frozen=True)
class Plan:
    """A calibration plan (see the module docstring).

    Attributes:
        qs: The planned configurations in visiting order, shape (N, nq) [rad or m].
        criterion: ``D``, ``E``, ``A`` or ``pose``.
        observation: Observation kind planned for.
        identified: Names of the identified parameters.
        planned: Prediction for the plan (with the existing data, if any).
        random: Prediction for a random set of the pool of the same size (with the existing data).
        random_qs: That random set, shape (N, nq).
        n_existing: Configurations of existing data the plan adds to.
        n_candidates: Size of the candidate pool (reference configurations included).
        n_reference: Reference configurations of the held-out error (held apart for ``pose``).
        tried: Configurations sampled to fill the pool.
        rejected: Sampled configurations rejected, by test.
        path_length: Joint motion along the plan [rad or m] (from the last existing configuration).
        selection: The selection's details (exchanges, passes).
        times: Wall time of each stage [s].
    """

    qs: np.ndarray
    criterion: str
    observation: str
    identified: tuple[str, ...]
    planned: Assessment
    random: Assessment
    random_qs: np.ndarray
    n_existing: int
    n_candidates: int
    n_reference: int
    tried: int
    rejected: dict[str, int]
    path_length: float
    selection: Selection
    times: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class _Context:
    """What the assessments share: the problem's parts and the candidates' information."""

    error_model: ErrorModel
    observation: str
    nuisance: Nuisance
    noise: NoiseModel
    blocks: Blocks
    M0: np.ndarray | None
    W: np.ndarray | None  # the criterion's weight, if any
    W_held_out: np.ndarray  # of the held-out error (the pose criterion's W)


def identifiable(
    error_model: ErrorModel,
    observation: str,
    qs: np.ndarray,
    nuisance: Nuisance,
    noise: NoiseModel,
) -> Identifiability:
    """The parameters configurations qs identify, as ``calibrate`` would find them."""
    measurements = exact_measurements(error_model, observation, qs, nuisance)
    problem = Problem(
        error_model, measurements, "plate", None, default_kw(noise), None, observation
    )
    return analyse(problem)


def default_fixed_frame(
    robot: Robot, observation: str, rng: np.random.Generator, samples: int = 5000
) -> tuple[pin.SE3, float]:
    """A fixed frame where the sensor sees much of the workspace, and the farthest range [m].

    A camera's plate goes where ``simulate`` puts it (:func:`pinocal.workflows.pipeline.
    place_plate`). A tracker stands 1 m beyond the arm's reach on the base's x axis, half the
    reach high, looking back at the base; its range then reaches the far side of the workspace.
    """
    if observation == CAMERA_KIND:
        from pinocal.simulation.placement import place_plate

        return place_plate(robot, rng, samples).oMc, np.inf
    data = robot.model.createData()
    reach = max(
        np.linalg.norm(camera_pose(robot, data, random_configuration(robot, rng)).translation)
        for _ in range(samples // 5)
    )
    looking_back = pin.rpy.rpyToMatrix(0.0, -np.pi / 2, 0.0)  # z axis along -x
    oMw = pin.SE3(looking_back, np.array([reach + 1.0, 0.0, reach / 2]))
    return oMw, float(2 * reach + 1.5)


def workspace(error_model: ErrorModel) -> np.ndarray:
    """The fixed random configurations over the joint range of the predicted pose error."""
    rng = np.random.default_rng(WORKSPACE_SEED)
    robot = error_model.robot
    return np.array([random_configuration(robot, rng) for _ in range(WORKSPACE_SIZE)])


def assess(context: _Context, criterion: str, qs: np.ndarray, index: np.ndarray) -> Assessment:
    """Predictions for the pool configurations ``index`` (at ``qs``) plus the existing data."""
    blocks = context.blocks
    M = blocks.information(index)
    if context.M0 is not None:
        M = M + context.M0
    n_p = blocks.n_params
    value = criteria.value(criterion, M, n_p, context.W)
    F = criteria.schur(M, n_p)
    cov_scaled = np.linalg.inv(F)
    s = blocks.scale[:n_p]
    C = cov_scaled * np.outer(s, s)  # [m, rad]^2
    free = blocks.free
    em = context.error_model
    measurements = exact_measurements(em, context.observation, qs, context.nuisance)
    problem = Problem(em, measurements, "plate", free, 1.0, None, context.observation)
    size = problem.size
    C_full = np.zeros((size, size))
    C_full[:n_p, :n_p] = C
    position, orientation = predicted_pose_rms(problem, problem.x0(), C_full, workspace(em))
    held_out = criteria.value("pose", M, n_p, context.W_held_out)
    return Assessment(
        criterion=value,
        o1=criteria.o1(F),
        log_det=criteria.value("D", M, n_p),
        standard_errors=np.sqrt(np.clip(np.diag(C), 0.0, None)),
        position_rms=position,
        orientation_rms=orientation,
        held_out_rms=float(np.sqrt(held_out)),
    )


def _reference(candidates: Candidates, n: int, criterion: str) -> np.ndarray:
    """Pool positions of the reference configurations: the independent uniform ones.

    Raises:
        InvalidInput: The pool has too few uniform configurations, or (``pose``, which holds
            them apart) too few would be left.
    """
    size = min(candidates.uniform, REFERENCE_SIZE)
    left = len(candidates) - size if criterion == "pose" else len(candidates)
    if size < 8 or left < n:
        raise InvalidInput(
            f"the held-out error needs at least 8 uniformly sampled reference configurations "
            f"(and the pose criterion {n} more to choose from); the pool has "
            f"{len(candidates)} ({candidates.uniform} uniform): ask for more --candidates"
        )
    return np.arange(size)


def plan_calibration(
    error_model: ErrorModel,
    setup: Setup,
    n: int,
    rng: np.random.Generator,
    criterion: str = "pose",
    n_candidates: int = 5000,
    existing: np.ndarray | None = None,
    noise: NoiseModel = NoiseModel(),
    candidates: Candidates | None = None,
) -> Plan:
    """Plan n calibration configurations (see the module docstring).

    Args:
        error_model: The arm's error model (its robot's measured frame is the camera or tool).
        setup: Observation kind, fixed frame, view, floor.
        n: Configurations to plan.
        rng: Random generator (pool, exchange order, random comparison set).
        criterion: ``pose`` (default: the predicted held-out error, module docstring),
            ``D``, ``E`` (O1) or ``A``.
        n_candidates: Size of the candidate pool.
        existing: Configurations already measured, shape (E, nq): the plan adds to them.
        noise: The sensor's noise.
        candidates: A pool to choose from instead of sampling one.

    Raises:
        InvalidName: Unknown criterion (the message lists the valid ones).
        InvalidInput: n out of range, or too few safe visible configurations.
    """
    criteria.check_criterion(criterion)
    if not 1 <= n <= n_candidates:
        raise InvalidInput(
            f"--n-poses must be between 1 and --candidates ({n_candidates}), got {n}"
        )
    times: dict[str, float] = {}
    clock = time.perf_counter()
    robot = error_model.robot
    if candidates is None:
        checker = collision_checker(robot, setup, rng)
        seeds = max(50, n_candidates // SEED_SHARE)
        candidates = candidate_pool(robot, setup, n_candidates, rng, checker, seeds=seeds)
    times["candidates_s"], clock = time.perf_counter() - clock, time.perf_counter()
    points = setup.markers if setup.observation == "point-in-tracker" else None
    nuisance = fixed_frame(setup.oMt, points)
    pool = candidates.qs
    # A sample fixed by the pool (not by rng), so that plans of several sizes from one pool
    # estimate the same identified parameters and their predictions compare.
    chooser = np.random.default_rng(len(pool))
    sample = pool[chooser.choice(len(pool), min(IDENTIFY_SAMPLE, len(pool)), replace=False)]
    if existing is not None and len(existing):
        sample = np.vstack([sample, existing])
    ident = identifiable(error_model, setup.observation, sample, nuisance, noise)
    if not ident.free:
        raise InvalidInput(
            f"nothing to plan: no parameter of this error model is identifiable from "
            f"{setup.observation} measurements; use a larger --error-model level"
        )
    have = 0 if existing is None else len(existing)
    need = minimum_configurations(len(ident.free), "plate")
    if setup.observation in POSE_KINDS and n + have < need:  # 6 equations per configuration
        raise InvalidInput(
            f"--n-poses {n} (with {have} existing) gives {6 * (n + have)} equations for the "
            f"{len(ident.free)} identifiable parameters and the fixed frame's 6: plan at least "
            f"{need - have} configurations, or a smaller --error-model"
        )
    blocks = information_blocks(error_model, setup.observation, pool, nuisance, noise, ident.free)
    reference = _reference(candidates, n, criterion)
    W_held_out = criteria.reference_weight(blocks.E[reference])
    selectable, W = np.arange(len(pool)), None
    if criterion == "pose":
        W = W_held_out
        selectable = np.setdiff1d(selectable, reference)
    M0 = None
    if existing is not None and len(existing):
        old = information_blocks(
            error_model, setup.observation, existing, nuisance, noise, ident.free, blocks.scale
        )
        M0 = old.information(np.arange(len(old)))
    times["information_s"], clock = time.perf_counter() - clock, time.perf_counter()
    chosen = select(blocks.G[selectable], blocks.n_params, n, criterion, rng, M0, W=W)
    selection = replace(chosen, index=selectable[chosen.index])
    start = existing[-1] if existing is not None and len(existing) else None
    order = selection.index[tour(robot, pool[selection.index], start)]
    times["selection_s"], clock = time.perf_counter() - clock, time.perf_counter()
    random_index = selectable[rng.choice(len(selectable), n, replace=False)]
    context = _Context(error_model, setup.observation, nuisance, noise, blocks, M0, W, W_held_out)
    planned = assess(context, criterion, pool[order], order)
    random = assess(context, criterion, pool[random_index], random_index)
    times["assessment_s"] = time.perf_counter() - clock
    visit = pool[order] if start is None else np.vstack([start[None], pool[order]])
    length = path_length(joint_distances(robot, visit), np.arange(len(visit)))
    return Plan(
        qs=pool[order],
        criterion=criterion,
        observation=setup.observation,
        identified=ident.identified,
        planned=planned,
        random=random,
        random_qs=pool[random_index],
        n_existing=0 if existing is None else len(existing),
        n_candidates=len(pool),
        n_reference=len(reference),
        tried=candidates.tried,
        rejected=dict(candidates.rejected),
        path_length=length,
        selection=selection,
        times=times,
    )


def _assessment_record(a: Assessment, names: tuple[str, ...], units: dict[str, str]) -> dict:
    errors = {name: float(v * 1e3) for name, v in zip(names, a.standard_errors, strict=True)}
    return {
        "criterion": a.criterion,
        "o1": a.o1,
        "log_det": a.log_det,
        "standard_errors": errors,
        "standard_error_units": {name: "mm" if units[name] == "m" else "mrad" for name in names},
        "predicted_pose_error": {
            "position_rms_mm": a.position_rms * 1e3,
            "orientation_rms_mrad": a.orientation_rms * 1e3,
            "n_configurations": WORKSPACE_SIZE,
        },
        "predicted_held_out_error": {"position_rms_mm": a.held_out_rms * 1e3},
    }


def plan_record(plan: Plan, error_model: ErrorModel) -> dict:
    """The content of plan.json: criterion, predictions for the plan and for a random set."""
    units = dict(zip(error_model.names, error_model.units, strict=True))
    sel = plan.selection
    return {
        "observation": plan.observation,
        "criterion": plan.criterion,
        "criterion_meaning": criteria.MEANINGS[plan.criterion][0],
        "criterion_unit": criteria.MEANINGS[plan.criterion][1],  # "": dimensionless
        "formulation": "plate",
        "n_poses": len(plan.qs),
        "n_existing": plan.n_existing,
        "n_candidates": plan.n_candidates,
        "n_reference": plan.n_reference,
        "candidates_tried": plan.tried,
        "candidates_rejected": plan.rejected,
        "identified": list(plan.identified),
        "planned": _assessment_record(plan.planned, plan.identified, units),
        "random": _assessment_record(plan.random, plan.identified, units),
        "selection": {"exchanges": sel.exchanges, "passes": sel.passes},
        "joint_path_length": plan.path_length,
        "times_s": plan.times,
        "random_qs": plan.random_qs.tolist(),
    }
