"""The measurement file: CSV with a header, SI units, one row per measurement.

Columns (any order): ``pose`` (integer id of the calibration configuration), one column per
actuated joint named as in the URDF [rad or m] (an angle for a ``continuous`` joint too), then
what the observation kind measures:

- pose kinds, ``x, y, z, qx, qy, qz, qw``: the target pose in the camera (``target-in-camera``,
  tMc) or the measured frame's pose in the tracker (``tool-in-tracker``, wMf);
- ``point-in-tracker``, ``point, x, y, z``: the position of marker ``point`` (an integer id;
  the column may be absent for a single marker) in the tracker frame.

Rows sharing a ``pose`` id (and ``point``) are repeated measurements; poses are averaged on SE(3),
points arithmetically. Configurations keep the order of their first row (the ``adjacent``
formulation pairs neighbours in that order).
"""

from __future__ import annotations

import csv
import io
import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.io import check_columns, parse_number, read_text_file, write_text_atomic
from pinocal.model.robot import (
    Robot,
    angles_from_configuration,
    check_limits,
    configuration_from_angles,
)
from pinocal.observations.measurements import Measurements, PointMeasurements, average_poses

log = logging.getLogger(__name__)
POSE_COLUMNS = ("x", "y", "z", "qx", "qy", "qz", "qw")
POINT_COLUMNS = ("x", "y", "z")
QUATERNION_WARN = 1e-6  # |norm - 1| above this: normalised with a warning
QUATERNION_FAIL = 1e-2  # |norm - 1| above this: rejected
MAX_DISTANCE = 100.0  # [m] a larger camera-to-plate translation is a unit error, not a measurement


def read_measurements(
    path: str | Path, robot: Robot, observation: str = "target-in-camera"
) -> Measurements | PointMeasurements:
    """Read and validate a measurement file of kind ``observation`` for ``robot``.

    Raises:
        InvalidInput: The message names the file, the line or column, and what is valid.
    """
    path = Path(path)
    text = read_text_file(path, "measurement file")
    return parse_measurements(text, robot, str(path), observation)


def parse_measurements(
    text: str, robot: Robot, source: str = "<text>", observation: str = "target-in-camera"
) -> Measurements | PointMeasurements:
    """Parse the CSV text of a measurement file (see module docstring)."""
    points = observation == "point-in-tracker"
    if "\x00" in text:
        raise InvalidInput(f"{source}: contains NUL bytes; not a CSV text file")
    try:
        lines = list(csv.reader(io.StringIO(text)))
    except csv.Error as exc:
        raise InvalidInput(f"{source}: not a valid CSV file ({exc})") from exc
    rows = [(n, row) for n, row in enumerate(lines, start=1) if any(c.strip() for c in row)]
    if not rows:
        raise InvalidInput(f"{source}: empty file; expected a header line")
    columns = _columns(rows[0][1], robot, source, POINT_COLUMNS if points else POSE_COLUMNS)
    ids, qs, poses, markers = [], [], [], []
    for line, row in rows[1:]:
        values = _values(row, columns, line, source)
        ids.append(_pose_id(values["pose"], line, source))
        qs.append(np.array([values[name] for name in robot.joint_names]))
        if points:
            markers.append(_pose_id(values.get("point", 0.0), line, source, "point"))
            poses.append(_position(values, line, source))
        else:
            poses.append(_pose(values, line, source))
    if not ids:
        raise InvalidInput(f"{source}: header only, no measurements")
    check_limits(robot, qs, [f"{source}: line {line}" for line, _ in rows[1:]])
    qs = list(configuration_from_angles(robot, np.array(qs)))
    if points:
        return _group_points(ids, markers, qs, poses, robot, source)
    return _group(ids, qs, poses, robot, source)


def _columns(
    header: list[str], robot: Robot, source: str, measured: tuple[str, ...] = POSE_COLUMNS
) -> dict[str, int]:
    names = [h.strip() for h in header]
    seen: dict[str, int] = {}
    for index, name in enumerate(names):
        if name in seen:
            raise InvalidInput(f"{source}: line 1: duplicate column {name!r}")
        seen[name] = index
    required = ("pose", *robot.joint_names, *measured)
    check_columns(list(seen), required, source)
    optional = ("point",) if measured == POINT_COLUMNS else ()
    extra = [name for name in names if name not in required and name not in optional]
    if extra:
        log.warning("%s: ignoring unknown column(s) %s", source, ", ".join(extra))
    wanted = (*required, *(name for name in optional if name in seen))
    return {name: seen[name] for name in wanted}


def _values(row: list[str], columns: dict[str, int], line: int, source: str) -> dict[str, float]:
    out = {}
    for name, index in columns.items():
        if index >= len(row):
            raise InvalidInput(f"{source}: line {line}: missing value in column {name!r}")
        out[name] = parse_number(row[index], name, line, source)
    return out


def _pose_id(value: float, line: int, source: str, column: str = "pose") -> int:
    if value != int(value) or abs(value) > 2**53:
        raise InvalidInput(
            f"{source}: line {line}, column {column!r}: {value} is not an integer id"
        )
    return int(value)


def _position(values: dict[str, float], line: int, source: str) -> np.ndarray:
    xyz = np.array([values[c] for c in ("x", "y", "z")])
    if np.abs(xyz).max() > MAX_DISTANCE:
        raise InvalidInput(
            f"{source}: line {line}: marker position (x, y, z) = {xyz.tolist()} is farther than "
            f"{MAX_DISTANCE:g} m; x, y, z must be in metres"
        )
    return xyz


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


def _group(
    ids: list[int], qs: list[np.ndarray], poses: list[pin.SE3], robot: Robot, source: str
) -> Measurements:
    order: dict[int, list[int]] = {}
    for row, pose_id in enumerate(ids):
        order.setdefault(pose_id, []).append(row)
    q_out, T_out, counts, spread = [], [], [], []
    for pose_id, rows in order.items():
        q = qs[rows[0]]
        if any(np.abs(qs[r] - q).max() > 1e-9 for r in rows[1:]):
            raise InvalidInput(
                f"{source}: pose {pose_id}: repeated rows have different joint values"
            )
        q_out.append(q)
        mean = average_poses([poses[r] for r in rows])
        if not np.isfinite(mean.homogeneous).all():
            raise InvalidInput(
                f"{source}: pose {pose_id}: the repeated measurements cannot be averaged"
            )
        T_out.append(mean.homogeneous)
        counts.append(len(rows))
        spread.append(_pose_spread(mean, [poses[r] for r in rows]))
    return Measurements(
        np.array(q_out),
        np.array(T_out),
        np.array(counts),
        robot.joint_names,
        np.array(spread),
        np.array(list(order), dtype=int),
    )


def _pose_spread(mean: pin.SE3, poses: list[pin.SE3]) -> np.ndarray:
    """Sample standard deviation of the twists log6(mean^-1 T), shape (6,); NaN for one pose."""
    if len(poses) < 2:
        return np.full(6, np.nan)
    twists = np.array([pin.log6(mean.actInv(T)).vector for T in poses])
    return twists.std(axis=0, ddof=1)


def _group_points(
    ids: list[int],
    markers: list[int],
    qs: list[np.ndarray],
    xyz: list[np.ndarray],
    robot: Robot,
    source: str,
) -> PointMeasurements:
    configs: dict[int, int] = {}
    entries: dict[tuple[int, int], list[int]] = {}
    for row, (pose_id, marker) in enumerate(zip(ids, markers, strict=True)):
        if pose_id not in configs:
            configs[pose_id] = row
        elif np.abs(qs[row] - qs[configs[pose_id]]).max() > 1e-9:
            raise InvalidInput(
                f"{source}: pose {pose_id}: repeated rows have different joint values"
            )
        entries.setdefault((pose_id, marker), []).append(row)
    index = {pose_id: k for k, pose_id in enumerate(configs)}
    point_ids = tuple(sorted(set(markers)))
    point_index = {pid: i for i, pid in enumerate(point_ids)}
    keys = list(entries)
    return PointMeasurements(
        np.array([qs[row] for row in configs.values()]),
        np.array([index[k] for k, _ in keys], dtype=int),
        np.array([point_index[m] for _, m in keys], dtype=int),
        np.array([np.mean([xyz[r] for r in entries[key]], axis=0) for key in keys]),
        np.array([len(entries[key]) for key in keys], dtype=int),
        robot.joint_names,
        point_ids,
        np.array([_point_spread([xyz[r] for r in entries[key]]) for key in keys]).reshape(-1, 3),
        np.array(list(configs), dtype=int),
    )


def _point_spread(xyz: list[np.ndarray]) -> np.ndarray:
    """Sample standard deviation of repeated positions, shape (3,) [m]; NaN for one."""
    if len(xyz) < 2:
        return np.full(3, np.nan)
    return np.std(np.array(xyz), axis=0, ddof=1)


def format_points(
    qs: np.ndarray, raw: Sequence[Sequence[tuple[int, np.ndarray]]], robot: Robot
) -> str:
    """CSV text of marker measurements: ``raw[k]`` the (marker id, xyz) rows measured at qs[k]."""
    angles = angles_from_configuration(robot, qs)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["pose", *robot.joint_names, "point", *POINT_COLUMNS])
    for k, (q, group) in enumerate(zip(angles, raw, strict=True)):
        for marker, xyz in group:
            writer.writerow(
                [k, *(repr(float(v)) for v in q), int(marker), *(repr(float(v)) for v in xyz)]
            )
    return buffer.getvalue()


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
