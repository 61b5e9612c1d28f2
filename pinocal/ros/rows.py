"""The measurement file ``pinocal ros capture`` writes, pose by pose, and ``--resume``.

The file is the one ``pinocal calibrate`` reads (:mod:`pinocal.observations.datafile`): ``pose``,
the joints [rad or m], then ``x, y, z, qx, qy, qz, qw`` for the pose kinds, ``point, x, y, z``
for ``point-in-tracker`` or ``point, u, v`` for ``pixels`` (:mod:`pinocal.vision.pixelfile`).
A pose's rows (its repetitions, every marker) are appended in one write and flushed to disk once
all of them are recorded, so an interrupted or failed run keeps every complete pose and never half
of one. ``--resume`` reads the file back: the poses with all their rows are done; rows of an
incomplete pose (a torn last write) are dropped, with a warning. A ``pixels`` pose has as many
rows as points detected (a ChArUco board is seen in part): its rows are not counted, every pose in
the file is complete but, after a torn last line, the last one.
"""

from __future__ import annotations

import csv
import io
import logging
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pinocal.exceptions import InvalidInput
from pinocal.io import write_text_atomic
from pinocal.observations.datafile import POINT_COLUMNS, POSE_COLUMNS
from pinocal.vision.pixelfile import PIXEL_COLUMNS

log = logging.getLogger(__name__)
KINDS = ("target-in-camera", "tool-in-tracker", "point-in-tracker", "pixels")


def header(joint_names: Sequence[str], kind: str) -> list[str]:
    """The file's columns for an observation kind."""
    if kind not in KINDS:
        raise InvalidInput(f"unknown observation kind {kind!r}; valid: {', '.join(KINDS)}")
    measured = {"point-in-tracker": ("point", *POINT_COLUMNS), "pixels": PIXEL_COLUMNS}.get(
        kind, POSE_COLUMNS
    )
    return ["pose", *joint_names, *measured]


@dataclass(frozen=True)
class PoseRows:
    """One captured pose.

    Attributes:
        pose_id: The plan's id.
        angles: The joint readings matched to the measurements, averaged: one value per joint.
        measured: One entry per row: (marker id or None, x y z [m] (+ qx qy qz qw)), or for
            pixels (target point id, u v [px]).
    """

    pose_id: int
    angles: np.ndarray
    measured: tuple[tuple[int | None, np.ndarray], ...]

    def text(self) -> str:
        """The CSV lines of the pose."""
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        joints = [repr(float(v)) for v in self.angles]
        for marker, values in self.measured:
            point = [] if marker is None else [int(marker)]
            writer.writerow([self.pose_id, *joints, *point, *(repr(float(v)) for v in values)])
        return buffer.getvalue()


class RowWriter:
    """Appends poses to the file, each flushed and synced to disk at once."""

    def __init__(self, path: str | Path, columns: Sequence[str]):
        self.path = Path(path)
        new = not self.path.exists() or self.path.stat().st_size == 0
        self._file = open(self.path, "a", encoding="utf-8", newline="")  # noqa: SIM115
        if new:
            self._write(",".join(columns) + "\n")
        self.written = 0

    def write(self, pose: PoseRows) -> None:
        """Append one pose's rows."""
        self._write(pose.text())
        self.written += 1

    def _write(self, text: str) -> None:
        self._file.write(text)
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        """Close the file."""
        self._file.close()

    def __enter__(self) -> RowWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def prepare(
    path: str | Path,
    columns: Sequence[str],
    rows_per_pose: int | None,
    resume: bool,
    force: bool,
    rewrite: bool = True,
) -> frozenset[int]:
    """Check the output before anything moves; the pose ids already complete (``--resume``).

    Args:
        path: The measurement file to write.
        columns: Its header (:func:`header`).
        rows_per_pose: Rows a complete pose has (repetitions x markers); None: not known in
            advance (pixels), every pose complete but a torn last one.
        resume: Carry on an existing file.
        force: Replace an existing file.
        rewrite: Drop the rows of incomplete poses from the file (False: leave it as it is).

    Raises:
        InvalidInput: The file exists without ``--resume`` or ``--force``, or its header is not
            ``columns`` (another robot or kind).
    """
    path = Path(path)
    if not path.exists() or path.stat().st_size == 0:
        return frozenset()
    if not resume:
        if not force:
            raise InvalidInput(
                f"{path} exists; --resume carries on where it stopped, --force replaces it"
            )
        path.unlink()
        return frozenset()
    return _complete_poses(path, list(columns), rows_per_pose, rewrite)


def _complete_poses(
    path: Path, columns: list[str], rows_per_pose: int | None, rewrite: bool = True
) -> frozenset[int]:
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    torn = not text.endswith("\n") and bool(lines)
    if torn:  # a torn last write
        log.warning("%s: dropping the incomplete last line", path)
        lines = lines[:-1]
    if not lines or [c.strip() for c in lines[0].strip().split(",")] != columns:
        raise InvalidInput(
            f"{path}: its header is not {','.join(columns)}; --resume needs the file of the same "
            "robot and observation kind"
        )
    counts: dict[str, int] = {}
    for line in lines[1:]:
        counts[line.split(",", 1)[0]] = counts.get(line.split(",", 1)[0], 0) + 1
    if rows_per_pose is None:  # pixels: a torn write leaves its pose last
        complete = set(counts) - ({list(counts)[-1]} if torn and counts else set())
    else:
        complete = {pose for pose, n in counts.items() if n == rows_per_pose}
    kept = [lines[0]] + [line for line in lines[1:] if line.split(",", 1)[0] in complete]
    if rewrite and (len(kept) != len(lines) or not text.endswith("\n")):
        dropped = sorted(set(counts) - complete)
        log.warning(
            "%s: dropping the rows of incomplete pose(s) %s; they are captured again",
            path,
            ", ".join(dropped),
        )
        write_text_atomic(path, "".join(kept))
    return frozenset(int(float(pose)) for pose in complete)
