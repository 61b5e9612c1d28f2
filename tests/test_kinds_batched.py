"""The batched (vectorised over measurement rows) point kinds equal their per-row loops.

``errors`` / ``linearise`` of pixels (intrinsics estimated and not) and point-in-tracker (several
markers) against ``_errors_loop`` / ``_linearise_loop`` on the UR5 and the Panda, on noisy
simulated data at the nominal model and near it, to 1e-12 absolute; the pixel Jacobians, whose
entries reach ~3e3 [px per m or rad], to 1e-12 or 5 ulp of their largest entry if that is more
(the two compute the camera-frame points with different but equally rounded products, 1 ulp
apart, which the projection's derivatives amplify to ~3 ulp). And the pixels Jacobian of those
arms against central differences (point-in-tracker's is in tests/test_observations.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_jacobian_matches_central_differences

from pinocal.fit.problem import Problem
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.robot import load_robot
from pinocal.simulation.camera import NoiseModel, Plate, sample_calibration_configurations
from pinocal.simulation.pixels import centred, simulate_pixels
from pinocal.simulation.sensors import default_tracker, random_markers
from pinocal.vision.intrinsics import Intrinsics
from pinocal.vision.targets import chessboard
from pinocal.workflows.pipeline import place_plate, random_errors, simulate_dataset

TOL = 1e-12
ULP = np.finfo(float).eps
CAMERA = Intrinsics(
    1280, 960, 900.0, 905.0, 641.0, 479.0, "plumb_bob", (-0.1, 0.05, 1e-3, -5e-4, 0.01)
)
ROBOTS = ("ur5", "panda")
MODELS: dict[str, GenericErrorModel] = {}


def _model(robot: str) -> GenericErrorModel:
    if robot not in MODELS:
        MODELS[robot] = GenericErrorModel(load_robot(robot))
    return MODELS[robot]


def _pixels(robot: str, estimate: bool, n: int = 8) -> Problem:
    """Noisy detections of a 9 x 6 chessboard by a camera on the true arm's flange."""
    model = _model(robot)
    rng = np.random.default_rng(11)
    true = model.apply(random_errors(model, rng, 1e-3, np.deg2rad(0.2)))
    plate = place_plate(model.robot, rng, samples=2000)
    qs = sample_calibration_configurations(true, plate, n, rng)
    board = chessboard((9, 6), 0.025)
    data = simulate_pixels(true, centred(board, plate.oMc), board, CAMERA, qs, rng, 0.5)
    data = data.with_intrinsics(CAMERA.scaled(1.01), estimate)
    return Problem(model, data, "plate", observation="pixels")


def _points(robot: str, n: int = 12) -> Problem:
    """Noisy positions of 4 markers in a fixed tracker."""
    model = _model(robot)
    rng = np.random.default_rng(12)
    p_true = random_errors(model, rng, 1e-3, np.deg2rad(0.2))
    frame = Plate(default_tracker(model.robot, rng))
    data = simulate_dataset(
        model, p_true, frame, n, 1, NoiseModel(), rng, "point-in-tracker", random_markers(4, rng)
    )
    return Problem(model, data.measurements(), "plate", observation="point-in-tracker")


def _assert_batched_equals_loop(problem: Problem, rng: np.random.Generator) -> None:
    kind = problem.kind
    for scale in (0.0, 1e-3):
        x = rng.normal(0, scale, problem.size)
        p, xi = problem.parameters(x), x[len(problem.free) :]
        poses, J = problem.kinematics.poses_and_jacobians(p, problem.measurements.qs)
        want = kind._linearise_loop(list(poses), J, xi, problem._reference)
        have = kind.linearise(poses, J, xi, problem._reference)
        for a, b in zip(have, want, strict=True):
            assert a.shape == b.shape
            np.testing.assert_allclose(a, b, rtol=0, atol=max(TOL, 5 * ULP * np.abs(b).max()))
        nuisance = problem.nuisance(x)
        want_e = kind._errors_loop(list(poses), nuisance)
        np.testing.assert_allclose(want_e, want[0], rtol=0, atol=TOL)
        np.testing.assert_allclose(kind.errors(poses, nuisance), want_e, rtol=0, atol=TOL)
        np.testing.assert_allclose(kind.errors(list(poses), nuisance), want_e, rtol=0, atol=TOL)


@pytest.mark.parametrize("estimate", [False, True])
@pytest.mark.parametrize("robot", ROBOTS)
def test_batched_pixels_equal_the_loop(robot, estimate):
    problem = _pixels(robot, estimate)
    assert problem.kind.n_nuisance == 6 + (9 if estimate else 0)
    _assert_batched_equals_loop(problem, np.random.default_rng(1))


@pytest.mark.parametrize("robot", ROBOTS)
def test_batched_point_in_tracker_equals_the_loop(robot):
    problem = _points(robot)
    assert problem.kind.n_nuisance == 6 + 3 * 4
    _assert_batched_equals_loop(problem, np.random.default_rng(2))


@pytest.mark.parametrize("estimate", [False, True])
@pytest.mark.parametrize("robot", ROBOTS)
def test_pixel_jacobian_matches_central_differences(robot, estimate):
    problem = _pixels(robot, estimate, n=4)
    x = np.random.default_rng(3).normal(0, 1e-3, problem.size)
    assert_jacobian_matches_central_differences(problem, x)
