"""The batched samplers draw what one draw at a time drew: the same configurations, and the
generator left where it was, so that everything drawn after them (the noise) is unchanged."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from pinocal.exceptions import InvalidInput
from pinocal.model.robot import camera_pose, configuration_from_angles, load_robot
from pinocal.model.sampling import (
    AngleBatch,
    random_configuration,
    random_configurations,
    sampling_limits,
)
from pinocal.simulation.camera import (
    Visibility,
    far_from_singular,
    sample_calibration_configurations,
    sample_reference_configurations,
    sees_plate,
)
from pinocal.simulation.placement import place_plate
from pinocal.simulation.screen import ViewScreen

ROBOTS = ("ur5", "panda", "so101", "space_arm", "kinova")  # kinova: continuous joints


def _one_at_a_time(robot, plate, n, rng, max_tries=2_000_000, accept=None):  # noqa: ANN001, ANN202
    """The sampler as it was: one configuration drawn and tested per try."""
    data, found = robot.model.createData(), []
    visibility = Visibility()
    for _ in range(max_tries):
        q = random_configuration(robot, rng)
        oMc = camera_pose(robot, data, q)
        if (
            sees_plate(oMc, plate, visibility)
            and far_from_singular(robot, data, q, visibility.min_singular_value)
            and (accept is None or accept(oMc))
        ):
            found.append(q)
            if len(found) == n:
                return np.array(found)
    raise InvalidInput("not found")


def _rngs(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    return np.random.default_rng(seed), np.random.default_rng(seed)


@pytest.mark.parametrize("name", ROBOTS)
def test_calibration_configurations_and_the_draws_after_them_are_unchanged(name):
    robot = load_robot(name)
    plate = place_plate(robot, np.random.default_rng(1), samples=2000)
    batched, single = _rngs(7)
    qs = sample_calibration_configurations(robot, plate, 25, batched)
    assert np.array_equal(qs, _one_at_a_time(robot, plate, 25, single))
    assert np.array_equal(batched.normal(size=5), single.normal(size=5))  # the noise after


def test_a_further_test_of_the_camera_pose_is_applied_in_the_same_order():
    robot = load_robot("ur5")
    plate = place_plate(robot, np.random.default_rng(2), samples=2000)

    def accept(oMc: pin.SE3) -> bool:
        return bool(oMc.translation[2] > 0.3)

    batched, single = _rngs(3)
    qs = sample_calibration_configurations(robot, plate, 10, batched, accept=accept)
    assert np.array_equal(qs, _one_at_a_time(robot, plate, 10, single, accept=accept))
    assert batched.bit_generator.state == single.bit_generator.state


def test_too_few_found_is_an_error_after_max_tries_draws():
    robot = load_robot("ur5")
    plate = place_plate(robot, np.random.default_rng(2), samples=2000)
    batched, single = _rngs(4)
    with pytest.raises(InvalidInput, match=r"found only \d+ of 1000 .* in 5000 tries"):
        sample_calibration_configurations(robot, plate, 1000, batched, max_tries=5000)
    single.uniform(*sampling_limits(robot), size=(5000, robot.model.nv))
    assert batched.bit_generator.state == single.bit_generator.state  # all 5000 drawn


@pytest.mark.parametrize("name", ("ur5", "kinova"))
def test_reference_configurations_are_unchanged(name):
    robot = load_robot(name)
    batched, single = _rngs(5)
    qs = sample_reference_configurations(robot, 30, batched)
    data, expected = robot.model.createData(), []
    while len(expected) < 30:
        q = random_configuration(robot, single)
        if far_from_singular(robot, data, q, 0.05):
            expected.append(q)
    assert np.array_equal(qs, np.array(expected))
    assert batched.bit_generator.state == single.bit_generator.state


def test_a_batch_gives_back_the_draws_it_did_not_use():
    robot = load_robot("panda")
    low, high = sampling_limits(robot)
    batched, single = _rngs(6)
    batch = AngleBatch.draw(batched, low, high, 100)
    rows = [single.uniform(low, high) for _ in range(37)]
    assert np.array_equal(batch.angles[:37], np.array(rows))
    batch.keep(batched, 37)
    assert batched.bit_generator.state == single.bit_generator.state


@pytest.mark.parametrize("name", ROBOTS)
def test_the_screen_passes_every_configuration_that_sees_the_plate(name):
    """Conservative: no configuration that sees the plate is screened out, and the screen is
    tight (it lets through few that do not)."""
    robot = load_robot(name)
    rng = np.random.default_rng(8)
    plate = place_plate(robot, rng, samples=2000)
    angles = rng.uniform(*sampling_limits(robot), size=(4000, robot.model.nv))
    qs = configuration_from_angles(robot, angles)
    screen = ViewScreen.of(robot)
    assert screen is not None
    passed = screen.may_see(qs, plate, Visibility())
    data = robot.model.createData()
    sees = np.array([sees_plate(camera_pose(robot, data, q), plate, Visibility()) for q in qs])
    assert sees.any() and not np.any(sees & ~passed)
    assert np.count_nonzero(passed & ~sees) <= 2


def test_no_screen_for_a_camera_posed_in_a_target_on_the_robot():
    robot = load_robot("tiago", "xtion_rgb_optical_frame", target_frame="arm_tool_link")
    assert ViewScreen.of(robot) is None


@pytest.mark.parametrize("name", ("ur5", "kinova"))
def test_many_configurations_are_as_many_single_ones(name):
    robot = load_robot(name)
    batched, single = _rngs(9)
    qs = random_configurations(robot, batched, 300)
    assert np.array_equal(qs, np.array([random_configuration(robot, single) for _ in range(300)]))
    assert random_configurations(robot, batched, 0).shape == (0, robot.model.nq)
