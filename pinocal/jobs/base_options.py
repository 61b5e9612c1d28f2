"""The options several jobs take, declared once each, as frozen bases the jobs' options inherit.

:class:`RobotOptions` (``--robot | --urdf``, ``--frame``, ``--offset``: every job that loads a
robot), :class:`TargetOnRobot` (``--target-frame``, ``--target-offset``), :class:`Observation`
(``--observation``), :class:`PixelsCamera` (``--target``, ``--intrinsics``),
:class:`PayloadOptions` (``--payload-kg``, ``--payload-com``) and :class:`OutputOptions`
(``--force``, ``-q/--quiet``; ``--out`` says what each job writes, so each declares its own).
A base is ``kw_only``, so that a job's required fields may follow its defaults. See
:mod:`pinocal.jobs.declare` for how a field declares an option.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pinocal.jobs import option_table as text
from pinocal.jobs.declare import option


@dataclass(frozen=True, kw_only=True)
class RobotOptions:
    """The robot (a name or a URDF file, exactly one) and its measured frame."""

    robot: str | None = option("--robot", default=None, help=text.ROBOT_HELP, group="robot")
    urdf: Path | None = option("--urdf", default=None, help=text.URDF_HELP, group="robot")
    camera_frame: str | None = option(
        "--frame", "--camera-frame", default=None, help=text.FRAME_HELP, metavar="FRAME"
    )
    #: x, y, z [m], roll, pitch, yaw [rad]
    camera_offset: tuple[float, ...] | None = option(
        "--offset",
        "--camera-offset",
        default=None,
        help=text.OFFSET_HELP,
        kind="vector6",
        unit="m, rad",
        metavar="X,Y,Z,R,P,Y",
    )


@dataclass(frozen=True, kw_only=True)
class TargetOnRobot:
    """A target that rides on the robot: the link that carries it and its nominal pose there."""

    target_frame: str | None = option(
        "--target-frame", default=None, help=text.TARGET_FRAME_HELP, metavar="LINK"
    )
    #: x, y, z [m], roll, pitch, yaw [rad]
    target_offset: tuple[float, ...] | None = option(
        "--target-offset",
        default=None,
        help=text.TARGET_OFFSET_HELP,
        kind="vector6",
        unit="m, rad",
        metavar="X,Y,Z,R,P,Y",
    )


@dataclass(frozen=True, kw_only=True)
class Observation:
    """What a row of the measurement file measures."""

    observation: str = option(
        "--observation",
        default="target-in-camera",
        help=text.OBSERVATION_HELP,
        choices=text.OBSERVATIONS,
    )


@dataclass(frozen=True, kw_only=True)
class PixelsCamera:
    """The pixels kind's target and camera intrinsics."""

    target: Path | None = option(
        "--target", default=None, help="pixels: the target file (points, grids)", metavar="T.json"
    )
    intrinsics: Path | None = option(
        "--intrinsics",
        default=None,
        help="pixels: camera intrinsics, ROS camera_info or OpenCV YAML",
        metavar="CAM.yaml",
    )


@dataclass(frozen=True, kw_only=True)
class PayloadOptions:
    """A payload carried by the measured frame, for the joints' gravity torques."""

    payload_kg: float | None = option(
        "--payload-kg", default=None, help=text.PAYLOAD_KG_HELP, unit="kg", metavar="M"
    )
    #: x, y, z [m] in the measured frame
    payload_com: tuple[float, ...] | None = option(
        "--payload-com",
        default=None,
        help=text.PAYLOAD_COM_HELP,
        kind="vector3",
        unit="m",
        metavar="X,Y,Z",
    )


@dataclass(frozen=True, kw_only=True)
class OutputOptions:
    """Whether existing outputs are replaced, and whether anything but errors is printed."""

    force: bool = option("--force", default=False, help=text.FORCE_HELP)
    quiet: bool = option("-q", "--quiet", default=False, help=text.QUIET_HELP)
