"""Target detection in images with OpenCV, and the detection folder's outputs.

Chessboards use ``findChessboardCornersSB`` (sub-pixel by construction), ChArUco boards OpenCV's
``CharucoDetector`` (corners refined with ``cornerSubPix``), circle grids ``findCirclesGrid``. The
ids follow :mod:`pinocal.vision.targets`: a detected grid is re-ordered so that the board's x, y
and z-out axes are right-handed in the image, and (chessboard) so that corner 0 has the black
square outside it. A symmetric circle grid looks the same turned by 180 degrees: its corner 0 is
taken as the one lower-left in the image (keep the board roughly upright). Circle centres are the
blobs' centroids, biased by perspective by a fraction of a pixel on strongly tilted boards.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from pinocal.exceptions import InvalidInput
from pinocal.vision.targets import Target, charuco_board

log = logging.getLogger(__name__)
MIN_POINTS = 4  # fewer detected points carry no pose
MISSING, UNREADABLE = "no such image file", "cannot read the image"
NOT_READ = (MISSING, UNREADABLE)  # the messages of an image not read (a blank placeholder)


@dataclass(frozen=True)
class Detection:
    """The target points found in one image.

    Attributes:
        ids: Target point ids, shape (P,).
        uv: Their pixel positions, shape (P, 2) [px].
        message: Why the detection failed ("" if it succeeded).
    """

    ids: np.ndarray
    uv: np.ndarray
    message: str = ""

    @property
    def ok(self) -> bool:
        """Whether enough points were found."""
        return not self.message


def failed(message: str) -> Detection:
    """A failed detection."""
    return Detection(np.zeros(0, dtype=int), np.zeros((0, 2)), message)


def _grey(image: np.ndarray) -> np.ndarray:
    import cv2

    image = np.asarray(image)
    if image.ndim == 3:
        image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if image.dtype != np.uint8:
        image = cv2.normalize(image, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    return image


def _right_handed(grid: np.ndarray) -> np.ndarray:
    """The grid (rows, cols, 2) with rows reversed if its x, y axes are mirrored in the image.

    Seen from the front (z out of the board towards the camera), image x of the board points
    right and y up, so cross(x, y) is negative in image coordinates (v down).
    """
    ex, ey = grid[0, -1] - grid[0, 0], grid[-1, 0] - grid[0, 0]
    return grid[::-1] if ex[0] * ey[1] - ex[1] * ey[0] > 0 else grid


def _grey_at(image: np.ndarray, uv: np.ndarray) -> float:
    """Mean grey level in a 5 x 5 patch at uv, NaN outside the image."""
    u, v = int(round(uv[0])), int(round(uv[1]))
    h, w = image.shape
    if not (2 <= u < w - 2 and 2 <= v < h - 2):
        return float("nan")
    return float(image[v - 2 : v + 3, u - 2 : u + 3].mean())


def detect_chessboard(image: np.ndarray, target: Target) -> Detection:
    """Inner corners of a chessboard target, ids ``r cols + c``."""
    import cv2

    cols, rows = target.grid
    grey = _grey(image)
    flags = cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY
    found, corners = cv2.findChessboardCornersSB(grey, (cols, rows), flags=flags)
    if not found:
        return failed(f"no {cols}x{rows} chessboard found")
    grid = _right_handed(corners.reshape(rows, cols, 2).astype(float))
    first = _grey_at(grey, 1.5 * grid[0, 0] - 0.5 * grid[1, 1])  # square outside corner 0
    last = _grey_at(grey, 1.5 * grid[-1, -1] - 0.5 * grid[-2, -2])
    if np.isfinite(first) and np.isfinite(last) and first > last:
        grid = grid[::-1, ::-1]
    elif not (np.isfinite(first) and np.isfinite(last)):
        return failed("chessboard too close to the image border to tell its orientation")
    return Detection(np.arange(rows * cols), grid.reshape(-1, 2))


def detect_charuco(image: np.ndarray, target: Target) -> Detection:
    """ChArUco corners with OpenCV's ids."""
    import cv2

    grey = _grey(image)
    detector = cv2.aruco.CharucoDetector(charuco_board(target))
    corners, ids, _, _ = detector.detectBoard(grey)
    if ids is None or len(ids) < MIN_POINTS:
        return failed(f"{0 if ids is None else len(ids)} ChArUco corners found")
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 40, 1e-3)
    corners = cv2.cornerSubPix(grey, corners.astype(np.float32), (3, 3), (-1, -1), criteria)
    return Detection(ids.ravel().astype(int), corners.reshape(-1, 2).astype(float))


def detect_circles(image: np.ndarray, target: Target) -> Detection:
    """Circle centres of a circle-grid target, ids ``r cols + c``."""
    import cv2

    cols, rows = target.grid
    flags = cv2.CALIB_CB_ASYMMETRIC_GRID if target.asymmetric else cv2.CALIB_CB_SYMMETRIC_GRID
    found, centres = cv2.findCirclesGrid(_grey(image), (cols, rows), flags=flags)
    if not found:
        return failed(f"no {cols}x{rows} circle grid found")
    grid = _right_handed(centres.reshape(rows, cols, 2).astype(float))
    lower_left = grid[0, 0, 1] - grid[0, 0, 0]
    if grid[-1, -1, 1] - grid[-1, -1, 0] > lower_left:
        grid = grid[::-1, ::-1]
    return Detection(np.arange(rows * cols), grid.reshape(-1, 2))


DETECTORS = {
    "chessboard": detect_chessboard,
    "charuco": detect_charuco,
    "circles": detect_circles,
}
MIN_CHESSBOARD = 3  # inner corners each way: findChessboardCornersSB raises on fewer


def check_detectable(target: Target) -> Target:
    """The target, if OpenCV can find it in images.

    Raises:
        InvalidInput: A target of explicit points, or a chessboard with fewer than
            :data:`MIN_CHESSBOARD` inner corners one way (a calibration from detections made
            elsewhere can still use it).
    """
    if target.type not in DETECTORS:
        raise InvalidInput(
            f"cannot detect a {target.type!r} target in images; valid: {', '.join(DETECTORS)}"
        )
    cols, rows = target.grid
    if target.type == "chessboard" and min(cols, rows) < MIN_CHESSBOARD:
        raise InvalidInput(
            f"cannot detect a {cols}x{rows} chessboard in images: OpenCV's detector needs at "
            f"least {MIN_CHESSBOARD} inner corners each way (e.g. 9x6)"
        )
    return target


def detect(image: np.ndarray, target: Target) -> Detection:
    """The target's points in ``image`` (grey or BGR).

    Raises:
        InvalidInput: A target OpenCV cannot detect (:func:`check_detectable`).
    """
    return DETECTORS[check_detectable(target).type](image, target)


@dataclass(frozen=True)
class ImageReport:
    """One image's detection, for the report.

    Attributes:
        image: Image name.
        pose: Its configuration's pose id.
        points: Number of points found.
        message: Why it failed ("" if it did not).
    """

    image: str
    pose: int
    points: int
    message: str


def read_joints(path: str | Path) -> tuple[list[str], list[int], tuple[str, ...], np.ndarray]:
    """Read a joints file: CSV ``image, [pose,] <joint>...`` [rad or m] with a header.

    Returns:
        Image names, pose ids (default: row number), joint names, joint values (N, n).

    Raises:
        InvalidInput: Unreadable file or a malformed row.
    """
    import csv

    try:
        rows = [r for r in csv.reader(Path(path).read_text().splitlines()) if any(r)]
    except OSError as exc:
        raise InvalidInput(f"cannot read joints file {path}: {exc}") from exc
    if len(rows) < 2 or "image" not in [h.strip() for h in rows[0]]:
        raise InvalidInput(f"{path}: expected a header 'image, [pose,] <joint names>' and rows")
    header = [h.strip() for h in rows[0]]
    image_col = header.index("image")
    pose_col = header.index("pose") if "pose" in header else None
    joint_cols = [i for i, h in enumerate(header) if h not in ("image", "pose")]
    names, poses, values = [], [], []
    for line, row in enumerate(rows[1:], start=2):
        try:
            values.append([float(row[i]) for i in joint_cols])
            poses.append(int(row[pose_col]) if pose_col is not None else line - 2)
        except (ValueError, IndexError) as exc:
            raise InvalidInput(f"{path}: line {line}: {exc}") from exc
        names.append(row[image_col].strip())
    return names, poses, tuple(header[i] for i in joint_cols), np.array(values)


def contact_sheet(
    images: Sequence[np.ndarray],
    detections: Sequence[Detection],
    labels: Sequence[str],
    width: int = 320,
    columns: int = 4,
) -> np.ndarray:
    """Thumbnails with the detected points drawn (green; red label on failure), BGR image."""
    import cv2

    tiles = []
    for image, detection, label in zip(images, detections, labels, strict=True):
        grey = _grey(image)
        scale = width / grey.shape[1]
        tile = cv2.cvtColor(cv2.resize(grey, None, fx=scale, fy=scale), cv2.COLOR_GRAY2BGR)
        for u, v in detection.uv * scale:
            cv2.circle(tile, (int(round(u)), int(round(v))), 2, (0, 200, 0), -1)
        colour = (0, 160, 0) if detection.ok else (0, 0, 255)
        text = f"{label}: {len(detection.ids)} pts" if detection.ok else f"{label}: FAILED"
        cv2.putText(tile, text, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv2.LINE_AA)
        tiles.append(tile)
    height = max(t.shape[0] for t in tiles)
    tiles = [
        cv2.copyMakeBorder(t, 0, height - t.shape[0], 0, 0, cv2.BORDER_CONSTANT) for t in tiles
    ]
    tiles += [np.zeros_like(tiles[0])] * (-len(tiles) % columns)
    rows = [np.hstack(tiles[i : i + columns]) for i in range(0, len(tiles), columns)]
    return np.vstack(rows)


def write_outputs(
    out: str | Path,
    joint_names: Sequence[str],
    joints: np.ndarray,
    poses: Sequence[int],
    names: Sequence[str],
    images: Sequence[np.ndarray],
    detections: Sequence[Detection],
) -> list[ImageReport]:
    """Write the pixels CSV ``out``, ``<out stem>_report.json`` and ``<out stem>_sheet.png``.

    Returns:
        The per-image reports (failed images included, their rows left out of the CSV).
    """
    import cv2

    from pinocal.io import write_bytes_atomic, write_json_atomic, write_text_atomic
    from pinocal.vision.pixelfile import format_pixels

    out = Path(out)
    ok = [k for k, d in enumerate(detections) if d.ok]
    text = format_pixels(
        joints[ok], [(detections[k].ids, detections[k].uv) for k in ok], joint_names,
        [poses[k] for k in ok],
    )  # fmt: skip
    write_text_atomic(out, text)
    reports = [
        ImageReport(name, int(pose), len(d.ids), d.message)
        for name, pose, d in zip(names, poses, detections, strict=True)
    ]
    failures = [r.image for r in reports if r.message]
    summary = {
        "images": len(reports),
        "detected": len(ok),
        "failed": failures,
        "per_image": [asdict(r) for r in reports],
    }
    write_json_atomic(out.with_name(out.stem + "_report.json"), summary)
    if images:
        sheet = contact_sheet(images, detections, names)
        ok_png, png = cv2.imencode(".png", sheet)
        if not ok_png:
            raise InvalidInput(f"cannot encode the contact sheet of {out}")
        write_bytes_atomic(out.with_name(out.stem + "_sheet.png"), png.tobytes())
    for r in reports:
        if r.message:
            log.warning("%s: %s", r.image, r.message)
    return reports


def detect_folder(
    folder: str | Path, joints_file: str | Path, target: Target
) -> tuple[tuple[str, ...], np.ndarray, list[int], list[str], list[np.ndarray], list[Detection]]:
    """Detect the target in every image the joints file lists.

    Returns:
        Joint names, joint values (N, n), pose ids, image names, images, detections (a missing or
        unreadable image is a failed detection, its image a blank placeholder).

    Raises:
        InvalidInput: No folder ``folder``; an unreadable joints file.
    """
    import cv2

    if not Path(folder).is_dir():
        raise InvalidInput(f"{folder}: no such folder of images")
    names, poses, joint_names, joints = read_joints(joints_file)
    images: list[np.ndarray] = []
    detections: list[Detection] = []
    for name in names:
        path = Path(folder) / name
        image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE) if path.is_file() else None
        if image is None:
            images.append(np.zeros((48, 64), np.uint8))
            detections.append(failed(UNREADABLE if path.is_file() else MISSING))
            continue
        images.append(image)
        detections.append(detect(image, target))
    return joint_names, joints, poses, names, images, detections
