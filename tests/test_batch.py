"""The batched cost against the per-particle reference (Pinocchio), to 1e-12 relative.

Both engines are checked: the numba kernels (what ``Problem.costs`` uses when numba is
importable) and the vectorised numpy code (the fallback).
"""

import dataclasses
import logging
import sys

import numpy as np
import pinocchio as pin
import pytest

from pinocal.exceptions import InvalidInput
from pinocal.fit.batch_cost import BatchCost
from pinocal.fit.identifiability import analyse
from pinocal.fit.problem import Problem
from pinocal.model import batch
from pinocal.model.batch import (
    Chain,
    camera_poses_batch,
    exp6,
    log3,
    log6,
    placements_batch,
)
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.error_models.base import ErrorModel
from pinocal.model.kinematics import Kinematics
from pinocal.model.robot import Robot, load_robot
from pinocal.observations.target_in_camera import FORMULATIONS
from pinocal.simulation.camera import simulate_measurements

RTOL = 1e-12
ENGINES = [
    pytest.param(
        "numba", marks=pytest.mark.skipif(batch.numba_kernels() is None, reason="no numba")
    ),
    "numpy",
]


def _twists(rng):
    """Twists whose rotation angles cover every branch: tiny, small, ordinary, large."""
    xis = rng.normal(size=(60, 6))
    for i, scale in enumerate([1e-12, 1e-9, 5e-6, 1e-4, 1e-2, 1.0]):
        xis[10 * i : 10 * i + 10, 3:] *= scale / np.linalg.norm(xis[10 * i : 10 * i + 10, 3:])
    return xis


def test_exp6_log6_match_pinocchio():
    xis = _twists(np.random.default_rng(0))
    Ms = exp6(xis)
    for xi, M in zip(xis, Ms, strict=True):
        np.testing.assert_allclose(M, pin.exp6(xi).homogeneous, rtol=0, atol=1e-15)
    logs = log6(Ms)
    for M, v in zip(Ms, logs, strict=True):
        np.testing.assert_allclose(v, pin.log6(pin.SE3(M)).vector, rtol=0, atol=5e-15)


def test_log3_near_pi_falls_back_on_pinocchio():
    R = pin.exp3(np.array([np.pi - 1e-8, 0.0, 0.0]))
    w, theta = log3(R[None])
    np.testing.assert_allclose(w[0], pin.log3(R), atol=1e-12)
    assert theta[0] == pytest.approx(np.linalg.norm(pin.log3(R)))


def _sliding_arm() -> Robot:
    """A chain with every joint kind pinocal supports, including unaligned and prismatic axes."""
    model = pin.Model()
    joints = [
        pin.JointModelRZ(),
        pin.JointModelPX(),
        pin.JointModelRevoluteUnaligned(
            np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
        ),
        pin.JointModelRY(),
        pin.JointModelPrismaticUnaligned(np.array([0.6, 0.0, -0.8])),
        pin.JointModelRX(),
        pin.JointModelPY(),
        pin.JointModelPZ(),
    ]
    rng = np.random.default_rng(3)
    parent = 0
    for i, joint in enumerate(joints):
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(0, 0.3, 3))
        parent = model.addJoint(parent, joint, placement, f"j{i}")
    model.addFrame(
        pin.Frame(
            "camera",
            parent,
            0,
            pin.SE3(pin.exp3(np.array([0.1, 0.2, 0.3])), np.ones(3) * 0.1),
            pin.FrameType.OP_FRAME,
        )
    )
    return Robot(model, "camera", "sliding")


def test_camera_poses_match_pinocchio_for_every_joint_kind():
    robot = _sliding_arm()
    model = GenericErrorModel(robot)
    rng = np.random.default_rng(1)
    ps = rng.normal(0, 1e-2, (3, model.size))
    qs = np.array([pin.randomConfiguration(robot.model, -np.ones(8), np.ones(8)) for _ in range(5)])
    joints, camera = placements_batch(model, ps)
    T = camera_poses_batch(Chain.of(robot), joints, camera, qs)
    kinematics = Kinematics(model)
    for p, poses in zip(ps, T, strict=True):
        for want, have in zip(kinematics.poses(p, qs), poses, strict=True):
            np.testing.assert_allclose(have, want.homogeneous[:3], rtol=0, atol=1e-14)


@pytest.mark.parametrize("robot", ["space_arm_dh", "ur5", "panda"])
def test_placements_batch_matches_error_model(scenario, robot):
    model = (
        scenario.error_model if robot == "space_arm_dh" else GenericErrorModel(load_robot(robot))
    )
    ps = np.random.default_rng(2).normal(0, 1e-2, (4, model.size))
    joints, camera = placements_batch(model, ps)
    for p, J, C in zip(ps, joints, camera, strict=True):
        want_joints, want_camera = model.placements(p)
        np.testing.assert_allclose(J, [M.homogeneous for M in want_joints], rtol=0, atol=1e-15)
        np.testing.assert_allclose(C, want_camera.homogeneous, rtol=0, atol=1e-15)


def _swarm(problem, rng, n=23):
    """Particles spread like the paper's PSO swarm: +-10 mm / mrad around x0."""
    return problem.x0() + rng.uniform(-10e-3, 10e-3, (n, problem.size))


@pytest.fixture(scope="module")
def noisy_space(scenario, space_qs):
    rng = np.random.default_rng(4)
    true_robot = scenario.error_model.apply(scenario.p_true)
    return simulate_measurements(true_robot, scenario.plate, space_qs[:20], rng, scenario.noise, 3)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_space_arm_cost_matches_reference(scenario, noisy_space, formulation, engine):
    full = Problem(scenario.error_model, noisy_space, formulation)
    problem = full.with_free(analyse(full).free)
    xs = _swarm(problem, np.random.default_rng(5))
    xs[0] = problem.x0()
    cost = BatchCost(problem, engine)
    assert cost.engine == engine
    np.testing.assert_allclose(cost(xs), problem.costs(xs, batched=False), rtol=RTOL)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("formulation", ["adjacent", "plate"])
@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_generic_cost_matches_reference(scenario, name, formulation, engine):
    model = GenericErrorModel(load_robot(name))
    rng = np.random.default_rng(6)
    qs = np.array([pin.randomConfiguration(model.robot.model) for _ in range(12)])
    true_robot = model.apply(rng.normal(0, 1e-3, model.size))
    data = simulate_measurements(true_robot, scenario.plate, qs, rng, scenario.noise, 1)
    problem = Problem(model, data, formulation)
    xs = _swarm(problem, rng)
    want = problem.costs(xs, batched=False)
    np.testing.assert_allclose(BatchCost(problem, engine)(xs), want, rtol=RTOL)


class _Delegate(ErrorModel):
    """An error model pinocal has no closed form for (the placements go one particle at a time)."""

    def __init__(self, inner: ErrorModel):
        self.inner, self.robot, self.parameters = inner, inner.robot, inner.parameters

    def placements(self, p):
        return self.inner.placements(p)

    def placement_jacobian(self, p):
        return self.inner.placement_jacobian(p)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("formulation", ["all-pairs", "plate"])
@pytest.mark.parametrize("wrap", [False, True])
def test_every_joint_kind_cost_matches_reference(scenario, formulation, wrap, engine):
    """Unaligned and prismatic axes (the kernels' axis folding and slides), any error model."""
    robot = _sliding_arm()
    model = _Delegate(GenericErrorModel(robot)) if wrap else GenericErrorModel(robot)
    rng = np.random.default_rng(8)
    qs = np.array([pin.randomConfiguration(robot.model, -np.ones(8), np.ones(8)) for _ in range(9)])
    data = simulate_measurements(
        model.apply(rng.normal(0, 1e-3, model.size)), scenario.plate, qs, rng, scenario.noise, 1
    )
    problem = Problem(model, data, formulation)
    xs = _swarm(problem, rng, 5)
    want = problem.costs(xs, batched=False)
    np.testing.assert_allclose(BatchCost(problem, engine)(xs), want, rtol=RTOL)


@pytest.mark.skipif(batch.numba_kernels() is None, reason="no numba")
def test_problem_costs_use_numba_when_importable(scenario, noisy_space):
    problem = Problem(scenario.error_model, noisy_space)
    problem.costs(problem.x0()[None])
    assert problem.__dict__["_batch_cost"].engine == "numba"


def test_problem_costs_without_numba_are_pinocchio_row_by_row(scenario, noisy_space, monkeypatch):
    """Without the kernels the batch is not a production path: the reference cost, row by row."""
    monkeypatch.setitem(sys.modules, "pinocal.model.batch_numba", None)  # import raises ImportError
    problem = Problem(scenario.error_model, noisy_space)
    xs = _swarm(problem, np.random.default_rng(4))
    costs = problem.costs(xs)
    assert "_batch_cost" not in problem.__dict__
    np.testing.assert_array_equal(costs, [problem.cost(x) for x in xs])


@pytest.mark.parametrize("engine", ENGINES)
def test_costs_are_deterministic_per_particle(scenario, noisy_space, engine):
    """A particle's H is bit-identical run to run and whatever the other particles are."""
    problem = Problem(scenario.error_model, noisy_space, "all-pairs")
    xs = _swarm(problem, np.random.default_rng(9))
    cost = BatchCost(problem, engine)
    H = cost(xs)
    assert np.array_equal(H, cost(xs))
    if engine == "numba":
        assert np.array_equal(H[3:7], cost(xs[3:7]))


def test_numba_missing_falls_back_on_numpy(scenario, noisy_space, monkeypatch, caplog):
    monkeypatch.setitem(sys.modules, "pinocal.model.batch_numba", None)  # import raises ImportError
    with caplog.at_level(logging.DEBUG, logger="pinocal.model.batch"):
        cost = BatchCost(Problem(scenario.error_model, noisy_space))
    assert cost.engine == "numpy"
    assert "numba not importable" in caplog.text
    with pytest.raises(InvalidInput, match="numba is not importable"):
        BatchCost(Problem(scenario.error_model, noisy_space), "numba")


def test_rejects_unknown_engine(scenario, noisy_space):
    with pytest.raises(InvalidInput, match="engine must be one of"):
        BatchCost(Problem(scenario.error_model, noisy_space), "cuda")


@pytest.mark.skipif(batch.numba_kernels() is None, reason="no numba")
def test_numba_log6_matches_pinocchio():
    """Every branch of the kernels' log: tiny, small, ordinary and large rotation angles."""
    from pinocal.model.batch_numba import log6_squares

    Ms = exp6(_twists(np.random.default_rng(10)))
    vv, ww, near_pi = log6_squares(np.ascontiguousarray(Ms[:, :3]))
    want = np.array([pin.log6(pin.SE3(M)).vector for M in Ms])
    np.testing.assert_allclose(vv, np.sum(want[:, :3] ** 2, axis=1), rtol=1e-13, atol=1e-28)
    np.testing.assert_allclose(ww, np.sum(want[:, 3:] ** 2, axis=1), rtol=1e-13, atol=1e-28)
    assert not near_pi.any()


@pytest.mark.parametrize("engine", ENGINES)
def test_errors_near_pi_match_reference(scenario, noisy_space, engine, monkeypatch):
    """A measurement turned by pi: errors within eps^(1/3) of pi take pin.log3's own branch (the
    numba engine recomputes the particles it flags in numpy). Near pi the log is ill-conditioned
    (d theta ~ eps / sin theta), hence the looser tolerance, for both engines."""
    tMc = noisy_space.tMc.copy()
    tMc[5] = tMc[5] @ pin.SE3(pin.exp3(np.array([np.pi, 0.0, 0.0])), np.zeros(3)).homogeneous
    problem = Problem(scenario.error_model, dataclasses.replace(noisy_space, tMc=tMc))
    xs = problem.x0() + np.random.default_rng(11).uniform(-1e-3, 1e-3, (6, problem.size))
    cost = BatchCost(problem, engine)
    recomputed = []
    numpy_costs = cost._numpy_costs
    monkeypatch.setattr(cost, "_numpy_costs", lambda x: recomputed.append(len(x)) or numpy_costs(x))
    np.testing.assert_allclose(cost(xs), problem.costs(xs, batched=False), rtol=1e-10)
    assert recomputed == ([6] if engine == "numpy" else [4])  # numba: 4 of 6 flagged


def test_batch_errors_match_problem_errors(scenario, noisy_space):
    problem = Problem(scenario.error_model, noisy_space, "plate")
    x = _swarm(problem, np.random.default_rng(7), 1)
    np.testing.assert_allclose(BatchCost(problem).errors(x)[0], problem.errors(x[0]), atol=1e-15)


def test_costs_rejects_bad_shape(scenario, noisy_space):
    problem = Problem(scenario.error_model, noisy_space)
    with pytest.raises(InvalidInput, match=f"xs must have shape \\(P, {problem.size}\\)"):
        problem.costs(np.zeros(problem.size))
