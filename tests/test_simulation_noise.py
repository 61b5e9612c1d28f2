"""The noise of every simulated measurement, drawn at once, is what one draw per measurement drew:
the same measurements, and the generator left where it was."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from pinocal.model.robot import camera_pose, load_robot
from pinocal.simulation.camera import (
    NoiseModel,
    Plate,
    noisy,
    random_configurations,
    simulate_raw,
)
from pinocal.simulation.sensors import simulate_sensor

NOISE = NoiseModel(sigma_position=2e-3, sigma_angle=np.deg2rad(0.3))


def _noisy_one_at_a_time(tMc: pin.SE3, rng: np.random.Generator) -> pin.SE3:
    """The noise as it was drawn: three position numbers, then three angles, per measurement."""
    xyz = tMc.translation + rng.normal(0.0, NOISE.sigma_position, 3)
    rpy = pin.rpy.matrixToRpy(tMc.rotation) + rng.normal(0.0, NOISE.sigma_angle, 3)
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), xyz)


def _same(a: list, b: list) -> bool:
    return all(
        np.array_equal(x.homogeneous, y.homogeneous) for ga, gb in zip(a, b, strict=True)
        for x, y in zip(ga, gb, strict=True)
    )  # fmt: skip


@pytest.fixture(scope="module")
def setting():  # noqa: ANN201
    robot = load_robot("ur5")
    qs = random_configurations(robot, np.random.default_rng(0), 15)
    return robot, qs, pin.SE3(pin.utils.rotate("x", 3.0), np.array([0.5, 0.1, 0.0]))


@pytest.mark.parametrize("repetitions", (1, 4))
def test_camera_measurements_are_unchanged(setting, repetitions):
    robot, qs, oMc = setting
    batched, single = np.random.default_rng(1), np.random.default_rng(1)
    raw = simulate_raw(robot, Plate(oMc), qs, batched, NOISE, repetitions)
    data = robot.model.createData()
    expected = [
        [_noisy_one_at_a_time(camera_pose(robot, data, q).actInv(oMc), single)
         for _ in range(repetitions)]
        for q in qs
    ]  # fmt: skip
    assert _same(raw, expected)
    assert batched.bit_generator.state == single.bit_generator.state
    assert np.array_equal(noisy(oMc, NOISE, batched).homogeneous,
                          _noisy_one_at_a_time(oMc, single).homogeneous)  # fmt: skip


def test_tracker_measurements_are_unchanged(setting):
    robot, qs, oMw = setting
    batched, single = np.random.default_rng(2), np.random.default_rng(2)
    raw = simulate_sensor("tool-in-tracker", robot, qs, oMw, batched, NOISE, 3)
    data = robot.model.createData()
    expected = [
        [_noisy_one_at_a_time(oMw.actInv(camera_pose(robot, data, q)), single) for _ in range(3)]
        for q in qs
    ]
    assert _same(raw, expected)
    assert batched.bit_generator.state == single.bit_generator.state


def test_marker_measurements_are_unchanged(setting):
    robot, qs, oMw = setting
    markers = np.array([[0.05, 0.0, 0.0], [0.0, 0.05, 0.01], [0.0, 0.0, 0.07]])
    batched, single = np.random.default_rng(3), np.random.default_rng(3)
    raw = simulate_sensor("point-in-tracker", robot, qs, oMw, batched, NOISE, 2, markers)
    data = robot.model.createData()
    for q, group in zip(qs, raw, strict=True):
        oMf = camera_pose(robot, data, q)
        exact = [oMw.actInv(oMf.act(p)) for p in markers]
        expected = [
            (i, x + single.normal(0.0, NOISE.sigma_position, 3))
            for _ in range(2)
            for i, x in enumerate(exact)
        ]
        assert [i for i, _ in group] == [i for i, _ in expected]
        assert all(np.array_equal(x, y) for (_, x), (_, y) in zip(group, expected, strict=True))
    assert batched.bit_generator.state == single.bit_generator.state
