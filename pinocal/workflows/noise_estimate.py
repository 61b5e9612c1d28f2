"""The sensor noise estimated from a fit's residual, for data whose noise nobody measured."""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from pinocal.fit.identifiability import (
    analyse,
    consistent_problem,
)
from pinocal.fit.noise import NoiseEstimate, residual_noise
from pinocal.fit.prior import prior_scale
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.robust import (
    RobustOptions,
    robust_calibrate,
)
from pinocal.fit.solvers import LMOptions
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.robot import Robot
from pinocal.observations.measurements import Measurements, PointMeasurements
from pinocal.simulation.camera import (
    NoiseModel,
)
from pinocal.workflows.start import start_parameters

log = logging.getLogger(__name__)


def fit_noise(
    problem: Problem, robust: RobustOptions, noise: NoiseModel, lm: LMOptions, rounds: int = 4
) -> NoiseEstimate:
    """The noise the residual of ``problem``'s fit gives (its robust loss's outliers left out).

    The first fit has the Cauchy loss at the starting noise (gross errors, such as flipped
    rows, lose their influence whatever the noise), its noise from the median row (robust to up
    to half the rows being gross errors); each next fit has the user's robust loss at the
    estimate before it, whose inliers give the next estimate, until it moves by less than 5 %.
    """
    estimate = NoiseEstimate(noise, "estimated")
    options = RobustOptions("cauchy", robust.threshold)  # gross errors lose all influence
    for k in range(rounds):
        weighted = renoised(problem, estimate.noise)
        fitted = robust_calibrate(weighted, estimate.noise, options, "lm", lm=lm)
        rows = None  # the first estimate from the median row: the noise may be far off
        if k and options.loss != "off":
            rows = np.flatnonzero(fitted.units <= options.threshold)
        new = residual_noise(fitted.problem, fitted.result.x, rows, robust=rows is None)
        close = np.allclose(
            [new.noise.sigma_position, new.noise.sigma_angle],
            [estimate.noise.sigma_position, estimate.noise.sigma_angle],
            rtol=0.05,
        )
        estimate = new
        if k and close:
            break
        options = robust
    log.info("noise estimated from the residual: %s", estimate.words(problem.kind.length_unit))
    return estimate


def renoised(problem: Problem, noise: NoiseModel) -> Problem:
    """``problem`` weighted for ``noise``: its k_w, and its prior's row scale."""
    prior = problem.prior
    if prior is not None:
        scale = prior_scale(noise.sigma_position, problem.measurements.repetitions)
        prior = dataclasses.replace(prior, scale=scale)
    k_w = default_kw(noise) if noise.sigma_angle > 0 else problem.k_w
    return problem._with(k_w=k_w, prior=prior)  # noqa: SLF001


def estimate_noise(
    robot: Robot,
    measurements: Measurements | PointMeasurements,
    observation: str,
    formulation: str,
    robust: RobustOptions,
    noise: NoiseModel,
) -> NoiseEstimate:
    """The sensor noise that explains the residual of the generic model's fit of the data
    (:func:`fit_noise`), for data whose noise nobody measured."""
    model = GenericErrorModel(robot)
    p0 = start_parameters(model, measurements, observation, "hand-eye")
    full = Problem(model, measurements, formulation, None, default_kw(noise), p0, observation)
    free = analyse(consistent_problem(full)).free
    return fit_noise(full.with_free(free), robust, noise, LMOptions())
