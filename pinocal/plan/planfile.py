"""The plan file: CSV with ``pose`` and one column per joint, in the measurement-file format.

It is the measurement file of :mod:`pinocal.observations.datafile` without the measurement
columns: a user drives the robot to each row, in order, and adds the measured columns (plate pose,
or marker positions) to the same file. :func:`read_plan` reads the configurations of a plan or of
any measurement file (other columns are ignored; rows sharing a ``pose`` id are one
configuration).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from pinocal.exceptions import InvalidInput
from pinocal.io import csv_table, read_text_file, write_text_atomic
from pinocal.joint_table import row_numbers
from pinocal.model.robot import (
    Robot,
    angles_from_configuration,
    check_limits,
    configuration_from_angles,
)


def format_plan(robot: Robot, qs: np.ndarray) -> str:
    """CSV text of configurations qs (N, nq): ``pose`` 0..N-1 then the joint values [rad or m]."""
    values = angles_from_configuration(robot, np.asarray(qs, dtype=float))
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["pose", *robot.joint_names])
    for k, row in enumerate(values):
        writer.writerow([k, *(repr(float(v)) for v in row)])
    return buffer.getvalue()


def write_plan(path: str | Path, robot: Robot, qs: np.ndarray) -> Path:
    """Write a plan file atomically."""
    return write_text_atomic(path, format_plan(robot, qs))


def read_plan(path: str | Path, robot: Robot) -> np.ndarray:
    """The configurations of a plan or measurement file, in file order, shape (N, nq).

    Raises:
        InvalidInput: Unreadable file, or as :func:`parse_plan_poses`.
    """
    path = Path(path)
    text = read_text_file(path, "plan file")
    return parse_plan(text, robot, str(path))


def parse_plan(text: str, robot: Robot, source: str = "<text>") -> np.ndarray:
    """Configurations of the CSV text of a plan (see :func:`read_plan`), (N, nq)."""
    return parse_plan_poses(text, robot, source)[1]


def parse_plan_poses(
    text: str, robot: Robot, source: str = "<text>"
) -> tuple[np.ndarray, np.ndarray]:
    """The pose ids, (N,) int, and configurations, (N, nq), of a plan's CSV text, in file order
    (rows sharing an id are one configuration: the first row's joint values).

    Raises:
        InvalidInput: A missing column (the message lists the required ones), a value that is
            not a finite number, an id that is not an integer, a joint value outside the URDF
            limits (the message names the pose id).
    """
    required = ("pose", *robot.joint_names)
    header, rows = csv_table(text, source, required, "one row per pose")
    columns = [header.index(name) for name in required]
    seen: dict[int, np.ndarray] = {}
    for line, row in enumerate(rows[1:], start=2):
        values = row_numbers(header, row, columns, line, source)
        if values[0] != int(values[0]):
            raise InvalidInput(f"{source}: line {line}: pose id {values[0]} is not an integer")
        seen.setdefault(int(values[0]), np.array(values[1:]))
    angles = np.array(list(seen.values()))
    check_limits(robot, angles, [f"{source}: pose {k}" for k in seen])
    return np.array(list(seen), dtype=int), configuration_from_angles(robot, angles)
