"""Shared fixtures: the space arm scenario and small simulated data sets."""

from __future__ import annotations

import json
import os

# One BLAS thread, as the CLI runs (pinocal.cli._single_threaded_blas), set before numpy loads:
# the tests' matrices are small, and OpenBLAS's spinning threads slow them on a busy machine.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
import pinocchio as pin
import pytest

from pinocal.simulation.camera import sample_calibration_configurations, simulate_measurements
from pinocal.simulation.scenario import paper_scenario


@pytest.fixture(scope="session")
def scenario():
    return paper_scenario()


@pytest.fixture(scope="session")
def space_qs(scenario):
    rng = np.random.default_rng(7)
    return sample_calibration_configurations(scenario.error_model.robot, scenario.plate, 40, rng)


@pytest.fixture(scope="session")
def noise_free(scenario, space_qs):
    """Noise-free measurements of the true space arm at 40 visible configurations."""
    true_robot = scenario.error_model.apply(scenario.p_true)
    rng = np.random.default_rng(8)
    return simulate_measurements(
        true_robot, scenario.plate, space_qs, rng, scenario.noise.scaled(0.0), 1
    )


@pytest.fixture(scope="session")
def demo_folder(tmp_path_factory):
    """The folder of one ``pinocal demo --seed 5 --quiet`` run (a demo costs several seconds:
    test_cli_demo.py reads it, test_bad_inputs.py compares a second run with it)."""
    from pinocal.cli import main

    out = tmp_path_factory.mktemp("demo") / "demo"
    assert main(["demo", "--out", str(out), "--seed", "5", "--quiet"]) == 0
    return out


@pytest.fixture
def check_example_counts(record_property):
    """Check and record that every hypothesis test of a module that ran reached max_examples.

    Returns a function ``check(examples, max_examples, what)`` of two {test name: count} dicts.
    """

    def check(examples: dict, max_examples: dict, what: str) -> None:
        ran = {name: examples[name] for name in max_examples if examples[name]}
        if not ran:
            pytest.skip(f"no {what} test ran in this session")
        for name, count in ran.items():
            record_property(f"examples.{name}", count)
            print(f"{name}: {count} examples (max_examples={max_examples[name]})")
        short = {name: n for name, n in ran.items() if n < max_examples[name]}
        assert not short, f"too few examples ran: {short}; expected {max_examples}"

    return check


def pose_central_differences(kin, p, qs, h: float = 1e-6) -> np.ndarray:
    """Central differences of the LOCAL pose Jacobian of ``kin`` at p over qs, shape (N, 6, n):
    ``log6(T^-1 T(p + h e_i)) - log6(T^-1 T(p - h e_i))`` over 2h, what ``poses_and_jacobians``
    returns analytically."""
    poses = kin.poses(p, qs)
    fd = np.empty((len(poses), 6, len(p)))
    for i in range(len(p)):
        e = np.zeros(len(p))
        e[i] = h
        plus, minus = kin.poses(p + e, qs), kin.poses(p - e, qs)
        for k, T in enumerate(poses):
            fd[k, :, i] = (
                pin.log6(T.actInv(plus[k])).vector - pin.log6(T.actInv(minus[k])).vector
            ) / (2 * h)
    return fd


def assert_jacobian_matches_central_differences(problem, x, h: float = 1e-6, tol: float = 1e-7):
    """The analytic residual Jacobian of ``problem`` at x against central differences.

    The tolerance is relative to the largest entry (or absolute below 1).
    """
    _, J = problem.residuals_and_jacobian(x)
    fd = np.array(
        [
            (problem.residuals(x + h * e) - problem.residuals(x - h * e)) / (2 * h)
            for e in np.eye(problem.size)
        ]
    ).T
    assert np.abs(J - fd).max() < tol * max(1.0, np.abs(fd).max())


#: The pixels kind's test target and camera (tests/test_pixels_cli.py, test_pixels_simulation.py).
PIXEL_TARGET = {"type": "chessboard", "inner_corners": [9, 6], "square": 0.03}
PIXEL_CAMERA = """image_width: 960
image_height: 720
camera_name: cam
camera_matrix: {rows: 3, cols: 3, data: [800.0, 0.0, 480.0, 0.0, 800.0, 360.0, 0.0, 0.0, 1.0]}
distortion_model: plumb_bob
distortion_coefficients: {rows: 1, cols: 5, data: [0.05, -0.1, 0.0, 0.0, 0.0]}
"""


@pytest.fixture
def camera(tmp_path):
    """--target and --intrinsics of a 9 x 6 chessboard and a 960 x 720 camera (files in tmp)."""
    target, intrinsics = tmp_path / "target.json", tmp_path / "cam.yaml"
    target.write_text(json.dumps(PIXEL_TARGET))
    intrinsics.write_text(PIXEL_CAMERA)
    return ["--target", str(target), "--intrinsics", str(intrinsics)]
