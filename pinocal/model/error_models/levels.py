"""Error-model levels: how much of the geometry to calibrate, each a reduction of the generic model.

Every level is the generic model (:mod:`pinocal.model.error_models.generic`) with its 6-D joint
perturbations ``delta`` restricted to a fixed linear subspace, ``delta = T · p`` with ``T`` a
constant (6 n_placements, n_level) matrix found once from the nominal URDF. So a level's placements
are the generic ones at ``T p`` and its placement Jacobian is the generic one times ``T``: the
identifiability analysis, the covariance and the corrected-URDF writer see an ordinary error model.

Levels, smallest first (each contains the one before):

- ``frames``: the measured frame's 6-D mount ``<frame>_mount.*`` only (the fixed frame, target or
  tracker pose, is the observation kind's nuisance and is always estimated).
- ``offsets``: + the zero offset of every joint: a rotation about a revolute joint's own axis, a
  translation along a prismatic joint's axis (``<joint>.offset`` [rad or m]); it is the joint's
  motion subspace S applied to its placement, so it commutes with the joint motion.
- ``dh``: + the D-H-like geometry of every pair of consecutive joint axes (i, i+1), as
  perturbations of joint i+1's placement seen from joint i's moving frame: ``d`` (translation along
  axis i), ``a`` (along the common normal), ``alpha`` (rotation about the common normal through
  its foot on axis i+1); where the axes are within :data:`PARALLEL_TOLERANCE` of parallel, ``d``
  is not identifiable and Hayati's ``beta`` (rotation about ``z_i × n`` through that foot) replaces
  it. Names ``<joint i+1>.d``, ``.a``, ``.alpha``, ``.beta``. With the 6-D mount this set is
  complete (D-H/Hayati): to first order it spans the same identifiable set as ``generic``.
- ``generic``: the full 6-D perturbation of every joint placement (today's default).

The space arm's ``dh`` is not a level but the paper's own D-H table (see
:func:`pinocal.model.error_models.by_name.make_error_model`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidName
from pinocal.model.error_models.base import ErrorModel, Parameter
from pinocal.model.error_models.generic import GenericErrorModel
from pinocal.model.robot import Robot

LEVELS = ("frames", "offsets", "dh", "generic")
#: Consecutive joint axes closer than this angle [rad] to parallel get Hayati's beta instead of d.
PARALLEL_TOLERANCE = np.deg2rad(1.0)
_MOUNT = ("tx", "ty", "tz", "rx", "ry", "rz")


@dataclass(frozen=True)
class Column:
    """One level parameter: a fixed 6-D direction of one generic placement block.

    Attributes:
        parameter: The level's parameter (name, unit, description).
        block: Index of the generic placement (0 .. njoints-2 joints, then the mount).
        twist: The direction in that placement's frame, (v [m], w [rad]) per unit parameter.
    """

    parameter: Parameter
    block: int
    twist: np.ndarray


class LevelErrorModel(ErrorModel):
    """The generic model restricted to ``delta = T p`` (see the module docstring).

    Attributes:
        level: The level's name.
        generic: The generic model it reduces.
        T: The fixed map from level parameters to generic ones, shape (generic.size, size).
    """

    def __init__(self, robot: Robot, level: str, columns: list[Column]):
        self.robot, self.level = robot, level
        self.generic = GenericErrorModel(robot)
        self.parameters = tuple(c.parameter for c in columns)
        self.T = np.zeros((self.generic.size, len(columns)))
        for k, c in enumerate(columns):
            self.T[6 * c.block : 6 * c.block + 6, k] = c.twist

    def to_generic(self, p: npt.ArrayLike) -> np.ndarray:
        """The generic parameter vector ``T p`` of level parameters p [m, rad]."""
        return self.T @ self.check(p)

    def placements(self, p: npt.ArrayLike) -> tuple[list[pin.SE3], pin.SE3]:
        return self.generic.placements(self.to_generic(p))

    def placement_jacobian(self, p: npt.ArrayLike) -> np.ndarray:
        return self.generic.placement_jacobian(self.to_generic(p)) @ self.T


def level_model(robot: Robot, level: str) -> ErrorModel:
    """The error model of ``level`` for any URDF arm (``generic`` is the generic model itself).

    Raises:
        InvalidName: Unknown level (the message lists the valid ones).
    """
    if level not in LEVELS:
        raise InvalidName("error-model level", level, LEVELS)
    if level == "generic":
        return GenericErrorModel(robot)
    columns = mount_columns(robot)
    if level in ("offsets", "dh"):
        columns += offset_columns(robot)
    if level == "dh":
        columns += pair_columns(robot)
    return LevelErrorModel(robot, level, columns)


def mount_columns(robot: Robot) -> list[Column]:
    """The measured frame's 6-D mount, named as in the generic model."""
    owner, block = f"{robot.camera_frame}_mount", robot.model.njoints - 1
    out = []
    for k, c in enumerate(_MOUNT):
        unit, words = ("m", "translation along") if c[0] == "t" else ("rad", "rotation about")
        par = Parameter(f"{owner}.{c}", unit, f"{words} {c[1]} of the placement of {owner}")
        out.append(Column(par, block, np.eye(6)[k]))
    return out


def motion_subspaces(robot: Robot) -> list[np.ndarray]:
    """Each joint's motion subspace S (6,) in its own frame at the neutral configuration."""
    model = robot.model
    data = model.createData()
    q = pin.neutral(model)
    pin.computeJointJacobians(model, data, q)
    out = []
    for j in range(1, model.njoints):
        J = pin.getJointJacobian(model, data, j, pin.LOCAL)
        out.append(J[:, model.joints[j].idx_v].copy())
    return out


def offset_columns(robot: Robot) -> list[Column]:
    """One zero offset per joint: its motion subspace applied to its placement."""
    out = []
    for j, (name, S) in enumerate(zip(robot.joint_names, motion_subspaces(robot), strict=True)):
        revolute = np.linalg.norm(S[3:]) > 0.5
        unit, words = ("rad", "rotation about") if revolute else ("m", "translation along")
        par = Parameter(f"{name}.offset", unit, f"zero offset of {name}: {words} its axis")
        out.append(Column(par, j, S / np.linalg.norm(S[3:] if revolute else S[:3])))
    return out


def joint_axis(S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(point on the axis [m], unit direction) of a joint from its motion subspace S.

    A revolute joint's axis passes through ``w × v`` for unit w; a prismatic joint has only a
    direction (its line is placed through the frame origin).
    """
    v, w = S[:3], S[3:]
    if np.linalg.norm(w) > 0.5:
        w = w / np.linalg.norm(w)
        return np.cross(w, v), w
    return np.zeros(3), v / np.linalg.norm(v)


def pair_geometry(
    o: np.ndarray, z: np.ndarray, o2: np.ndarray, z2: np.ndarray
) -> tuple[np.ndarray, np.ndarray, bool]:
    """Common normal n of axes (o, z) and (o2, z2), its foot on the second axis, and parallel?

    For (nearly) parallel axes n points from the first axis to o2 (any normal if they coincide)
    and the foot is o2.
    """
    cross = np.cross(z, z2)
    if np.linalg.norm(cross) < np.sin(PARALLEL_TOLERANCE):
        n = (o2 - o) - np.dot(o2 - o, z) * z
        if np.linalg.norm(n) < 1e-9:
            n = np.cross(z, np.eye(3)[int(np.argmin(np.abs(z)))])
        return n / np.linalg.norm(n), o2, True
    n = cross / np.linalg.norm(cross)
    # Foot on axis 2: o2 + s z2 with (o2 + s z2 - o) in the plane spanned by z and n.
    m = np.cross(z, n)
    s = -np.dot(o2 - o, m) / np.dot(z2, m)
    return n, o2 + s * z2, False


def _paired_joint(robot: Robot, c: int) -> tuple[int | None, pin.SE3]:
    """The joint whose axis joint c (index in ``robot.joint_names``) pairs with, and joint c's
    placement in its frame at the neutral configuration; None for an unpaired root joint."""
    model = robot.model
    i = model.parents[c + 1] - 1
    if i >= 0:
        return i, model.jointPlacements[c + 1]
    if robot.target_frame is None:
        return None, pin.SE3.Identity()
    support = model.supports[model.frames[robot.camera_frame_id].parentJoint]
    camera_root = int(support[1]) if len(support) > 1 else 0
    if camera_root in (0, c + 1):
        return None, pin.SE3.Identity()
    M = model.jointPlacements[camera_root].inverse() * model.jointPlacements[c + 1]
    return camera_root - 1, M


def pair_columns(robot: Robot) -> list[Column]:
    """D-H-like d, a, alpha (Hayati's a, alpha, beta where parallel) of consecutive axes.

    Consecutive: a joint and its parent joint (in a tree, such as a two-chain robot, each branch's
    first joint pairs with the joint it branches from). A root joint's placement in the world is
    the fixed frame's, except where two branches start at the root (a two-chain robot with no
    shared joint): there only their relative placement is seen, and the other branch's root pairs
    with the camera branch's root, seen from it (the relative columns).
    """
    S, names, out = motion_subspaces(robot), robot.joint_names, []
    for c in range(len(names)):  # each joint c (index in names) with a parent joint i
        i, M = _paired_joint(robot, c)  # M: joint c's placement in joint i's frame
        if i is None:
            continue
        o, z = joint_axis(S[i])
        o2, z2 = M.act(joint_axis(S[c])[0]), M.rotation @ joint_axis(S[c])[1]
        n, foot, parallel = pair_geometry(o, z, o2, z2)
        y = np.cross(z, n)
        twists = {
            "d": np.r_[z, 0, 0, 0],
            "a": np.r_[n, 0, 0, 0],
            "alpha": np.r_[np.cross(foot, n), n],
            "beta": np.r_[np.cross(foot, y), y],
        }
        kinds = ("a", "alpha", "beta") if parallel else ("d", "a", "alpha")
        adjoint = M.inverse().toActionMatrix()  # left twist in frame i -> right twist of M
        child = names[c]
        for kind in kinds:
            par = Parameter(
                f"{child}.{kind}",
                "rad" if kind in ("alpha", "beta") else "m",
                f"D-H {kind} of the axes of {names[i]} and {child}",
            )
            out.append(Column(par, c, adjoint @ twists[kind]))
    return out
