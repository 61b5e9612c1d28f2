"""The generic error model of any URDF arm: a 6-D perturbation of every joint placement.

``M_j <- M_j · exp6(delta_j)`` with ``delta_j = (tx, ty, tz, rx, ry, rz)`` in joint j's parent-side
frame [m, rad], for every joint and for the camera mount. Most arms cannot identify all of these:
:mod:`pinocal.fit.identifiability` reduces the set to an identifiable one.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.model.error_models.base import ErrorModel, Parameter
from pinocal.model.robot import Robot

COMPONENTS = ("tx", "ty", "tz", "rx", "ry", "rz")


class GenericErrorModel(ErrorModel):
    """Six parameters per joint placement (``<joint>.tx`` ... ``<joint>.rz``) and camera mount."""

    def __init__(self, robot: Robot):
        self.robot = robot
        owners = [*robot.joint_names, f"{robot.camera_frame}_mount"]
        self.parameters = tuple(
            Parameter(
                f"{owner}.{c}",
                "m" if c[0] == "t" else "rad",
                f"{'translation along' if c[0] == 't' else 'rotation about'} {c[1]} "
                f"of the placement of {owner}",
            )
            for owner in owners
            for c in COMPONENTS
        )
        model = robot.model
        self._nominal = [M.copy() for M in model.jointPlacements[1:]]
        self._nominal.append(model.frames[robot.camera_frame_id].placement.copy())

    def placements(self, p: npt.ArrayLike) -> tuple[list[pin.SE3], pin.SE3]:
        deltas = self.check(p).reshape(-1, 6)
        poses = [M * pin.exp6(delta) for M, delta in zip(self._nominal, deltas, strict=True)]
        return poses[:-1], poses[-1]

    def placement_jacobian(self, p: npt.ArrayLike) -> np.ndarray:
        deltas = self.check(p).reshape(-1, 6)
        G = np.zeros((6 * len(deltas), self.size))
        for j, delta in enumerate(deltas):
            G[6 * j : 6 * j + 6, 6 * j : 6 * j + 6] = pin.Jexp6(delta)
        return G
