"""Camera intrinsics: the pinhole matrix and OpenCV's distortion, read from calibration YAML.

Two YAML flavours are read: ROS ``camera_info`` (``image_width``, ``image_height``,
``camera_matrix: {rows, cols, data}`` row-major, ``distortion_model``,
``distortion_coefficients: {data}``) and OpenCV's ``FileStorage`` calibration output
(``%YAML:1.0``, ``!!opencv-matrix`` nodes with the same names). Distortion models, with OpenCV's
coefficient order:

- ``none``: pinhole, no distortion (also ``pinhole``);
- ``plumb_bob``: ``k1 k2 p1 p2 k3`` (4 or 5 coefficients);
- ``rational_polynomial``: ``k1 k2 p1 p2 k3 k4 k5 k6`` (also ``rational``).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from pinocal.exceptions import InvalidInput, InvalidName

#: Distortion models and their coefficient names, in OpenCV's order.
MODELS: dict[str, tuple[str, ...]] = {
    "none": (),
    "plumb_bob": ("k1", "k2", "p1", "p2", "k3"),
    "rational_polynomial": ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"),
}
ALIASES = {"pinhole": "none", "rational": "rational_polynomial", "equidistant_none": "none"}


def check_model(name: str) -> str:
    """The canonical distortion-model name of ``name``.

    Raises:
        InvalidName: Unknown model (the message lists the valid ones).
    """
    name = ALIASES.get(name, name)
    if name not in MODELS:
        raise InvalidName("distortion model", name, (*MODELS, *ALIASES))
    return name


@dataclass(frozen=True)
class Intrinsics:
    """A pinhole camera with OpenCV distortion.

    Attributes:
        width, height: Image size [px] (0 if unknown).
        fx, fy: Focal lengths [px].
        cx, cy: Principal point [px].
        model: Distortion model, a key of :data:`MODELS`.
        distortion: Its coefficients, in :data:`MODELS` order (dimensionless).
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    model: str = "none"
    distortion: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "model", check_model(self.model))
        coefficients = tuple(float(c) for c in self.distortion)
        n = len(MODELS[self.model])
        if self.model == "plumb_bob" and len(coefficients) == 4:
            coefficients += (0.0,)
        if len(coefficients) != n:
            raise InvalidInput(
                f"intrinsics: the {self.model} model has {n} coefficients "
                f"({' '.join(MODELS[self.model]) or 'none'}), got {len(coefficients)}"
            )
        object.__setattr__(self, "distortion", coefficients)
        if not (self.fx > 0 and self.fy > 0):
            raise InvalidInput(
                f"intrinsics: focal lengths must be positive, got {self.fx}, {self.fy}"
            )

    @property
    def K(self) -> np.ndarray:
        """The camera matrix, shape (3, 3) [px]."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def dist(self) -> np.ndarray:
        """Distortion coefficients as OpenCV takes them, shape (0, 5 or 8)."""
        return np.array(self.distortion, dtype=float)

    @property
    def names(self) -> tuple[str, ...]:
        """Names of :meth:`vector`'s components."""
        return ("fx", "fy", "cx", "cy", *MODELS[self.model])

    def vector(self) -> np.ndarray:
        """(fx, fy, cx, cy, distortion...), shape (4 + n_distortion,) [px, then 1]."""
        return np.array([self.fx, self.fy, self.cx, self.cy, *self.distortion])

    def with_vector(self, values: npt.ArrayLike) -> Intrinsics:
        """The same camera with :meth:`vector` replaced by ``values``."""
        v = np.asarray(values, dtype=float)
        if v.shape != (len(self.names),):
            raise InvalidInput(f"intrinsics: expected {len(self.names)} values, got {v.shape}")
        fx, fy, cx, cy = (float(c) for c in v[:4])
        return replace(self, fx=fx, fy=fy, cx=cx, cy=cy, distortion=tuple(float(c) for c in v[4:]))

    def scaled(self, factor: float) -> Intrinsics:
        """The same camera with the focal lengths times ``factor`` (a wrong calibration)."""
        return replace(self, fx=float(self.fx * factor), fy=float(self.fy * factor))


def from_matrix(
    K: npt.ArrayLike, distortion: Sequence[float], model: str | None, width: int, height: int
) -> Intrinsics:
    """Intrinsics from a 3x3 camera matrix (row-major 9 values) and distortion coefficients.

    Args:
        K: Camera matrix [px].
        distortion: Coefficients in OpenCV's order.
        model: Distortion model; None to infer it from the number of coefficients (0, 4/5, 8;
            trailing zeros beyond 8 are dropped).
        width, height: Image size [px].

    Raises:
        InvalidInput: A camera matrix with skew or a malformed one.
    """
    K = np.asarray(K, dtype=float).reshape(-1)
    if K.shape != (9,):
        raise InvalidInput(f"intrinsics: camera matrix needs 9 values, got {K.size}")
    K = K.reshape(3, 3)
    if abs(K[0, 1]) > 1e-9 or abs(K[1, 0]) > 1e-9 or not np.allclose(K[2], [0, 0, 1]):
        raise InvalidInput(f"intrinsics: expected [[fx 0 cx] [0 fy cy] [0 0 1]], got {K.tolist()}")
    d = [float(c) for c in distortion]
    if model is None or model == "":
        while len(d) > 8 and d[-1] == 0.0:
            d.pop()
        model = {0: "none", 4: "plumb_bob", 5: "plumb_bob", 8: "rational_polynomial"}.get(len(d))
        if model is None:
            raise InvalidInput(
                f"intrinsics: {len(d)} distortion coefficients match no model; "
                "valid: 0 (none), 5 (plumb_bob), 8 (rational_polynomial)"
            )
    model = check_model(model)
    if model == "none" and not any(d):
        d = []
    fx, fy, cx, cy = (float(c) for c in (K[0, 0], K[1, 1], K[0, 2], K[1, 2]))
    return Intrinsics(int(width), int(height), fx, fy, cx, cy, model, tuple(d))


def _matrix_data(node: object, what: str) -> list[float]:
    if isinstance(node, dict) and "data" in node:
        node = node["data"]
    if not isinstance(node, list):
        raise InvalidInput(f"intrinsics: {what} must be a list or a {{data: [...]}} matrix")
    return [float(v) for v in np.asarray(node, dtype=float).ravel()]


def intrinsics_from_dict(data: dict) -> Intrinsics:
    """Intrinsics from a parsed camera_info / OpenCV calibration YAML document."""
    if not isinstance(data, dict):
        raise InvalidInput("intrinsics: the YAML file is not a mapping")
    key_K = next((k for k in ("camera_matrix", "K", "k") if k in data), None)
    if key_K is None:
        raise InvalidInput("intrinsics: no camera_matrix (valid keys: camera_matrix, K)")
    key_d = next(
        (k for k in ("distortion_coefficients", "D", "d", "dist_coeffs") if k in data), None
    )
    distortion = _matrix_data(data[key_d], key_d) if key_d else []
    width = data.get("image_width", data.get("width", 0))
    height = data.get("image_height", data.get("height", 0))
    model = data.get("distortion_model")
    return from_matrix(_matrix_data(data[key_K], key_K), distortion, model, width, height)


def read_intrinsics(path: str | Path) -> Intrinsics:
    """Read a ROS camera_info or OpenCV calibration YAML file.

    Raises:
        InvalidInput: Unreadable or malformed file.
    """
    import yaml

    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise InvalidInput(f"cannot read intrinsics file {path}: {exc}") from exc
    text = re.sub(r"^%YAML[: ]1\.0\s*$", "", text, flags=re.MULTILINE)  # OpenCV's header
    text = text.replace("!!opencv-matrix", "")
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise InvalidInput(f"cannot parse intrinsics file {path}: {exc}") from exc
    return intrinsics_from_dict(data)


def camera_info_dict(intrinsics: Intrinsics, name: str = "camera") -> dict:
    """The ROS camera_info YAML content of ``intrinsics``."""
    K = intrinsics.K.ravel().tolist()
    d = list(intrinsics.distortion)
    P = np.hstack([intrinsics.K, np.zeros((3, 1))]).ravel().tolist()
    return {
        "image_width": intrinsics.width,
        "image_height": intrinsics.height,
        "camera_name": name,
        "camera_matrix": {"rows": 3, "cols": 3, "data": K},
        "distortion_model": "plumb_bob" if intrinsics.model == "none" else intrinsics.model,
        "distortion_coefficients": {"rows": 1, "cols": len(d) or 5, "data": d or [0.0] * 5},
        "rectification_matrix": {"rows": 3, "cols": 3, "data": np.eye(3).ravel().tolist()},
        "projection_matrix": {"rows": 3, "cols": 4, "data": P},
    }


def write_intrinsics(path: str | Path, intrinsics: Intrinsics, name: str = "camera") -> None:
    """Write ``intrinsics`` as a ROS camera_info YAML file."""
    import yaml

    Path(path).write_text(yaml.safe_dump(camera_info_dict(intrinsics, name), sort_keys=False))


def from_camera_info(message: object) -> Intrinsics:
    """Intrinsics of a ``sensor_msgs/CameraInfo`` message (ROS 2 ``k, d`` or ROS 1 ``K, D``)."""

    def field(*names: str) -> Any:  # a field of an untyped ROS message
        for n in names:
            if hasattr(message, n):
                return getattr(message, n)
        raise InvalidInput(f"camera_info message has none of {names}")

    return from_matrix(
        np.asarray(field("k", "K"), dtype=float),
        np.asarray(field("d", "D"), dtype=float).tolist(),
        str(field("distortion_model")) or None,
        int(field("width")),
        int(field("height")),
    )
