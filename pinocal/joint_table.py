"""The CSV of joint values that ``pinocal compensate`` reads and writes back.

The file has a header and one row per configuration; the robot's joint columns [rad or m] are
required, any other column (``pose``, a time stamp...) is copied unchanged, in place.
:func:`read_joint_table` reads it (every value a finite number within the URDF limits) and
:func:`format_joint_table` writes it again with other joint values, and maybe columns appended;
:func:`within_limits` tells which new values are within the URDF limits. :func:`column_numbers`
and :func:`row_numbers` read the numbers of CSV cells (the plan file's too).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from pinocal.io import csv_table, parse_number
from pinocal.model.robot import LIMIT_TOLERANCE, Robot, check_limits, joint_limits


@dataclass(frozen=True)
class JointTable:
    """A joint-value CSV as read.

    Attributes:
        rows: The non-blank rows as written (cells not stripped), the header first.
        width: How many cells the header has.
        columns: The header index of each of the robot's joint columns, (nv,).
        values: The joint values, one row per row after the header, (K, nv) [rad or m].
    """

    rows: tuple[tuple[str, ...], ...]
    width: int
    columns: tuple[int, ...]
    values: np.ndarray


def read_joint_table(text: str, robot: Robot, source: str = "<text>") -> JointTable:
    """The joint values of a CSV text with one column per joint of ``robot``.

    Raises:
        InvalidInput: Not a CSV file, a missing joint column (the message lists the required
            ones), a value that is not a finite number or outside the URDF limits.
    """
    header, rows = csv_table(text, source, robot.joint_names, "one row each")
    columns = tuple(header.index(name) for name in robot.joint_names)
    values = column_numbers(header, rows, columns, source)
    check_limits(robot, values, [f"{source}: line {k}" for k in range(2, len(values) + 2)])
    return JointTable(tuple(map(tuple, rows)), len(header), columns, values)


def column_numbers(
    header: Sequence[str], rows: Sequence[Sequence[str]], columns: Sequence[int], source: str
) -> np.ndarray:
    """The numbers in ``columns`` of each row after the header, (K, len(columns)).

    Args:
        header: The header's cells (stripped), for the messages.
        rows: The rows, the header first (as :func:`pinocal.io.csv_table` returns them).
        columns: Which cells of each row.
        source: Where the text comes from, for the messages.

    Raises:
        InvalidInput: A cell that is missing or not a finite number (with its line and column).
    """
    return np.array(
        [row_numbers(header, r, columns, line, source) for line, r in enumerate(rows[1:], start=2)]
    )


def row_numbers(
    header: Sequence[str], row: Sequence[str], columns: Sequence[int], line: int, source: str
) -> list[float]:
    """The numbers in ``columns`` of one row, the file's line ``line`` (see
    :func:`column_numbers`)."""
    return [parse_number(row[c] if c < len(row) else "", header[c], line, source) for c in columns]


def within_limits(robot: Robot, values: np.ndarray) -> np.ndarray:
    """Whether each joint value is within the URDF limits (to :data:`LIMIT_TOLERANCE`; a
    continuous joint always is), (K, nv) bool, of joint values ``values`` (K, nv) [rad or m]."""
    low, high = joint_limits(robot)
    return (values >= low - LIMIT_TOLERANCE) & (values <= high + LIMIT_TOLERANCE)


def format_joint_table(
    table: JointTable, values: np.ndarray, appended: Mapping[str, Sequence[str]] | None = None
) -> str:
    """The CSV text of ``table`` with its joint columns set to ``values`` (K, nv) [rad or m].

    Every other cell is copied as it was; a short row is padded to the header's width.

    Args:
        table: The table as read.
        values: The new joint values, one row per row of the table.
        appended: Columns to add at the end of each row: header name -> the K cells.
    """
    appended = appended or {}
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([*table.rows[0], *appended])
    for k, (row, new) in enumerate(zip(table.rows[1:], values, strict=True)):
        out = list(row) + [""] * (table.width - len(row))
        for c, value in zip(table.columns, new, strict=True):
            out[c] = repr(float(value))
        writer.writerow([*out, *(cells[k] for cells in appended.values())])
    return buffer.getvalue()
