"""The compiled (numba) engines equal Pinocchio and the numpy paths they replace, to 1e-12.

- :class:`pinocal.model.kinematics.Kinematics`: the ``numba`` engine's poses and LOCAL Jacobians
  against the ``pinocchio`` engine (Pinocchio's own FK and kinematic regressor), on revolute,
  continuous and prismatic chains, for the generic, level and D-H error models;
- the pose kinds' compiled errors and Jacobians (:func:`pinocal.model.lie.absolute_pose`,
  :func:`~pinocal.model.lie.relative_pose`) against their numpy paths, and a rotation near pi
  handed back to the numpy path (Pinocchio's own log3 branch).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.fit.problem import Problem
from pinocal.model import lie
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.error_models.levels import level_model
from pinocal.model.kinematics import Kinematics
from pinocal.model.robot import load_robot
from pinocal.observations.measurements import Measurements

TOL = 1e-12
LIFT_ARM = Path(__file__).parents[1] / "robots" / "lift_arm" / "lift_arm.urdf"


def _configurations(model: pin.Model, n: int, rng: np.random.Generator) -> np.ndarray:
    return np.array([pin.randomConfiguration(model) for _ in range(n)]) if n else np.zeros((0,))


@pytest.mark.parametrize(
    ("robot", "level"),
    [
        ("ur5", "generic"),
        ("panda", "generic"),
        ("ur5", "dh"),
        ("ur5", "offsets"),
        ("kinova", "generic"),
        ("lift_arm", "generic"),
        ("space_arm", "paper"),
    ],  # fmt: skip
)
def test_numba_kinematics_equal_pinocchio(scenario, robot, level):
    """Poses, Jacobians (all columns and a subset) and poses alone, engine against engine."""
    if robot == "space_arm":
        model = scenario.error_model
    else:
        loaded = load_robot(LIFT_ARM if robot == "lift_arm" else robot)
        model = GenericErrorModel(loaded) if level == "generic" else level_model(loaded, level)
    pin.seed(4)
    rng = np.random.default_rng(4)
    qs = _configurations(model.robot.model, 30, rng)
    p = rng.normal(0, 1e-2, model.size)
    fast, ref = Kinematics(model, "numba"), Kinematics(model, "pinocchio")
    for columns in (None, list(range(1, model.size, 3))):
        poses, J = fast.poses_and_jacobians(p, qs, columns)
        want_poses, want_J = ref.poses_and_jacobians(p, qs, columns)
        np.testing.assert_allclose(poses.homogeneous, want_poses.homogeneous, rtol=0, atol=TOL)
        np.testing.assert_allclose(J, want_J, rtol=0, atol=TOL)
    np.testing.assert_allclose(
        fast.poses(p, qs).homogeneous, ref.poses(p, qs).homogeneous, rtol=0, atol=TOL
    )
    np.testing.assert_allclose(  # new configurations after the first: the motions are redone
        fast.poses(p, qs[::-1]).homogeneous, ref.poses(p, qs[::-1]).homogeneous, rtol=0, atol=TOL
    )
    changed = qs.copy()
    fast.poses(p, changed)
    changed[0] = changed[1]  # the same array, changed in place: not the kept motions
    np.testing.assert_allclose(
        fast.poses(p, changed).homogeneous, ref.poses(p, changed).homogeneous, rtol=0, atol=TOL
    )


def test_engine_names():
    with pytest.raises(InvalidName, match="engine"):
        Kinematics(GenericErrorModel(load_robot("ur5")), "fortran")
    with pytest.raises(InvalidName, match="engine"):
        Problem(
            GenericErrorModel(load_robot("ur5")),
            _tracker_problem("tool-in-tracker", "plate", False)[0].measurements,
            "plate",
            observation="tool-in-tracker",
            engine="gpu",
        )


def _tracker_problem(observation: str, formulation: str, flip: bool) -> tuple[Problem, np.ndarray]:
    model = GenericErrorModel(load_robot("ur5"))
    pin.seed(5)
    rng = np.random.default_rng(5)
    qs = _configurations(model.robot.model, 12, rng)
    poses = Kinematics(model).poses(model.zeros(), qs)
    frame = pin.exp6(rng.normal(0, 0.5, 6))
    if observation == "target-in-camera":
        tMc = np.array([T.actInv(frame).homogeneous for T in poses])
    else:
        tMc = np.array([frame.actInv(T).homogeneous for T in poses])
    scale = 0.0 if flip else 0.05  # noise, then the unknowns' distance from the start
    tMc = tMc @ np.array([pin.exp6(rng.normal(0, scale, 6)).homogeneous for _ in qs])
    if flip:  # one pose turned by pi - 1e-7 about z: near pi, Pinocchio's own branch
        tMc[3] = tMc[3] @ pin.exp6(np.array([0, 0, 0, 0, 0, np.pi - 1e-7])).homogeneous
    measurements = Measurements(qs, tMc, np.ones(len(qs), dtype=int))
    problem = Problem(model, measurements, formulation, observation=observation, engine="numba")
    return problem, rng.normal(0, 1e-6 if flip else 1e-3, problem.size)


CASES = [
    ("target-in-camera", "plate"),
    ("target-in-camera", "adjacent"),
    ("target-in-camera", "all-pairs"),
    ("tool-in-tracker", "plate"),
]


@pytest.mark.parametrize("flip", [False, True])
@pytest.mark.parametrize(("observation", "formulation"), CASES)
def test_compiled_pose_kinds_equal_numpy(monkeypatch, observation, formulation, flip):
    problem, x = _tracker_problem(observation, formulation, flip)
    compiled_r, compiled_J = problem.residuals_and_jacobian(x)
    compiled_cost = problem.cost(x)
    monkeypatch.setattr(lie, "compiled", lambda: None)  # as without numba: the numpy path
    numpy_r, numpy_J = problem.residuals_and_jacobian(x)
    np.testing.assert_allclose(compiled_r, numpy_r, rtol=0, atol=TOL)
    np.testing.assert_allclose(compiled_J, numpy_J, rtol=0, atol=TOL)
    assert compiled_cost == pytest.approx(problem.cost(x), rel=TOL)
    if flip:  # the flipped row really is there, and near pi
        assert np.max(np.abs(numpy_r)) > 1.0


def test_near_pi_is_handed_back():
    """The kernels flag a rotation near pi instead of answering (the caller uses numpy)."""
    T = np.eye(4)[None].repeat(2, axis=0)
    M = T.copy()
    M[1] = pin.exp6(np.array([0, 0, 0, 0, np.pi - 1e-9, 0])).homogeneous
    assert lie.absolute_pose(T, np.eye(4), lie.inverse(M), True) is None
    found = lie.absolute_pose(T[:1], np.eye(4), lie.inverse(M[:1]), True)
    assert found is not None and np.array_equal(found[0], np.zeros((1, 6)))


def test_kinematics_engine_numba_refuses_without_numba(monkeypatch):
    from pinocal.model import batch

    monkeypatch.setattr(batch, "numba_kernels", lambda: None)
    model = GenericErrorModel(load_robot("ur5"))
    with pytest.raises(InvalidInput, match="numba kinematics engine does not apply"):
        Kinematics(model, "numba")
    from pinocal.model.engine import COMPILED_FROM

    qs = _configurations(model.robot.model, 4, np.random.default_rng(0))
    auto = Kinematics(model)
    many = np.repeat(qs, COMPILED_FROM // 4, axis=0)  # auto would take numba
    auto.poses(model.zeros(), many)
    assert auto._compiled is False  # not importable: Pinocchio


def test_auto_engine_compiles_only_large_problems():
    """auto: Pinocchio + numpy below COMPILED_FROM configurations (numba's start-up would cost
    more than it saves), numba from there on; the same poses either way."""
    from pinocal.model.engine import COMPILED_FROM
    from pinocal.model.kinematics import CompiledChain

    model = GenericErrorModel(load_robot("ur5"))
    pin.seed(6)
    qs = _configurations(model.robot.model, COMPILED_FROM, np.random.default_rng(6))
    auto = Kinematics(model)
    small = auto.poses(model.zeros(), qs[:10])
    assert auto._compiled is None  # not even built
    large = auto.poses(model.zeros(), qs)
    assert isinstance(auto._compiled, CompiledChain)
    np.testing.assert_allclose(small.homogeneous, large.homogeneous[:10], rtol=0, atol=TOL)


def _point_problem(engine: str) -> tuple[Problem, np.ndarray]:
    """UR5 with three markers seen by a tracker, every marker at every configuration."""
    from pinocal.observations.measurements import PointMeasurements

    model = GenericErrorModel(load_robot("ur5"))
    pin.seed(7)
    rng = np.random.default_rng(7)
    qs = _configurations(model.robot.model, 15, rng)
    markers = rng.normal(0, 0.08, (3, 3))
    tracker = pin.exp6(rng.normal(0, 0.5, 6))
    poses = Kinematics(model).poses(model.zeros(), qs)
    config, point = np.repeat(np.arange(len(qs)), 3), np.tile(np.arange(3), len(qs))
    pairs = zip(config, point, strict=True)
    xyz = np.array([tracker.actInv(poses[k].act(markers[i])) for k, i in pairs])
    xyz += rng.normal(0, 1e-3, xyz.shape)
    ones = np.ones(len(xyz), dtype=int)
    data = PointMeasurements(qs, config, point, xyz, ones, point_ids=(0, 1, 2))
    problem = Problem(model, data, "plate", observation="point-in-tracker", engine=engine)
    return problem, rng.normal(0, 1e-3, problem.size)


def test_compiled_point_kind_equals_numpy():
    """The point kind's kernel against its numpy path (and the numba kinematics against
    Pinocchio's), the whole residual and Jacobian of a problem."""
    fast, x = _point_problem("numba")
    slow, _ = _point_problem("pinocchio")
    r_fast, J_fast = fast.residuals_and_jacobian(x)
    r_slow, J_slow = slow.residuals_and_jacobian(x)
    np.testing.assert_allclose(r_fast, r_slow, rtol=0, atol=TOL)
    np.testing.assert_allclose(J_fast, J_slow, rtol=0, atol=TOL)
    assert fast.cost(x) == pytest.approx(slow.cost(x), rel=TOL)
    assert fast.kind.subset([0, 2]).engine == "numba"  # a subset keeps its engine


def test_compiled_placement_jacobians_equal_the_error_models():
    """The compiled Jexp6 blocks (generic model and its levels) against ``pin.Jexp6`` through
    the error models' own placement_jacobian, down to zero and tiny twists (Taylor branch)."""
    from pinocal.model.batch import compiled_placement_jacobian

    robot = load_robot("ur5")
    rng = np.random.default_rng(8)
    for model in (GenericErrorModel(robot), level_model(robot, "dh")):
        compiled = compiled_placement_jacobian(model)
        assert compiled is not None
        for scale in (0.0, 1e-9, 1e-5, 1e-2, 1.0):
            p = rng.normal(0, scale, model.size)
            np.testing.assert_allclose(compiled(p), model.placement_jacobian(p), rtol=0, atol=TOL)
