"""The stacked (vectorised over configurations) pose kinds equal their per-configuration loops.

:mod:`pinocal.model.lie` against ``pin.log6`` / ``pin.Jlog6`` (the Taylor branches included), and
``errors`` / ``linearise`` of target-in-camera (every formulation) and tool-in-tracker against
``_errors_loop`` / ``_linearise_loop`` on the UR5, the Panda and the space arm, to 1e-12.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from pinocal.fit.problem import Problem
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.kinematics import Kinematics, PoseStack
from pinocal.model.lie import act_inv, action_inverse, log6_jlog6
from pinocal.model.robot import load_robot
from pinocal.observations.measurements import Measurements

TOL = 1e-12
CASES = [
    ("target-in-camera", "plate"),
    ("target-in-camera", "adjacent"),
    ("target-in-camera", "all-pairs"),
    ("tool-in-tracker", "plate"),
]


def _transforms(rng: np.random.Generator) -> list[pin.SE3]:
    """Random transforms, and near-identity ones down to exactly the identity (Taylor branches)."""
    near = [
        pin.exp6(rng.normal(0, s, 6)) for s in (1e-2, 1e-4, 1e-6, 1e-9, 1e-13) for _ in range(8)
    ]
    return [pin.SE3.Random() for _ in range(60)] + near + [pin.SE3.Identity()]


def test_log6_jlog6_and_actions_match_pinocchio():
    pin.seed(1)
    Ms = _transforms(np.random.default_rng(1))
    R, p = np.array([M.rotation for M in Ms]), np.array([M.translation for M in Ms])
    e, J = log6_jlog6(R, p)
    for k, M in enumerate(Ms):
        np.testing.assert_allclose(e[k], pin.log6(M).vector, rtol=0, atol=TOL)
        np.testing.assert_allclose(J[k], pin.Jlog6(M), rtol=0, atol=TOL)
    np.testing.assert_allclose(
        action_inverse(R, p), [M.toActionMatrixInverse() for M in Ms], rtol=0, atol=1e-15
    )
    Rab, pab = act_inv(R[:-1], p[:-1], R[1:], p[1:])
    for k in range(len(Ms) - 1):
        want = Ms[k].actInv(Ms[k + 1])
        np.testing.assert_allclose(Rab[k], want.rotation, rtol=0, atol=1e-15)
        np.testing.assert_allclose(pab[k], want.translation, rtol=0, atol=1e-15)


def test_pose_stack_is_a_sequence_of_copies():
    Ms = [pin.SE3.Random() for _ in range(3)]
    stack = PoseStack.of(Ms)
    assert len(stack) == 3 and PoseStack.of(stack) is stack
    assert np.array_equal(stack[-1].homogeneous, Ms[-1].homogeneous)
    assert len(stack[1:]) == 2 and [T.homogeneous.tolist() for T in stack] == [
        M.homogeneous.tolist() for M in Ms
    ]
    stack[0].translation[:] = 9.0  # a copy: the stack is unchanged
    assert np.array_equal(stack.homogeneous[0], Ms[0].homogeneous)


def _problem(scenario, robot: str, observation: str, formulation: str, consistent: bool):  # noqa: ANN001
    """A problem whose measurements are the model's own (consistent: residuals ~0, Taylor
    branches) or random poses near them (residuals of ~0.1)."""
    model = scenario.error_model if robot == "space_arm" else GenericErrorModel(load_robot(robot))
    rng = np.random.default_rng(2)
    lo, hi = model.robot.model.lowerPositionLimit, model.robot.model.upperPositionLimit
    qs = rng.uniform(np.maximum(lo, -3), np.minimum(hi, 3), (12, model.robot.model.nq))
    poses = Kinematics(model).poses(model.zeros(), qs)
    frame = pin.SE3(pin.exp6(rng.normal(0, 0.5, 6)))
    if observation == "target-in-camera":
        tMc = np.array([T.actInv(frame).homogeneous for T in poses])
    else:
        tMc = np.array([frame.actInv(T).homogeneous for T in poses])
    if not consistent:
        tMc = tMc @ np.array([pin.exp6(rng.normal(0, 0.1, 6)).homogeneous for _ in qs])
    measurements = Measurements(qs, tMc, np.ones(len(qs), dtype=int))
    return Problem(model, measurements, formulation, observation=observation), rng


@pytest.mark.parametrize("consistent", [True, False])
@pytest.mark.parametrize(("observation", "formulation"), CASES)
@pytest.mark.parametrize("robot", ["ur5", "panda", "space_arm"])
def test_stacked_kinds_equal_the_loop(scenario, robot, observation, formulation, consistent):
    problem, rng = _problem(scenario, robot, observation, formulation, consistent)
    kind = problem.kind
    for scale in (0.0, 1e-3):
        x = rng.normal(0, scale, problem.size)
        p, xi = problem.parameters(x), x[len(problem.free) :]
        poses, J = problem.kinematics.poses_and_jacobians(p, problem.measurements.qs)
        want = kind._linearise_loop(list(poses), J, xi, problem._reference)
        have = kind.linearise(poses, J, xi, problem._reference)
        for a, b in zip(have, want, strict=True):
            assert a.shape == b.shape
            np.testing.assert_allclose(a, b, rtol=0, atol=TOL)
        nuisance = problem.nuisance(x)
        want_e = kind._errors_loop(list(poses), nuisance)
        np.testing.assert_allclose(kind.errors(poses, nuisance), want_e, rtol=0, atol=TOL)
        np.testing.assert_allclose(kind.errors(list(poses), nuisance), want_e, rtol=0, atol=TOL)


@pytest.mark.parametrize("robot", ["ur5", "panda", "space_arm"])
def test_kinematics_poses_equal_pinocchio_in_every_path(scenario, robot):
    """The pose read off the regressor (with Jacobians) and the poses alone, of many
    configurations and of a few, equal Pinocchio's frame placement."""
    model = scenario.error_model if robot == "space_arm" else GenericErrorModel(load_robot(robot))
    rng = np.random.default_rng(3)
    m = model.robot.model
    lo, hi = np.maximum(m.lowerPositionLimit, -3), np.minimum(m.upperPositionLimit, 3)
    qs = rng.uniform(lo, hi, (130, m.nq))
    p = rng.normal(0, 1e-2, model.size)
    pinned = model.apply(p).model
    data = pinned.createData()
    want = []
    for q in qs:
        pin.forwardKinematics(pinned, data, q)
        want.append(pin.updateFramePlacement(pinned, data, model.robot.camera_frame_id).homogeneous)
    kin = Kinematics(model)
    with_jacobians, _ = kin.poses_and_jacobians(p, qs)
    for have in (with_jacobians, kin.poses(p, qs), kin.poses(p, qs[:3])):
        np.testing.assert_allclose(have.homogeneous, want[: len(have)], rtol=0, atol=1e-13)


@pytest.mark.parametrize("consistent", [True, False])
@pytest.mark.parametrize("formulation", ["plate", "adjacent", "all-pairs"])
def test_stacked_noise_blocks_equal_the_loop(scenario, formulation, consistent):
    problem, rng = _problem(scenario, "ur5", "target-in-camera", formulation, consistent)
    x = rng.normal(0, 1e-3, problem.size)
    poses = problem.kinematics.poses(problem.parameters(x), problem.measurements.qs)
    have = problem.kind.noise_blocks(poses, problem.nuisance(x))
    want = problem.kind.noise_blocks_loop(list(poses), problem.nuisance(x))
    np.testing.assert_allclose(have.blocks, want.blocks, rtol=0, atol=TOL)
    assert np.array_equal(have.columns, want.columns) and have.n_groups == want.n_groups


def test_local_noise_maps_equal_pinocchio_at_and_near_gimbal_lock():
    from pinocal.observations.base import local_noise_map, local_noise_maps

    pin.seed(4)
    rng = np.random.default_rng(4)
    pitches = [np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-4, np.pi / 2 - 2e-3, -np.pi / 2 + 1e-9]
    near = [pin.SE3(pin.rpy.rpyToMatrix(*rng.normal(size=1), p, *rng.normal(size=1)), np.ones(3))
            for p in pitches]
    Ts = [pin.SE3.Random() for _ in range(40)] + near + [pin.SE3.Identity()]
    have = local_noise_maps(np.array([T.homogeneous for T in Ts]))
    np.testing.assert_allclose(have, [local_noise_map(T) for T in Ts], rtol=0, atol=TOL)


def test_largest_step_equals_the_loop_over_splits():
    """The cumulative-sum scan of :func:`pinocal.fit.relabelling.mid_run_change` finds the split
    and the significance the loop over every split finds (with a step, and without)."""
    from pinocal.fit.relabelling import _largest_step

    rng = np.random.default_rng(5)
    for step in (0.0, 3e-3):
        t = 0.2 + rng.normal(0, 1e-3, (200, 3))
        t[130:] += step
        best, split = 0.0, 0
        for s in range(3, len(t) - 2):
            a, b = t[:s], t[s:]
            scatter = np.sqrt((a.var(axis=0).sum() * len(a) + b.var(axis=0).sum() * len(b)) / 200)
            z = np.linalg.norm(a.mean(axis=0) - b.mean(axis=0)) / (
                scatter * np.sqrt(1 / len(a) + 1 / len(b)) + 1e-12
            )
            if z > best:
                best, split = z, s
        have = _largest_step(t)
        assert have[1] == split and have[0] == pytest.approx(best, rel=1e-10)
    assert split == 130


def test_a_reweighted_problem_shares_its_kind_and_equals_a_rebuilt_one(scenario):
    problem, rng = _problem(scenario, "ur5", "target-in-camera", "plate", False)
    weights = rng.uniform(0.2, 1.0, len(problem.measurements))
    fast = problem.with_free(problem.free[3:]).with_row_weights(weights)
    assert fast.kind is problem.kind and fast.kinematics is problem.kinematics
    slow = Problem(
        problem.error_model, problem.measurements, "plate", problem.free[3:], problem.k_w,
        problem.p0, problem.observation, weights,
    )
    x = rng.normal(0, 1e-3, fast.size)
    for a, b in zip(fast.residuals_and_jacobian(x), slow.residuals_and_jacobian(x), strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(Exception, match="row weights"):
        problem.with_row_weights(weights[:-1])
