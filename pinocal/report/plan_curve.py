"""Predicted error against the number of configurations, planned and random (``plan.html``).

Each point is a whole plan (:func:`pinocal.plan.plan.plan_calibration`) of N configurations from
one shared candidate pool, and the random set of the same size that the plan compares itself to;
the predicted error is the RMS measured-frame pose error that the predicted parameter covariance
leaves over the joint range (the aligned view: the gauge is not counted).
"""

from __future__ import annotations

import numpy as np

from pinocal.model.error_models.base import ErrorModel

#: Numbers of configurations of the curve.
CURVE_NS = (10, 15, 20, 30, 40)
#: Candidate pool of the curve (smaller than a plan's default: five plans are made from it).
CURVE_POOL = 1500


def error_curve(
    model: ErrorModel,
    setup,  # noqa: ANN001 - pinocal.plan.candidates.Setup
    rng: np.random.Generator,
    criterion: str = "pose",
    noise=None,  # noqa: ANN001 - pinocal.simulation.camera.NoiseModel
    ns: tuple[int, ...] = CURVE_NS,
    pool: int = CURVE_POOL,
) -> dict:
    """Predicted pose error of planned and random sets of each size in ``ns``.

    Args:
        model: The error model planned for.
        setup: Observation kind, fixed frame, view and floor of the plan.
        rng: Random generator (pool, selection, random sets).
        criterion: The plan's criterion.
        noise: The sensor's noise (the plan's default if None).
        ns: Numbers of configurations; those larger than the pool are left out.
        pool: Size of the shared candidate pool.

    Returns:
        ``{"n": [...], "n_candidates": C, "criterion": ..., "planned": {"position_rms_mm": [...],
        "orientation_rms_mrad": [...]}, "random": {...}}``, one value per N.
    """
    from pinocal.plan.candidates import candidate_pool
    from pinocal.plan.plan import SEED_SHARE, plan_calibration
    from pinocal.plan.self_collision import collision_checker

    robot = model.robot
    checker = collision_checker(robot, setup, rng)
    candidates = candidate_pool(  # drawn as a plan draws its own
        robot, setup, pool, rng, checker, seeds=max(50, pool // SEED_SHARE)
    )
    kept = [n for n in ns if n <= len(candidates.qs)]
    out: dict = {"n": kept, "n_candidates": len(candidates.qs), "criterion": criterion}
    for label in ("planned", "random"):
        out[label] = {"position_rms_mm": [], "orientation_rms_mrad": []}
    extra = {} if noise is None else {"noise": noise}
    for n in kept:
        plan = plan_calibration(
            model, setup, n, rng, criterion, len(candidates.qs), candidates=candidates, **extra
        )
        for label, assessment in (("planned", plan.planned), ("random", plan.random)):
            out[label]["position_rms_mm"].append(1e3 * float(assessment.position_rms))
            out[label]["orientation_rms_mrad"].append(1e3 * float(assessment.orientation_rms))
    return out
