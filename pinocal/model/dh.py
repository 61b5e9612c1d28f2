"""Denavit-Hartenberg tables with Hayati's twist, and their forward kinematics.

Link i of a D-H table is the homogeneous transform

    A_i = Rz(theta0_i + q_i) · Tz(d_i) · Tx(a_i) · Rx(alpha_i) · Ry(beta_i),

and the camera (tool) pose in the base is ``0Tt(q) = A_1 ··· A_n``. This module computes that
product with plain numpy, independently of Pinocchio, so it can check the URDF built from the
same table.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import numpy.typing as npt

from pinocal.exceptions import InvalidInput

#: Twist of each D-H parameter's elementary motion, as (linear, angular).
TWISTS = {
    "theta": np.array([0.0, 0, 0, 0, 0, 1]),
    "d": np.array([0.0, 0, 1, 0, 0, 0]),
    "a": np.array([1.0, 0, 0, 0, 0, 0]),
    "alpha": np.array([0.0, 0, 0, 1, 0, 0]),
    "beta": np.array([0.0, 0, 0, 0, 1, 0]),
}
KINDS = ("theta", "d", "a", "alpha", "beta")
PARALLEL_TOLERANCE = np.deg2rad(1.0)  # |sin(alpha)| below this: the next joint axis is parallel


@dataclass(frozen=True)
class DHTable:
    """A serial arm of revolute joints in D-H form with Hayati's twist.

    Attributes:
        name: Robot name.
        theta0, d, a, alpha, beta: Per-link parameters, shape (n,) [rad, m, m, rad, rad].
        lower, upper: Joint limits, shape (n,) [rad].
        camera_frame: Name of the tool frame (D-H frame n) in the URDF built from the table.
    """

    name: str
    theta0: np.ndarray
    d: np.ndarray
    a: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    camera_frame: str = "camera"

    @property
    def n(self) -> int:
        """Number of links (= joints)."""
        return len(self.theta0)

    def column(self, kind: str) -> np.ndarray:
        """The parameters of one kind (``theta`` means theta0), shape (n,)."""
        return getattr(self, "theta0" if kind == "theta" else kind)

    def parallel_links(self) -> tuple[bool, ...]:
        """For each link i, whether joint axis i+1 is (nearly) parallel to axis i.

        In D-H form axis i+1 is axis i turned by alpha_i about x_i; the last link has no next axis.
        """
        flags = np.abs(np.sin(self.alpha)) < PARALLEL_TOLERANCE
        return tuple(bool(f) and i < self.n - 1 for i, f in enumerate(flags))

    def perturbed(self, errors: dict[str, float]) -> DHTable:
        """A new table with errors added, keyed like ``theta1``, ``d1``, ``beta2`` [rad, m]."""
        columns = {kind: self.column(kind).copy() for kind in KINDS}
        for name, value in errors.items():
            kind, link = split_name(name)
            if not 1 <= link <= self.n:
                raise InvalidInput(f"parameter {name!r}: link must be 1..{self.n}")
            columns[kind][link - 1] += value
        theta0 = columns.pop("theta")
        return replace(self, theta0=theta0, **columns)


def split_name(name: str) -> tuple[str, int]:
    """Split a D-H parameter name such as ``alpha3`` into ("alpha", 3)."""
    kind = name.rstrip("0123456789")
    digits = name[len(kind) :]
    if kind not in KINDS or not digits:
        raise InvalidInput(
            f"bad D-H parameter name {name!r}; expected one of {KINDS} + link number"
        )
    return kind, int(digits)


def elementary(kind: str, value: float) -> np.ndarray:
    """The 4x4 transform of one D-H factor: Rz, Tz, Tx, Rx or Ry by ``value``."""
    T = np.eye(4)
    if kind in ("d", "a"):
        T[2 if kind == "d" else 0, 3] = value
        return T
    c, s = np.cos(value), np.sin(value)
    i, j = {"theta": (0, 1), "alpha": (1, 2), "beta": (2, 0)}[kind]
    T[i, i], T[i, j], T[j, i], T[j, j] = c, -s, s, c
    return T


def link_transform(table: DHTable, i: int, q: float = 0.0) -> np.ndarray:
    """A_i for 0-based link index i at joint value q [rad], shape (4, 4)."""
    values = (table.theta0[i] + q, table.d[i], table.a[i], table.alpha[i], table.beta[i])
    T = np.eye(4)
    for kind, value in zip(KINDS, values, strict=True):
        T = T @ elementary(kind, value)
    return T


def forward_kinematics(table: DHTable, q: npt.ArrayLike) -> np.ndarray:
    """The tool pose 0Tt(q) = A_1 ··· A_n as a 4x4 matrix [m]."""
    q = np.asarray(q, dtype=float)
    T = np.eye(4)
    for i in range(table.n):
        T = T @ link_transform(table, i, q[i])
    return T


def load_dh_table(path: str | Path) -> DHTable:
    """Read a D-H table from JSON (angles in degrees, lengths in metres, see robots/space_arm)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
        links = data["links"]
        deg = np.deg2rad
        return DHTable(
            name=data["name"],
            theta0=deg([link["theta0"] for link in links]),
            d=np.array([link["d"] for link in links], dtype=float),
            a=np.array([link["a"] for link in links], dtype=float),
            alpha=deg([link["alpha"] for link in links]),
            beta=deg([link.get("beta", 0.0) for link in links]),
            lower=deg([-link["limit"] for link in links]),
            upper=deg([link["limit"] for link in links]),
            camera_frame=data.get("camera_frame", "camera"),
        )
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InvalidInput(f"{path}: not a valid D-H table ({exc})") from exc
