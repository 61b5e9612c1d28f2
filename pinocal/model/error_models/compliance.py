"""Joint compliance under gravity, on top of any geometric error model.

Each joint j twists (a prismatic one stretches) by its compliance ``c_j`` [rad/(N·m)] ([m/N]) times
the gravity torque (force) it carries, so the configuration the kinematics sees is

    q' = q ⊕ c ⊙ τ_g(q)

(``⊕`` is ``pin.integrate``: a plain sum for revolute and prismatic joints, a rotation of the
(cos, sin) pair of a continuous one). ``τ_g`` is the torque (force) that gravity exerts on each
joint, ``-pin.computeGeneralizedGravity`` (Pinocchio's g(q) is the torque the motors apply to hold
the arm against gravity): a joint's elasticity gives way to the load, the link ends up at the
encoder reading plus ``c · τ_g``, so a physical compliance is positive. τ_g is that of the robot's
model:
pinocal's :class:`~pinocal.model.robot.Robot` model is already reduced to the measured frame's
chain, with the locked joints' bodies merged into it by ``pin.buildReducedModel`` at their neutral
values (the full model's gravity torques at those values, to 1e-14: tested), plus an optional
:class:`Payload` on the measured frame, added to a copy of the model as a point mass on the frame's
parent joint.

``τ_g`` is that of the *nominal* geometry: the geometric errors move the bodies by mm and change
``τ_g`` only at second order (geometric error times deflection). So ``q'`` depends on c and q, not
on the geometric parameters, and the measured frame's pose ``oMt(g, q'(c, q))`` has the Jacobian

    ∂oMt/∂g = the geometric model's, at q' (the kinematic regressor times G),
    ∂oMt/∂c = J_q(q') · diag(τ_g(q)),

with ``J_q`` the LOCAL frame Jacobian of the measured frame (``pin.computeFrameJacobian``; for a
continuous joint ``⊕`` is a rotation in a commutative group, whose Jacobian is the identity). Both
are exact: ``∂τ_g/∂q`` (``pin.computeGeneralizedGravityDerivatives``) is not needed, because τ_g is
evaluated at the readings q, which depend neither on c nor on g. (It would enter only a model
with ``τ_g(q')``, the torque at the deflected configuration, whose difference is again second order
in the deflection.)

The parameters are the geometric model's, then one ``<joint>.compliance`` per joint of the chain,
in configuration order. :meth:`CompliantErrorModel.apply` gives the geometric robot (a URDF cannot
carry compliance); :meth:`CompliantErrorModel.deflect` gives the configurations the arm reaches.
:class:`pinocal.model.kinematics.Kinematics` deflects the configurations and adds the compliance
columns for such a model; it always evaluates it with the ``pinocchio`` engine (the compiled
``numba`` engine does not support compliance).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.model.chain import PRISMATIC_JOINTS, frame_id
from pinocal.model.error_models.base import ErrorModel, Parameter
from pinocal.model.robot import Robot
from pinocal.model.two_chains import relative_jacobian

#: The gravity vector of Pinocchio's models (and of pinocal's default), in the base [m/s^2].
GRAVITY = (0.0, 0.0, -9.81)
#: Unit of a revolute joint's compliance, and of a prismatic joint's.
REVOLUTE_UNIT, PRISMATIC_UNIT = "rad/(N m)", "m/N"
SUFFIX = ".compliance"


@dataclass(frozen=True)
class Payload:
    """A body carried by the measured frame (tool, camera, marker body), as a point mass.

    Attributes:
        mass: Mass [kg], >= 0.
        com: Centre of mass in ``frame``, shape (3,) [m].
        frame: The frame ``com`` is expressed in; None for the robot's measured frame.
    """

    mass: float
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frame: str | None = None

    def __post_init__(self) -> None:
        com = np.asarray(self.com, dtype=float)
        if not (np.isfinite(self.mass) and self.mass >= 0):
            raise InvalidInput(f"payload mass must be a finite number >= 0 kg, got {self.mass}")
        if com.shape != (3,) or not np.all(np.isfinite(com)):
            raise InvalidInput(f"payload centre of mass must be 3 finite numbers [m], got {com}")
        object.__setattr__(self, "mass", float(self.mass))
        object.__setattr__(self, "com", tuple(float(v) for v in com))


def check_gravity(gravity: npt.ArrayLike | None) -> np.ndarray:
    """The gravity vector [m/s^2] in the base, shape (3,) (:data:`GRAVITY` if None).

    Raises:
        InvalidInput: Not 3 finite numbers.
    """
    g = np.array(GRAVITY if gravity is None else gravity, dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise InvalidInput(f"gravity must be 3 finite numbers [m/s^2], got {g}")
    return g


def gravity_model(
    robot: Robot, payload: Payload | None = None, gravity: npt.ArrayLike | None = None
) -> pin.Model:
    """A copy of the robot's model with the payload and gravity vector whose τ_g the arm feels.

    The payload is a point mass at its centre of mass, appended to the inertia of the parent joint
    of its frame (its own rotational inertia does not change gravity torques).

    Raises:
        InvalidInput: The payload's frame is not in the model (the message lists the frames).
    """
    model = robot.model.copy()  # never the caller's: inertias and gravity are written below
    model.gravity = pin.Motion(np.r_[check_gravity(gravity), 0.0, 0.0, 0.0])
    if payload is not None and payload.mass > 0:
        name = robot.camera_frame if payload.frame is None else payload.frame
        k = frame_id(model, name)
        if k >= model.nframes:
            frames = ", ".join(frame.name for frame in model.frames)
            raise InvalidInput(f"payload frame {name!r} is not in the model; frames: {frames}")
        frame = model.frames[k]
        com = frame.placement.act(np.asarray(payload.com))  # in the parent joint's frame
        point = pin.Inertia(payload.mass, com, np.zeros((3, 3)))
        model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + point
    return model


def gravity_torques(model: pin.Model, qs: npt.ArrayLike) -> np.ndarray:
    """τ_g at each configuration: the torque (force) gravity exerts on each joint, minus
    Pinocchio's generalized gravity, shape (N, nv) [N·m or N]."""
    qs = np.atleast_2d(np.asarray(qs, dtype=float))
    data = model.createData()
    out = np.empty((len(qs), model.nv))
    for k, q in enumerate(qs):
        out[k] = -pin.computeGeneralizedGravity(model, data, q)
    return out


def deflected(model: pin.Model, qs: np.ndarray, dvs: np.ndarray) -> np.ndarray:
    """``qs ⊕ dvs``: configurations (N, nq) moved by joint velocities-like steps (N, nv)."""
    if model.nq == model.nv:
        return qs + dvs
    return np.array([pin.integrate(model, q, dv) for q, dv in zip(qs, dvs, strict=True)])


def compliance_units(robot: Robot) -> tuple[str, ...]:
    """Unit of each joint's compliance, in configuration order."""
    return tuple(
        PRISMATIC_UNIT if jmodel.shortname() in PRISMATIC_JOINTS else REVOLUTE_UNIT
        for jmodel in robot.model.joints[1:]
    )


class CompliantErrorModel(ErrorModel):
    """A geometric error model plus one compliance per joint (see the module docstring).

    Attributes:
        geometric: The geometric error model (its parameters come first).
        payload: The payload on the measured frame, if any.
        gravity: The gravity vector in the base [m/s^2], shape (3,).
        joints: The compliant joints, in configuration order (all joints of the chain).
    """

    def __init__(
        self,
        geometric: ErrorModel,
        payload: Payload | None = None,
        gravity: npt.ArrayLike | None = None,
    ):
        self.geometric, self.robot, self.payload = geometric, geometric.robot, payload
        self.gravity = check_gravity(gravity)
        self.gravity.setflags(write=False)
        model = self.robot.model
        if any(jmodel.nv != 1 for jmodel in model.joints[1:]):
            raise InvalidInput("compliance is modelled for 1-DoF joints only")
        self.joints = self.robot.joint_names
        units = compliance_units(self.robot)
        self.parameters = geometric.parameters + tuple(
            Parameter(f"{joint}{SUFFIX}", unit, f"compliance of {joint} under gravity")
            for joint, unit in zip(self.joints, units, strict=True)
        )
        self._model = gravity_model(self.robot, payload, self.gravity)
        self._v = np.array([jmodel.idx_v for jmodel in model.joints[1:]], dtype=int)
        self._last: tuple[np.ndarray, np.ndarray] | None = None  # last qs and its τ_g

    @property
    def n_geometric(self) -> int:
        """Number of geometric parameters (they come first in p)."""
        return self.geometric.size

    @property
    def compliance_columns(self) -> range:
        """Indices of the compliance parameters in p."""
        return range(self.n_geometric, self.size)

    def split(self, p: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(geometric parameters, compliance per joint velocity index, shape (nv,))."""
        p = self.check(p)
        c = np.zeros(self.robot.model.nv)
        c[self._v] = p[self.n_geometric :]
        return p[: self.n_geometric], c

    def placements(self, p: npt.ArrayLike) -> tuple[list[pin.SE3], pin.SE3]:
        return self.geometric.placements(self.split(p)[0])

    def placement_jacobian(self, p: npt.ArrayLike) -> np.ndarray:
        """The geometric placement Jacobian, zero in the compliance columns (compliance moves
        the configuration, not the placements: :meth:`fill_compliance_columns`)."""
        G = self.geometric.placement_jacobian(self.split(p)[0])
        return np.hstack([G, np.zeros((G.shape[0], self.size - self.n_geometric))])

    def gravity_torques(self, qs: npt.ArrayLike) -> np.ndarray:
        """τ_g of the nominal geometry (payload included) at configurations qs, shape (N, nv).

        Kept for the last qs (a fit asks for the same ones at every iteration; compared by value
        with a copy, as a caller may change its array in place).
        """
        qs = np.atleast_2d(np.asarray(qs, dtype=float))
        last = self._last
        if last is None or not np.array_equal(last[0], qs):
            last = self._last = (qs.copy(), gravity_torques(self._model, qs))
        return last[1]

    def deflection(self, p: npt.ArrayLike, qs: npt.ArrayLike) -> np.ndarray:
        """``c ⊙ τ_g(q)`` at each configuration, shape (N, nv) [rad or m]."""
        return self.split(p)[1] * self.gravity_torques(qs)

    def deflect(self, p: npt.ArrayLike, qs: npt.ArrayLike) -> np.ndarray:
        """The configurations the kinematics sees, ``q' = q ⊕ c ⊙ τ_g(q)``, shape (N, nq)."""
        qs = np.atleast_2d(np.asarray(qs, dtype=float))
        return deflected(self.robot.model, qs, self.deflection(p, qs))

    def fill_compliance_columns(
        self,
        J: np.ndarray,
        model: pin.Model,
        frame: int,
        qs: np.ndarray,
        deflected_qs: np.ndarray,
        columns: Sequence[int] | None = None,
        target: int | None = None,
    ) -> None:
        """Write ``J_q(q') diag(τ_g(q))`` into the compliance columns of J, in place.

        For two chains (``target``, :mod:`pinocal.model.two_chains`) ``J_q`` is that of the
        camera's pose in the target frame, ``J_c - Ad(cMl) J_l``: a joint of either branch
        deflects, and one below the branch point moves both frames alike (its column cancels).

        Args:
            J: LOCAL pose Jacobians, shape (N, 6, n) with n the size or ``len(columns)``.
            model: The model with the geometric errors written (the kinematics' copy).
            frame: Index of the measured frame.
            qs: The joint readings q, shape (N, nq).
            deflected_qs: ``q'`` (:meth:`deflect`), shape (N, nq).
            columns: The parameters of J's columns (None: all, in order).
            target: Index of the target frame for two chains, None for a target in the world.
        """
        chosen = list(range(self.size)) if columns is None else list(columns)
        where = [(i, k - self.n_geometric) for i, k in enumerate(chosen) if k >= self.n_geometric]
        if not where:
            return
        into = np.array([i for i, _ in where])
        v = self._v[[k for _, k in where]]
        taus = self.gravity_torques(qs)[:, v]
        data = model.createData()
        if target is None:
            jacobian, local = pin.computeFrameJacobian, pin.LOCAL
            Jq = np.array([jacobian(model, data, q, frame, local) for q in deflected_qs])
        else:
            Jq = np.array([relative_jacobian(model, data, frame, target, q) for q in deflected_qs])
        J[:, :, into] = Jq[:, :, v] * taus[:, None, :]
