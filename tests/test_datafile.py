"""The measurement file: round trip, averaging, and clear errors."""

import numpy as np
import pinocchio as pin
import pytest

from pinocal.exceptions import InvalidInput
from pinocal.model.robot import load_robot
from pinocal.observations.datafile import format_measurements, parse_measurements


@pytest.fixture(scope="module")
def robot():
    return load_robot("space_arm")


def _text(robot, reps=2, seed=0):
    rng = np.random.default_rng(seed)
    qs = rng.uniform(-1, 1, (3, 6))
    raw = [[pin.SE3.Random() for _ in range(reps)] for _ in qs]
    return format_measurements(qs, raw, robot.joint_names), qs, raw


def test_round_trip_and_average(robot):
    text, qs, raw = _text(robot, reps=1)
    data = parse_measurements(text, robot)
    np.testing.assert_array_equal(data.qs, qs)
    for k in range(3):
        assert data.pose(k).isApprox(raw[k][0], 1e-12)
    text2, _, _ = _text(robot, reps=4)
    assert list(parse_measurements(text2, robot).repetitions) == [4, 4, 4]


def test_column_order_is_free(robot):
    text, qs, _ = _text(robot, reps=1)
    rows = [line.split(",") for line in text.strip().splitlines()]
    shuffled = "\n".join(",".join([r[0], *reversed(r[1:])]) for r in rows)
    np.testing.assert_array_equal(parse_measurements(shuffled, robot).qs, qs)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace("joint3,", "", 1), "line 1: missing column\\(s\\) joint3"),
        (
            lambda t: t.replace("joint3,", "jiont3,", 1),
            "missing column\\(s\\) joint3 \\(did you mean 'jiont3' for 'joint3'\\?\\)",
        ),
        (lambda t: t.replace("joint3", "joint2", 1), "duplicate column 'joint2'"),
        (lambda t: t.replace("\n0,", "\n0,abc", 1), "line 2, column 'joint1': 'abc.*not a number"),
        (lambda t: t.replace("\n0,", "\n0,nan", 1), "line 2, column 'joint1'"),
        (lambda t: t.splitlines()[0] + "\n", "header only"),
        (lambda t: "", "empty file"),
    ],
)
def test_bad_files_name_what_is_wrong(robot, edit, message):
    text, _, _ = _text(robot, reps=1)
    with pytest.raises(InvalidInput, match=message):
        parse_measurements(edit(text), robot, "m.csv")


def test_joint_outside_limits(robot):
    text, _, _ = _text(robot, reps=1)
    lines = text.splitlines()
    cells = lines[1].split(",")
    cells[2] = "3.5"  # joint2 limit is 120 deg
    lines[1] = ",".join(cells)
    with pytest.raises(InvalidInput, match="line 2, column 'joint2': 3.5 is outside"):
        parse_measurements("\n".join(lines), robot, "m.csv")
