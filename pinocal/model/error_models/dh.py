"""The paper's error model: D-H parameters with Hayati's twist.

Joint placement j is ``B_{j-1} · Rz(theta0_j)``, with ``B_i = Tz(d_i) Tx(a_i) Rx(alpha_i)
Ry(beta_i)``; the camera frame is ``B_n`` on the last joint. beta_i is a parameter only on links
whose next joint axis is parallel (there d_i is dropped: it is not identifiable, SPEC section 1).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.model.dh import TWISTS, DHTable, elementary, load_dh_table
from pinocal.model.error_models.base import ErrorModel, Parameter
from pinocal.model.robot import Robot, embedded_path, load_robot

UNITS = {"theta": "rad", "d": "m", "a": "m", "alpha": "rad", "beta": "rad"}
WORDS = {
    "theta": "joint zero offset about z",
    "d": "offset along z",
    "a": "link length along x",
    "alpha": "link twist about x",
    "beta": "Hayati twist about y",
}


def dh_parameters(table: DHTable) -> tuple[Parameter, ...]:
    """theta, d, a, alpha per link; beta instead of d where the next axis is parallel."""
    out = []
    for i, parallel in enumerate(table.parallel_links(), start=1):
        kinds = ("theta", "a", "alpha", "beta") if parallel else ("theta", "d", "a", "alpha")
        out += [Parameter(f"{k}{i}", UNITS[k], f"link {i}: {WORDS[k]}") for k in kinds]
    return tuple(out)


class DHErrorModel(ErrorModel):
    """D-H/Hayati parameter errors of a robot whose URDF was generated from ``table``."""

    def __init__(self, robot: Robot, table: DHTable, tolerance: float = 1e-9):
        self.robot, self.table = robot, table
        self.parameters = dh_parameters(table)
        self._columns = {par.name: i for i, par in enumerate(self.parameters)}
        self._check_matches(tolerance)

    def _check_matches(self, tolerance: float) -> None:
        model = self.robot.model
        if model.njoints - 1 != self.table.n:
            raise InvalidInput(f"D-H table has {self.table.n} links, model {model.njoints - 1}")
        joints, camera = self.placements(self.zeros())
        actual = [*model.jointPlacements[1:], model.frames[self.robot.camera_frame_id].placement]
        for j, (want, have) in enumerate(zip([*joints, camera], actual, strict=True), start=1):
            if np.linalg.norm(pin.log6(want.actInv(have)).vector) > tolerance:
                raise InvalidInput(f"placement {j} of the model does not match the D-H table")

    def _factors(self, p: np.ndarray, link: int) -> list[tuple[str, float, int | None]]:
        """Elementary factors of B_link (1-based; 0 means none) as (kind, value, column)."""
        if link == 0:
            return []
        t, i = self.table, link - 1
        out = []
        for kind in ("d", "a", "alpha", "beta"):
            column = self._columns.get(f"{kind}{link}")
            value = t.column(kind)[i] + (p[column] if column is not None else 0.0)
            out.append((kind, value, column))
        return out

    def _theta(self, p: np.ndarray, link: int) -> tuple[str, float, int | None]:
        column = self._columns[f"theta{link}"]
        return ("theta", self.table.theta0[link - 1] + p[column], column)

    def _chains(self, p: np.ndarray) -> list[list[tuple[str, float, int | None]]]:
        """The factor list of each placement: joints 1..n, then the camera."""
        n = self.table.n
        chains = [self._factors(p, j - 1) + [self._theta(p, j)] for j in range(1, n + 1)]
        return chains + [self._factors(p, n)]

    def placements(self, p: npt.ArrayLike) -> tuple[list[pin.SE3], pin.SE3]:
        p = self.check(p)
        poses = [pin.SE3(_product(chain)) for chain in self._chains(p)]
        return poses[:-1], poses[-1]

    def placement_jacobian(self, p: npt.ArrayLike) -> np.ndarray:
        p = self.check(p)
        chains = self._chains(p)
        G = np.zeros((6 * len(chains), self.size))
        for row, chain in enumerate(chains):
            suffix = np.eye(4)  # X_{k+1} .. X_m, built from the end
            for kind, value, column in reversed(chain):
                if column is not None:
                    # d/dv of X_1..X_m in the body frame: Ad((X_{k+1}..X_m)^-1) xi_k.
                    G[6 * row : 6 * row + 6, column] += _twist_in(suffix, TWISTS[kind])
                suffix = elementary(kind, value) @ suffix
        return G

    def table_with(self, p: npt.ArrayLike) -> DHTable:
        """The D-H table with the errors p added."""
        return self.table.perturbed(self.as_dict(p))


def _twist_in(S: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """``Ad(S^-1) xi = (R^T (v - p x w), R^T w)`` for a transform S (4, 4), a twist xi = (v, w)."""
    p, (w0, w1, w2) = S[:3, 3], xi[3:]
    pxw = np.array([p[1] * w2 - p[2] * w1, p[2] * w0 - p[0] * w2, p[0] * w1 - p[1] * w0])
    return np.concatenate([xi[:3] - pxw, xi[3:]]) @ _block_diagonal(S[:3, :3])


def _block_diagonal(R: np.ndarray) -> np.ndarray:
    """diag(R, R), shape (6, 6) (so that ``u @ diag(R, R)`` is (R^T u_v, R^T u_w))."""
    out = np.zeros((6, 6))
    out[:3, :3] = out[3:, 3:] = R
    return out


def _product(chain: list[tuple[str, float, int | None]]) -> np.ndarray:
    T = np.eye(4)
    for kind, value, _ in chain:
        T = T @ elementary(kind, value)
    return T


def space_arm_error_model(robot: Robot | None = None) -> DHErrorModel:
    """The D-H error model of the embedded space arm (loads it if ``robot`` is None)."""
    robot = robot or load_robot("space_arm")
    return DHErrorModel(robot, load_dh_table(embedded_path("space_arm") / "dh.json"))
