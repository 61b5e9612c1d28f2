"""A joint trajectory's points compensated, by joint name (no ROS: the node only calls this).

Two modes over a :class:`~pinocal.geometric_compensation.CalibratedArm`:

- ``compliance``: the commands with which the bent arm reaches the points' configurations
  (:func:`pinocal.compliance.compensate`): for points that come from the corrected URDF's IK;
- ``geometry``: the commands with which the calibrated arm (and its compliance, if calibrated)
  puts the measured frame where the nominal model puts it at the point
  (:func:`pinocal.geometric_compensation.compensate_geometry`): for planners and IK solvers that
  use the nominal URDF. A point the IK cannot reach, or whose command leaves the joint limits,
  refuses the whole trajectory (:class:`CompensationRefused`): half a compensated motion is worse
  than none.

Joints of the message that the robot does not have (a gripper) pass unchanged; every joint of the
robot must be in it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pinocal.compliance import compensate
from pinocal.exceptions import InvalidInput, PinocalError
from pinocal.geometric_compensation import CalibratedArm, IkOptions, compensate_geometry
from pinocal.model.robot import angles_from_configuration, configuration_from_angles

MODES = ("compliance", "geometry")


class CompensationRefused(PinocalError, ValueError):
    """A trajectory that cannot be compensated (a point unreachable, or beyond the limits)."""


@dataclass(frozen=True)
class Compensator:
    """Compensates points (see the module docstring).

    Attributes:
        arm: The calibrated arm.
        mode: ``compliance`` or ``geometry``.
        ik: The IK's tolerances (geometry mode).
    """

    arm: CalibratedArm
    mode: str = "compliance"
    ik: IkOptions = IkOptions()

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise InvalidInput(
                f"unknown compensation mode {self.mode!r}; valid: {', '.join(MODES)}"
            )
        if self.mode == "compliance" and self.arm.compliance is None:
            raise InvalidInput(
                "the calibration has no compliance block: compliance mode has nothing to "
                "compensate (use the geometry mode, or calibrate with --compliance on)"
            )

    def angles(self, values: npt.ArrayLike) -> np.ndarray:
        """Compensated joint values (K, n) [rad or m] for the robot's joints in order."""
        robot = self.arm.nominal
        qs = configuration_from_angles(robot, np.atleast_2d(np.asarray(values, dtype=float)))
        if self.mode == "compliance" and self.arm.compliance is not None:  # (checked at init)
            commands = compensate(robot, self.arm.compliance, qs)
        else:
            result = compensate_geometry(self.arm, qs, self.ik)
            if not result.ok.all():
                raise CompensationRefused(
                    "trajectory refused: " + "; ".join(result.failures(robot.joint_names))
                )
            commands = result.commands
        return angles_from_configuration(robot, commands)

    def points(self, joint_names: Sequence[str], positions: npt.ArrayLike) -> np.ndarray:
        """The positions (K, len(joint_names)) of a trajectory with the robot's joints
        compensated, the others unchanged.

        Raises:
            InvalidInput: A joint of the robot missing from ``joint_names`` (the message lists
                them).
            CompensationRefused: See the module docstring.
        """
        names = list(joint_names)
        robot = self.arm.nominal.joint_names
        missing = [n for n in robot if n not in names]
        if missing:
            raise InvalidInput(
                f"trajectory without joint(s) {', '.join(missing)}; the robot's joints: "
                + ", ".join(robot)
            )
        out = np.array(positions, dtype=float).reshape(-1, len(names))
        columns = [names.index(n) for n in robot]
        if len(out):
            out[:, columns] = self.angles(out[:, columns])
        return out
