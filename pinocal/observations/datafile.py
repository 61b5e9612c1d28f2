"""The measurement file: CSV with a header, SI units, one row per camera measurement.

Columns (any order after ``pose``): ``pose`` (integer id of the calibration configuration), one
column per actuated joint named as in the URDF [rad or m] (an angle for a ``continuous`` joint
too), and ``x, y, z, qx, qy, qz, qw``: the plate pose in the camera frame (camera-to-plate
transform, tMc). Rows sharing a ``pose`` id are
repeated measurements of one configuration; they are averaged on SE(3). Configurations keep the
order of their first row (the ``adjacent`` formulation pairs neighbours in that order).
"""

from __future__ import annotations

import csv
import io
import logging
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.io import write_text_atomic
from pinocal.model.robot import (
    Robot,
    angles_from_configuration,
    configuration_from_angles,
    joint_limits,
)
from pinocal.observations.measurements import Measurements, average_poses

log = logging.getLogger(__name__)
POSE_COLUMNS = ("x", "y", "z", "qx", "qy", "qz", "qw")
QUATERNION_WARN = 1e-6  # |norm - 1| above this: normalised with a warning
QUATERNION_FAIL = 1e-2  # |norm - 1| above this: rejected
LIMIT_TOLERANCE = 1e-9  # [rad or m] beyond the URDF limits
MAX_DISTANCE = 100.0  # [m] a larger camera-to-plate translation is a unit error, not a measurement


def read_measurements(path: str | Path, robot: Robot) -> Measurements:
    """Read and validate a measurement file for ``robot``.

    Raises:
        InvalidInput: The message names the file, the line or column, and what is valid.
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except OSError as exc:
        raise InvalidInput(f"{path}: cannot read measurement file ({exc.strerror})") from exc
    except UnicodeDecodeError as exc:
        raise InvalidInput(f"{path}: not a UTF-8 text file (byte {exc.start})") from exc
    return parse_measurements(text, robot, str(path))


def parse_measurements(text: str, robot: Robot, source: str = "<text>") -> Measurements:
    """Parse the CSV text of a measurement file (see module docstring)."""
    if "\x00" in text:
        raise InvalidInput(f"{source}: contains NUL bytes; not a CSV text file")
    try:
        rows = list(csv.reader(io.StringIO(text)))
    except csv.Error as exc:
        raise InvalidInput(f"{source}: not a valid CSV file ({exc})") from exc
    rows = [(n, row) for n, row in enumerate(rows, start=1) if any(c.strip() for c in row)]
    if not rows:
        raise InvalidInput(f"{source}: empty file; expected a header line")
    columns = _columns(rows[0][1], robot, source)
    ids, qs, poses = [], [], []
    for line, row in rows[1:]:
        values = _values(row, columns, line, source)
        ids.append(_pose_id(values["pose"], line, source))
        qs.append(np.array([values[name] for name in robot.joint_names]))
        poses.append(_pose(values, line, source))
    if not ids:
        raise InvalidInput(f"{source}: header only, no measurements")
    _check_limits(qs, [line for line, _ in rows[1:]], robot, source)
    qs = list(configuration_from_angles(robot, np.array(qs)))
    return _group(ids, qs, poses, robot, source)


def _columns(header: list[str], robot: Robot, source: str) -> dict[str, int]:
    names = [h.strip() for h in header]
    seen: dict[str, int] = {}
    for index, name in enumerate(names):
        if name in seen:
            raise InvalidInput(f"{source}: line 1: duplicate column {name!r}")
        seen[name] = index
    required = ("pose", *robot.joint_names, *POSE_COLUMNS)
    missing = [name for name in required if name not in seen]
    if missing:
        raise InvalidInput(
            f"{source}: line 1: missing column(s) {', '.join(missing)}; "
            f"required: {', '.join(required)}"
        )
    extra = [name for name in names if name not in required]
    if extra:
        log.warning("%s: ignoring unknown column(s) %s", source, ", ".join(extra))
    return {name: seen[name] for name in required}


def _values(row: list[str], columns: dict[str, int], line: int, source: str) -> dict[str, float]:
    out = {}
    for name, index in columns.items():
        if index >= len(row):
            raise InvalidInput(f"{source}: line {line}: missing value in column {name!r}")
        cell = row[index].strip()
        try:
            value = float(cell)
        except ValueError:
            raise InvalidInput(
                f"{source}: line {line}, column {name!r}: {cell[:30]!r} is not a number"
            ) from None
        if not math.isfinite(value):
            raise InvalidInput(f"{source}: line {line}, column {name!r}: {cell!r} is not finite")
        out[name] = value
    return out


def _pose_id(value: float, line: int, source: str) -> int:
    if value != int(value) or abs(value) > 2**53:
        raise InvalidInput(f"{source}: line {line}, column 'pose': {value} is not an integer id")
    return int(value)


def _pose(values: dict[str, float], line: int, source: str) -> pin.SE3:
    xyz = np.array([values[c] for c in ("x", "y", "z")])
    if np.abs(xyz).max() > MAX_DISTANCE:
        raise InvalidInput(
            f"{source}: line {line}: plate position (x, y, z) = {xyz.tolist()} is farther than "
            f"{MAX_DISTANCE:g} m; x, y, z must be in metres"
        )
    q = np.array([values[c] for c in ("qx", "qy", "qz", "qw")])
    with np.errstate(over="ignore"):
        norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > QUATERNION_FAIL:
        raise InvalidInput(
            f"{source}: line {line}: quaternion (qx, qy, qz, qw) has norm {norm:.6g}; "
            f"it must be a unit quaternion (within {QUATERNION_FAIL})"
        )
    if abs(norm - 1.0) > QUATERNION_WARN:
        log.warning("%s: line %d: quaternion norm %.9g normalised to 1", source, line, norm)
    return pin.XYZQUATToSE3(np.concatenate([xyz, q / norm]))


def _check_limits(qs: list[np.ndarray], lines: list[int], robot: Robot, source: str) -> None:
    """Joint values (one per joint, continuous ones unlimited) within the URDF limits."""
    low, high = joint_limits(robot)
    lower, upper = low - LIMIT_TOLERANCE, high + LIMIT_TOLERANCE
    for line, q in zip(lines, qs, strict=True):
        bad = np.flatnonzero((q < lower) | (q > upper))
        if bad.size:
            j = int(bad[0])
            raise InvalidInput(
                f"{source}: line {line}, column {robot.joint_names[j]!r}: {q[j]:.6g} is outside "
                f"the URDF limits [{low[j]:.6g}, {high[j]:.6g}]"
            )


def _group(
    ids: list[int], qs: list[np.ndarray], poses: list[pin.SE3], robot: Robot, source: str
) -> Measurements:
    order: dict[int, list[int]] = {}
    for row, pose_id in enumerate(ids):
        order.setdefault(pose_id, []).append(row)
    q_out, T_out, counts = [], [], []
    for pose_id, rows in order.items():
        q = qs[rows[0]]
        if any(np.abs(qs[r] - q).max() > 1e-9 for r in rows[1:]):
            raise InvalidInput(
                f"{source}: pose {pose_id}: repeated rows have different joint values"
            )
        q_out.append(q)
        mean = average_poses([poses[r] for r in rows]).homogeneous
        if not np.isfinite(mean).all():
            raise InvalidInput(
                f"{source}: pose {pose_id}: the repeated measurements cannot be averaged"
            )
        T_out.append(mean)
        counts.append(len(rows))
    return Measurements(np.array(q_out), np.array(T_out), np.array(counts), robot.joint_names)


def format_measurements(
    qs: np.ndarray, raw: Sequence[Sequence[pin.SE3]], joint_names: Sequence[str] | Robot
) -> str:
    """CSV text of measurements: one row per repetition, ``raw[k]`` measured at ``qs[k]``.

    Args:
        qs: Configurations, shape (N, nq) [rad or m]; joint values (N, n_joints) with names.
        raw: The measured tMc of each configuration.
        joint_names: The robot (its configurations are written one value per joint, a continuous
            joint's (cos, sin) as its angle [rad]), or the column names of ``qs``.
    """
    if isinstance(joint_names, Robot):
        qs, joint_names = angles_from_configuration(joint_names, qs), joint_names.joint_names
    elif np.shape(qs)[-1] != len(joint_names):
        raise InvalidInput(
            f"{np.shape(qs)[-1]} values per configuration for {len(joint_names)} joint names; "
            "pass the robot to write continuous joints as angles"
        )
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["pose", *joint_names, *POSE_COLUMNS])
    for k, (q, group) in enumerate(zip(qs, raw, strict=True)):
        for T in group:
            xyzquat = pin.SE3ToXYZQUAT(T)
            writer.writerow([k, *(repr(float(v)) for v in q), *(repr(float(v)) for v in xyzquat)])
    return buffer.getvalue()


def write_measurements(
    path: str | Path,
    qs: np.ndarray,
    raw: Sequence[Sequence[pin.SE3]],
    joint_names: Sequence[str] | Robot,
) -> Path:
    """Write a measurement file atomically (arguments as :func:`format_measurements`)."""
    return write_text_atomic(path, format_measurements(qs, raw, joint_names))
