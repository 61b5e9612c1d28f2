"""O(N) uncertainty from the block-sparse noise Jacobian; size limits; the exit-code contract."""

import tracemalloc

import numpy as np
import pinocchio as pin
import pytest

from pinocal.cli import main
from pinocal.exceptions import InvalidInput
from pinocal.fit.identifiability import analyse, consistent_problem
from pinocal.fit.problem import MAX_ALL_PAIRS, Problem
from pinocal.fit.solvers import calibrate
from pinocal.fit.uncertainty import covariance, covariance_dense, cramer_rao
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.robot import load_robot
from pinocal.observations.measurements import Measurements
from pinocal.simulation.camera import NoiseModel, random_configuration
from pinocal.simulation.sensors import random_markers, simulate_sensor

NOISE = NoiseModel()


@pytest.fixture(scope="module")
def ur5():
    return GenericErrorModel(load_robot("ur5"))


def _fitted(model, observation, formulation, n, seed):
    """A fitted problem on noisy simulated data of ``observation``."""
    rng = np.random.default_rng(seed)
    robot = model.robot
    p_true = rng.normal(0, 1e-3, model.size)
    qs = np.array([random_configuration(robot, rng) for _ in range(n)])
    tracker = pin.SE3(pin.utils.rotate("z", 0.3), np.array([1.5, 0.2, 0.4]))
    markers = random_markers(3, rng) if observation == "point-in-tracker" else None
    if observation == "target-in-camera":
        exact = consistent_problem(
            Problem(model, _placeholder(qs, robot), formulation)
        ).measurements
        noise = rng.normal(0, 1e-3, (n, 6))
        poses = map(pin.SE3, exact.tMc)
        tMc = np.array([(T * pin.exp6(v)).homogeneous for T, v in zip(poses, noise, strict=True)])
        data = Measurements(qs, tMc, exact.repetitions, robot.joint_names)
    else:
        raw = simulate_sensor(observation, model.apply(p_true), qs, tracker, rng, NOISE, 2, markers)
        data = _read(observation, qs, raw, robot)
    problem = Problem(model, data, formulation, None, None, None, observation)
    problem = problem.with_free(analyse(consistent_problem(problem)).free)
    return problem, calibrate(problem).x


def _placeholder(qs, robot):
    """Measurements at qs whose poses the zero-residual problem replaces."""
    n = len(qs)
    tMc = np.tile(pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.5])).homogeneous, (n, 1, 1))
    return Measurements(qs, tMc, np.ones(n, dtype=int), robot.joint_names)


def _read(observation, qs, raw, robot):
    from pinocal.observations.datafile import format_measurements, format_points, parse_measurements

    text = (
        format_points(qs, raw, robot)
        if observation == "point-in-tracker"
        else format_measurements(qs, raw, robot)
    )
    return parse_measurements(text, robot, observation=observation)


@pytest.mark.parametrize(
    ("observation", "formulation"),
    [
        ("target-in-camera", "plate"),
        ("target-in-camera", "adjacent"),
        ("target-in-camera", "all-pairs"),
        ("tool-in-tracker", "plate"),
        ("point-in-tracker", "plate"),
    ],
)
def test_block_sparse_covariance_equals_the_dense_sandwich(ur5, observation, formulation):
    problem, x = _fitted(ur5, observation, formulation, 12 if formulation == "all-pairs" else 25, 3)
    rng = np.random.default_rng(4)
    for weights in (None, rng.uniform(0.1, 1.0, len(problem.kind.row_configurations()))):
        weighted = problem.with_row_weights(weights)
        sparse, dense = covariance(weighted, x, NOISE), covariance_dense(weighted, x, NOISE)
        scale = np.abs(dense.covariance).max()
        np.testing.assert_allclose(sparse.covariance, dense.covariance, atol=1e-10 * scale)
        assert sparse.residual_scale == pytest.approx(dense.residual_scale, rel=1e-9)


def test_block_cramer_rao_equals_the_dense_bound(ur5):
    from pinocal.fit.uncertainty import noise_covariance, noise_jacobian

    problem, x = _fitted(ur5, "tool-in-tracker", "plate", 25, 5)
    e_problem = Problem(
        ur5, problem.measurements, "plate", problem.free, 1.0, None, problem.observation
    )
    _, J = e_problem.residuals_and_jacobian(x)
    D = noise_jacobian(e_problem, x)
    S = D @ noise_covariance(e_problem, NOISE) @ D.T
    want = np.linalg.inv(J.T @ np.linalg.solve(S, J))
    np.testing.assert_allclose(cramer_rao(problem, x, NOISE), want, rtol=1e-8, atol=1e-16)


def test_covariance_of_2000_configurations_stays_small(ur5):
    small, _ = _fitted(ur5, "target-in-camera", "plate", 25, 6)
    rng = np.random.default_rng(6)
    qs = np.array([random_configuration(ur5.robot, rng) for _ in range(2000)])
    exact = consistent_problem(Problem(ur5, _placeholder(qs, ur5.robot), "plate")).measurements
    problem = Problem(ur5, exact, "plate", small.free)
    x = problem.x0()
    tracemalloc.start()
    covariance(problem, x, NOISE)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 100e6  # the dense sandwich needed 4 matrices of 12,000^2 doubles (4.6 GB)


def test_all_pairs_refuses_too_many_configurations(ur5):
    qs = np.zeros((MAX_ALL_PAIRS + 1, ur5.robot.model.nq))
    data = _placeholder(qs, ur5.robot)
    with pytest.raises(InvalidInput, match="all-pairs.*at most 400.*plate or adjacent"):
        Problem(ur5, data, "all-pairs")
    Problem(ur5, data, "adjacent")  # O(N): accepted


@pytest.fixture(scope="module")
def small_data(tmp_path_factory):
    path = tmp_path_factory.mktemp("scale") / "data.csv"
    args = ["simulate", "--robot", "ur5", "--observation", "tool-in-tracker", "--n-poses", "15"]
    assert main([*args, "--seed", "3", "--out", str(path)]) == 0
    return path


@pytest.mark.parametrize(
    ("error", "code", "text"),
    [
        (MemoryError, 2, "out of memory"),
        (np.linalg.LinAlgError("Singular matrix"), 1, "the fit failed"),
        (KeyboardInterrupt, 130, "interrupted"),
        (OSError(28, "No space left on device"), 2, "No space left"),
    ],
)
def test_exit_codes_without_traceback(tmp_path, small_data, monkeypatch, capsys, error, code, text):
    import pinocal.workflows.pipeline as pipeline

    def fail(*args, **kwargs):
        raise error

    monkeypatch.setattr(pipeline, "run_calibration", fail)
    out = tmp_path / "out"
    args = ["calibrate", "--robot", "ur5", "--observation", "tool-in-tracker"]
    args += ["--data", str(small_data), "--out", str(out), "-q"]
    assert main(args) == code
    err = capsys.readouterr().err
    assert text in err and "Traceback" not in err
    assert not out.exists()
