"""What every error model is: named parameters mapped to joint-placement perturbations.

An error model turns a parameter-error vector ``p`` [m, rad] into new joint placements
``model.jointPlacements[1:]`` and a new camera-frame placement. It also gives the body-frame
derivative of each placement with respect to ``p``, which Pinocchio's kinematic regressor turns into
the Jacobian of the camera pose (see :mod:`pinocal.model.kinematics`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.model.robot import Robot


@dataclass(frozen=True)
class Parameter:
    """One geometric parameter error.

    Attributes:
        name: Stable name, e.g. ``theta2`` or ``elbow_joint.ty``.
        unit: ``"m"`` or ``"rad"``.
        description: What it moves, in words.
    """

    name: str
    unit: str
    description: str = ""


class ErrorModel(ABC):
    """Maps parameter errors p (shape (n,), SI units) to the placements of a copied model."""

    robot: Robot
    parameters: tuple[Parameter, ...]

    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names, in vector order."""
        return tuple(par.name for par in self.parameters)

    @property
    def size(self) -> int:
        """Number of parameters n."""
        return len(self.parameters)

    @property
    def units(self) -> tuple[str, ...]:
        """Unit of each parameter, ``"m"`` or ``"rad"``."""
        return tuple(par.unit for par in self.parameters)

    def zeros(self) -> np.ndarray:
        """The nominal parameter errors, shape (n,)."""
        return np.zeros(self.size)

    def vector(self, errors: dict[str, float]) -> np.ndarray:
        """Parameter vector from a {name: value} dict; missing names are zero."""
        index = {name: i for i, name in enumerate(self.names)}
        p = self.zeros()
        for name, value in errors.items():
            if name not in index:
                raise InvalidName("parameter", name, self.names)
            p[index[name]] = value
        return p

    def as_dict(self, p: npt.ArrayLike) -> dict[str, float]:
        """{name: value} of a parameter vector."""
        return {name: float(v) for name, v in zip(self.names, self.check(p), strict=True)}

    def check(self, p: npt.ArrayLike) -> np.ndarray:
        """Validate and return p as a float array of shape (n,)."""
        p = np.asarray(p, dtype=float)
        if p.shape != (self.size,):
            raise InvalidInput(f"parameter vector must have shape ({self.size},), got {p.shape}")
        return p

    @abstractmethod
    def placements(self, p: npt.ArrayLike) -> tuple[list[pin.SE3], pin.SE3]:
        """Perturbed placements: joints 1..njoints-1 in their parents, and the camera frame."""

    @abstractmethod
    def placement_jacobian(self, p: npt.ArrayLike) -> np.ndarray:
        """Body-frame derivative of every placement w.r.t. p, shape (6 * njoints, n).

        Rows 6(j-1):6j are ``M_j^-1 dM_j/dp`` of joint placement j = 1..njoints-1 (linear, angular);
        the last 6 rows are that of the camera frame placement.
        """

    def write(self, model: pin.Model, p: npt.ArrayLike) -> None:
        """Write the placements of p into ``model`` (a private copy: never the caller's)."""
        joints, camera = self.placements(p)
        for j, placement in enumerate(joints, start=1):
            model.jointPlacements[j] = placement
        model.frames[self.robot.camera_frame_id].placement = camera

    def apply(self, p: npt.ArrayLike) -> Robot:
        """A new robot whose model is a copy of the nominal one with the errors p applied."""
        model = self.robot.model.copy()
        self.write(model, p)
        return self.robot.with_model(model)
