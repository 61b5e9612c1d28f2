"""Calibration targets: the 3-D points of a board in its own frame.

The target frame has z out of the board (towards a camera that sees it), x along the board's
columns and y along its rows, so a camera facing the board sees x to the right and y upwards. A
target file is JSON, one of:

- ``{"type": "points", "points": {"<id>": [x, y, z], ...}}``: explicit points [m];
- ``{"type": "chessboard", "inner_corners": [cols, rows], "square": s}``: corner ``r cols + c`` at
  ``(c s, r s, 0)``; the square diagonally outside corner 0 is black, and ``cols + rows`` must be
  odd so that the board's orientation (hence its ids) is unambiguous in an image;
- ``{"type": "charuco", "squares": [cols, rows], "square": s, "marker": m,
  "dictionary": "DICT_5X5_100"}``: OpenCV's ChArUco corner ids; OpenCV's board frame (y down the
  printed image, z into the board) turned by pi about x, so corner ``(x, y)`` of OpenCV is
  ``(x, -y, 0)`` here;
- ``{"type": "circles", "grid": [cols, rows], "spacing": s, "diameter": d}``: a symmetric grid of
  dark circles, centre ``r cols + c`` at ``(c s, r s, 0)``; add ``"asymmetric": true`` for OpenCV's
  asymmetric grid (centre at ``((2 c + r mod 2) s, r s, 0)``).
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
import numpy.typing as npt

from pinocal.exceptions import InvalidInput, InvalidName

TYPES = ("points", "chessboard", "charuco", "circles")


@dataclass(frozen=True)
class Target:
    """A calibration target.

    Attributes:
        type: One of :data:`TYPES`.
        ids: Point ids, in the order of ``points``.
        points: Point positions in the target frame, shape (K, 3) [m].
        grid: (cols, rows): inner corners (chessboard), squares (charuco), circles (circles);
            (0, 0) for explicit points.
        square: Square edge (chessboard, charuco) or circle spacing (circles) [m].
        marker: ArUco marker edge (charuco) or circle diameter (circles) [m].
        dictionary: ArUco dictionary name (charuco).
        asymmetric: Asymmetric circle grid.
    """

    type: str
    ids: tuple[int, ...]
    points: np.ndarray
    grid: tuple[int, int] = (0, 0)
    square: float = 0.0
    marker: float = 0.0
    dictionary: str = ""
    asymmetric: bool = False

    def __post_init__(self) -> None:
        if self.points.shape != (len(self.ids), 3):
            raise InvalidInput(
                f"target: {len(self.ids)} ids but points of shape {self.points.shape}"
            )
        if len(set(self.ids)) != len(self.ids):
            raise InvalidInput("target: point ids must be unique")

    def __len__(self) -> int:
        return len(self.ids)

    def index(self, ids: npt.ArrayLike) -> np.ndarray:
        """Positions in ``points`` of the point ids ``ids``.

        Raises:
            InvalidName: An id the target does not have.
        """
        where = {i: k for k, i in enumerate(self.ids)}
        out = []
        for i in np.asarray(ids, dtype=int).ravel():
            if int(i) not in where:
                raise InvalidName("target point id", str(int(i)), [str(j) for j in self.ids])
            out.append(where[int(i)])
        return np.array(out, dtype=int)

    def as_dict(self) -> dict:
        """The target file's JSON content."""
        if self.type == "points":
            return {
                "type": "points",
                "points": {
                    str(i): list(map(float, p)) for i, p in zip(self.ids, self.points, strict=True)
                },
            }
        if self.type == "chessboard":
            return {"type": "chessboard", "inner_corners": list(self.grid), "square": self.square}
        if self.type == "charuco":
            return {
                "type": "charuco",
                "squares": list(self.grid),
                "square": self.square,
                "marker": self.marker,
                "dictionary": self.dictionary,
            }
        return {
            "type": "circles",
            "grid": list(self.grid),
            "spacing": self.square,
            "diameter": self.marker,
            "asymmetric": self.asymmetric,
        }


def points_target(points: dict[int, npt.ArrayLike]) -> Target:
    """A target of explicit points {id: (x, y, z) [m]}."""
    if not points:
        raise InvalidInput("target: 'points' is empty")
    ids = tuple(int(i) for i in points)
    xyz = np.array([np.asarray(points[i], dtype=float).ravel() for i in points])
    if xyz.shape != (len(ids), 3):
        raise InvalidInput(f"target: each point needs 3 coordinates, got shape {xyz.shape}")
    return Target("points", ids, xyz)


def _grid(value: object, what: str, minimum: int = 2) -> tuple[int, int]:
    try:
        cols, rows = (int(v) for v in cast("Iterable[Any]", value))  # TypeError if not
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"target: {what} must be [cols, rows], got {value!r}") from exc
    if cols < minimum or rows < minimum:
        raise InvalidInput(f"target: {what} must be at least {minimum} each, got {value!r}")
    return cols, rows


def _length(value: object, what: str) -> float:
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"target: {what} must be a length in metres, got {value!r}") from exc
    if not 0 < out < 10:
        raise InvalidInput(f"target: {what} must be in (0, 10) m, got {out}")
    return out


def chessboard(inner_corners: tuple[int, int], square: float) -> Target:
    """A chessboard of ``inner_corners`` (cols, rows) and squares of ``square`` [m]."""
    cols, rows = _grid(inner_corners, "inner_corners")
    if (cols + rows) % 2 == 0:
        raise InvalidInput(
            f"target: chessboard inner_corners {cols}x{rows} make a board that looks the same "
            "turned by 180 degrees; use one odd and one even count (e.g. 9x6)"
        )
    square = _length(square, "square")
    c, r = np.meshgrid(np.arange(cols), np.arange(rows))
    xyz = np.stack([c.ravel() * square, r.ravel() * square, np.zeros(cols * rows)], axis=1)
    return Target("chessboard", tuple(range(cols * rows)), xyz, (cols, rows), square)


def aruco_dictionary(name: str):  # noqa: ANN201 - cv2 type
    """OpenCV's predefined ArUco dictionary ``name`` (e.g. ``DICT_5X5_100``).

    Raises:
        InvalidName: Not one of OpenCV's dictionaries (the message lists them).
    """
    import cv2

    names = sorted(n for n in dir(cv2.aruco) if n.startswith("DICT_"))
    if name not in names:
        raise InvalidName("ArUco dictionary", name, names)
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))


def charuco_board(target: Target):  # noqa: ANN201 - cv2 type
    """OpenCV's CharucoBoard of a charuco target."""
    import cv2

    return cv2.aruco.CharucoBoard(
        target.grid, target.square, target.marker, aruco_dictionary(target.dictionary)
    )


def charuco(squares: tuple[int, int], square: float, marker: float, dictionary: str) -> Target:
    """A ChArUco board of ``squares`` (cols, rows), square and marker edges [m]."""
    cols, rows = _grid(squares, "squares", 3)
    square, marker = _length(square, "square"), _length(marker, "marker")
    if marker >= square:
        raise InvalidInput(f"target: marker ({marker} m) must be smaller than square ({square} m)")
    target = Target("charuco", (), np.zeros((0, 3)), (cols, rows), square, marker, dictionary)
    corners = np.asarray(charuco_board(target).getChessboardCorners(), dtype=float)
    xyz = corners * np.array([1.0, -1.0, 0.0])  # OpenCV's frame turned by pi about x
    return Target("charuco", tuple(range(len(xyz))), xyz, (cols, rows), square, marker, dictionary)


def circles(grid: tuple[int, int], spacing: float, diameter: float, asymmetric: bool) -> Target:
    """A circle grid of ``grid`` (cols, rows) centres, spacing and circle diameter [m]."""
    cols, rows = _grid(grid, "grid")
    spacing, diameter = _length(spacing, "spacing"), _length(diameter, "diameter")
    if diameter >= spacing:
        raise InvalidInput(
            f"target: diameter ({diameter} m) must be smaller than spacing ({spacing} m)"
        )
    c_grid, r_grid = np.meshgrid(np.arange(cols), np.arange(rows))
    c, r = c_grid.ravel(), r_grid.ravel()
    x = (2 * c + r % 2) * spacing if asymmetric else c * spacing
    xyz = np.stack([x, r * spacing, np.zeros(len(c))], axis=1).astype(float)
    return Target(
        "circles", tuple(range(len(c))), xyz, (cols, rows), spacing, diameter, "", asymmetric
    )


def target_from_dict(data: dict) -> Target:
    """The target a target file's JSON content describes.

    Raises:
        InvalidName: Unknown target type (the message lists the valid ones).
        InvalidInput: A missing or malformed field.
    """
    kind = data.get("type") if isinstance(data, dict) else None
    if kind not in TYPES:
        raise InvalidName("target type", str(kind), TYPES)
    required = {
        "points": ("points",),
        "chessboard": ("inner_corners", "square"),
        "charuco": ("squares", "square", "marker", "dictionary"),
        "circles": ("grid", "spacing", "diameter"),
    }[kind]
    missing = [key for key in required if key not in data]
    if missing:
        needs = ", ".join(required)
        raise InvalidInput(f"target: a {kind} target needs {needs}; missing {missing}")
    if kind == "points":
        if not isinstance(data["points"], dict):
            raise InvalidInput('target: "points" must map ids to [x, y, z]')
        try:
            points = {int(i): p for i, p in data["points"].items()}
        except ValueError as exc:
            raise InvalidInput(f"target: point ids must be integers: {exc}") from exc
        return points_target(points)
    if kind == "chessboard":
        return chessboard(data["inner_corners"], data["square"])
    if kind == "charuco":
        return charuco(data["squares"], data["square"], data["marker"], str(data["dictionary"]))
    return circles(data["grid"], data["spacing"], data["diameter"], bool(data.get("asymmetric")))


def read_target(path: str | Path) -> Target:
    """Read a target file (JSON, see the module docstring).

    Raises:
        InvalidInput: Unreadable or malformed file.
    """
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise InvalidInput(f"cannot read target file {path}: {exc}") from exc
    return target_from_dict(data)


def write_target(path: str | Path, target: Target) -> None:
    """Write ``target`` as a target file."""
    Path(path).write_text(json.dumps(target.as_dict(), indent=2) + "\n")
