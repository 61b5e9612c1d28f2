"""Pixel measurements and the ``pixels`` measurement file.

The file is CSV with a header: ``pose`` (integer id of the configuration), one column per actuated
joint named as in the URDF [rad or m], ``point`` (the target point id, see
:mod:`pinocal.vision.targets`), ``u, v`` (its detected image position [px], OpenCV's convention:
origin at the centre of the top-left pixel, u right, v down). Rows sharing ``pose`` and ``point``
are repeated detections and are averaged. Configurations keep the order of their first row.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import numpy.typing as npt

from pinocal.exceptions import InvalidInput
from pinocal.io import check_columns, parse_number, read_text_file, write_text_atomic
from pinocal.model.robot import (
    Robot,
    angles_from_configuration,
    check_limits,
    configuration_from_angles,
)
from pinocal.vision.intrinsics import Intrinsics
from pinocal.vision.targets import Target

PIXEL_COLUMNS = ("point", "u", "v")
# A detection lies in the image, give or take its noise: one farther out than this is not one of
# this camera (a wrong column, intrinsics of a smaller resolution); without the image's size,
# no image is this many pixels across
OUTSIDE_PX = 100.0  # [px]
UNBOUNDED_PX = 1e6  # [px]


@dataclass(frozen=True)
class PixelMeasurements:
    """Target points detected in images, one entry per (configuration, point).

    The camera model (target geometry, intrinsics, whether to refine them) travels with the data:
    :class:`pinocal.fit.problem.Problem` builds its observation kind from the measurements alone.

    Attributes:
        qs: Joint configurations, shape (N, nq) [rad or m].
        config: Configuration index of each entry, shape (M,).
        point: Index of each entry's point in ``target.points``, shape (M,).
        uv: Detected pixel positions, shape (M, 2) [px] (repetitions averaged).
        repetitions: Number of averaged detections of each entry, shape (M,).
        target: The calibration target.
        intrinsics: The camera intrinsics (nominal, when they are estimated).
        joint_names: Names of the joints, in the column order of ``qs``.
        estimate_intrinsics: Estimate the intrinsics as nuisance unknowns.
    """

    qs: np.ndarray
    config: np.ndarray
    point: np.ndarray
    uv: np.ndarray
    repetitions: np.ndarray
    target: Target
    intrinsics: Intrinsics
    joint_names: tuple[str, ...] = ()
    estimate_intrinsics: bool = False

    def __post_init__(self) -> None:
        m = len(self.config)
        if self.point.shape != (m,) or self.uv.shape != (m, 2) or self.repetitions.shape != (m,):
            raise InvalidInput(
                f"pixel measurements: {m} entries but point {self.point.shape}, uv "
                f"{self.uv.shape}, repetitions {self.repetitions.shape}"
            )
        if m and (self.point.min() < 0 or self.point.max() >= len(self.target)):
            raise InvalidInput(
                f"pixel measurements: point index outside the target's {len(self.target)}"
            )
        if m and (self.config.min() < 0 or self.config.max() >= len(self.qs)):
            raise InvalidInput(
                f"pixel measurements: config index outside the {len(self.qs)} configurations"
            )

    def __len__(self) -> int:
        return len(self.qs)

    @property
    def point_ids(self) -> tuple[int, ...]:
        """The target point id of each point index."""
        return self.target.ids

    @property
    def points(self) -> np.ndarray:
        """Target-frame position of each entry's point, shape (M, 3) [m]."""
        return self.target.points[self.point]

    def subset(self, index: npt.ArrayLike) -> PixelMeasurements:
        """The entries of the configurations ``index``, renumbered in that order."""
        index = np.asarray(index, dtype=int)
        new = {int(k): i for i, k in enumerate(index)}
        rows = np.array([r for k in index for r in np.flatnonzero(self.config == k)], dtype=int)
        return replace(
            self,
            qs=self.qs[index],
            config=np.array([new[int(self.config[r])] for r in rows], dtype=int),
            point=self.point[rows],
            uv=self.uv[rows],
            repetitions=self.repetitions[rows],
        )

    def with_intrinsics(
        self, intrinsics: Intrinsics, estimate: bool | None = None
    ) -> PixelMeasurements:
        """The same detections with other (nominal) intrinsics, optionally estimated."""
        estimate = self.estimate_intrinsics if estimate is None else estimate
        return replace(self, intrinsics=intrinsics, estimate_intrinsics=estimate)


def _columns(header: list[str], robot: Robot, source: str) -> dict[str, int]:
    names = [h.strip() for h in header]
    if len(set(names)) != len(names):
        raise InvalidInput(f"{source}: line 1: duplicate column names")
    required = ("pose", *robot.joint_names, *PIXEL_COLUMNS)
    check_columns(list(names), required, source)
    return {name: names.index(name) for name in required}


def _row(row: list[str], columns: dict[str, int], line: int, source: str) -> dict[str, float]:
    out = {}
    for name, index in columns.items():
        value = parse_number(row[index] if index < len(row) else "", name, line, source)
        if name in ("pose", "point") and value != int(value):
            raise InvalidInput(
                f"{source}: line {line}, column {name!r}: {value} is not an integer id"
            )
        out[name] = value
    return out


def _check_in_image(uv: np.ndarray, intrinsics: Intrinsics, line: int, source: str) -> None:
    """A detection (u, v) [px] lies in the image (within :data:`OUTSIDE_PX`)."""
    width, height = intrinsics.width, intrinsics.height
    if width > 0 and height > 0:
        low, high = -0.5 - OUTSIDE_PX, np.array([width, height]) - 0.5 + OUTSIDE_PX
        valid = f"within {OUTSIDE_PX:g} px of the {width}x{height} px image of the intrinsics"
    else:
        low, high = -UNBOUNDED_PX, np.array([UNBOUNDED_PX, UNBOUNDED_PX])
        valid = f"within +-{UNBOUNDED_PX:g} px (the intrinsics give no image size)"
    if np.any(uv < low) or np.any(uv > high):
        raise InvalidInput(
            f"{source}: line {line}: pixel (u, v) = ({uv[0]:g}, {uv[1]:g}) px is not a detection "
            f"in this camera's image; valid: {valid}"
        )


def parse_pixels(
    text: str, robot: Robot, target: Target, intrinsics: Intrinsics, source: str = "<text>"
) -> PixelMeasurements:
    """Parse the CSV text of a pixels file (see the module docstring).

    Raises:
        InvalidInput: The message names the source, the line or column, and what is valid.
        InvalidName: A point id the target does not have (the message lists the valid ones).
    """
    rows = [
        (n, r) for n, r in enumerate(csv.reader(io.StringIO(text)), 1) if any(c.strip() for c in r)
    ]
    if len(rows) < 2:
        raise InvalidInput(f"{source}: expected a header line and detections")
    columns = _columns(rows[0][1], robot, source)
    values = [_row(row, columns, line, source) for line, row in rows[1:]]
    configs: dict[int, np.ndarray] = {}
    entries: dict[tuple[int, int], list[np.ndarray]] = {}
    for (line, _), v in zip(rows[1:], values, strict=True):
        q = np.array([v[name] for name in robot.joint_names])
        check_limits(robot, q, [f"{source}: line {line}"])
        pose = int(v["pose"])
        if pose in configs and np.abs(configs[pose] - q).max() > 1e-9:
            raise InvalidInput(f"{source}: pose {pose}: repeated rows have different joint values")
        configs.setdefault(pose, q)
        uv = np.array([v["u"], v["v"]])
        _check_in_image(uv, intrinsics, line, source)
        entries.setdefault((pose, int(v["point"])), []).append(uv)
    index = {pose: k for k, pose in enumerate(configs)}
    keys = list(entries)
    return PixelMeasurements(
        configuration_from_angles(robot, np.array(list(configs.values()))),
        np.array([index[pose] for pose, _ in keys], dtype=int),
        target.index([point for _, point in keys]),
        np.array([np.mean(entries[key], axis=0) for key in keys]),
        np.array([len(entries[key]) for key in keys], dtype=int),
        target,
        intrinsics,
        robot.joint_names,
    )


def read_pixels(
    path: str | Path, robot: Robot, target: Target, intrinsics: Intrinsics
) -> PixelMeasurements:
    """Read a pixels file for ``robot`` seeing ``target`` with a camera of ``intrinsics``."""
    text = read_text_file(path, "pixels file")
    return parse_pixels(text, robot, target, intrinsics, str(path))


def format_pixels(
    joints: np.ndarray,
    detections: Sequence[tuple[Sequence[int] | np.ndarray, np.ndarray]],
    joint_names: Sequence[str],
    poses: Sequence[int] | None = None,
) -> str:
    """CSV text of detections.

    Args:
        joints: Joint values, one row per configuration, shape (N, n_joints) [rad or m].
        detections: For each configuration, (point ids (P,), pixels (P, 2) [px]).
        joint_names: The joint columns.
        poses: The pose id of each configuration (default 0..N-1).
    """
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["pose", *joint_names, *PIXEL_COLUMNS])
    poses = range(len(joints)) if poses is None else poses
    for pose, q, (ids, uv) in zip(poses, joints, detections, strict=True):
        for i, (u, v) in zip(ids, np.asarray(uv).reshape(-1, 2), strict=True):
            writer.writerow(
                [int(pose), *(repr(float(a)) for a in q), int(i), repr(float(u)), repr(float(v))]
            )
    return buffer.getvalue()


def measurements_csv(
    m: PixelMeasurements, robot: Robot, detections: npt.ArrayLike | None = None
) -> str:
    """CSV text of pixel measurements.

    Args:
        m: The measurements (one row per entry, repetitions already averaged).
        robot: The robot (joint columns).
        detections: Instead of ``m.uv``, R detections of every entry, shape (R, M, 2) [px]:
            written as R rows sharing the entry's pose and point, which :func:`parse_pixels`
            averages back (R per configuration, one after the other).
    """
    uvs = m.uv[None] if detections is None else np.asarray(detections, dtype=float)
    if uvs.ndim != 3 or uvs.shape[1:] != m.uv.shape:
        raise InvalidInput(f"detections: expected shape (R, {len(m.uv)}, 2), got {uvs.shape}")
    joints = angles_from_configuration(robot, m.qs)
    rows, configs, out = [], [], []
    for k in range(len(m)):
        entries = np.flatnonzero(m.config == k)
        ids = [m.target.ids[i] for i in m.point[entries]]
        for uv in uvs:
            rows.append(joints[k])
            configs.append(k)
            out.append((ids, uv[entries]))
    return format_pixels(
        np.array(rows).reshape(-1, joints.shape[1]), out, robot.joint_names, configs
    )


def write_pixels(path: str | Path, m: PixelMeasurements, robot: Robot) -> Path:
    """Write pixel measurements as a pixels file (atomically)."""
    return write_text_atomic(Path(path), measurements_csv(m, robot))
