"""``pinocal ros capture``: drive the arm through a plan and write the measurement file.

:func:`capture` is the job over :class:`CaptureOptions` (the CLI only fills them): everything a
user can get wrong (the plan, the limits, self-collision, the output file, the options) is checked
before anything moves; then the arm's current state is read from ``/joint_states``, the plan's
poses still to capture are ordered from it (:mod:`pinocal.ros.plan_order`) and the loop
(:mod:`pinocal.ros.capture_loop`) visits them, each pose written as soon as it is complete.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pinocal.exceptions import InvalidInput
from pinocal.io import read_text_file
from pinocal.model.robot import Robot, angles_from_configuration, load_robot
from pinocal.ros import COMMAND_TOPIC
from pinocal.ros.capture_loop import CaptureFailed, Link, LoopOptions, run_capture
from pinocal.ros.images import ImageDetector
from pinocal.ros.matching import MatchOptions
from pinocal.ros.plan_order import Motion, Plan, check_collisions, motions, parse_plan_ids
from pinocal.ros.rows import KINDS, RowWriter, header, prepare
from pinocal.ros.settle import SettleOptions

log = logging.getLogger(__name__)
#: Longest wait for the first message of the joint states and of each sensor [s] (DDS discovery
#: takes up to a second or two).
DISCOVERY = 5.0


@dataclass(frozen=True)
class CaptureOptions:
    """Everything ``pinocal ros capture`` takes.

    Attributes:
        plan: The plan file (``pinocal plan``'s CSV).
        out: The measurement file to write.
        robot: Robot name or URDF path.
        frame: The measured frame (None: the robot's default).
        offset: Its nominal mount (x, y, z, r, p, y) [m, rad].
        observation: The observation kind.
        topics: Measurement topics (``PoseStamped``; ``PointStamped``, one per marker;
            ``Image`` for pixels).
        joint_states: The ``JointState`` topic.
        command: The ``JointTrajectory`` topic.
        repetitions: Accepted measurements per topic and pose.
        max_speed: Speed cap of every joint [rad/s or m/s].
        min_duration: Shortest motion [s].
        settle: Tolerance [rad], dwell [s] and timeout [s] of the arrival.
        match: Largest measurement age and joint-state gap [s], the sensors' timeout [s].
        resume: Carry on an existing file.
        force: Replace an existing file.
        dry_run: Order the motions and return them; move nothing, write nothing.
        check_collisions: Refuse poses in self-collision (needs the robot's collision meshes).
        seed: Draws the configurations that find a robot's links in contact by design.
        progress: A progress bar (on a terminal).
        domain_id: The ROS domain id (None: ``ROS_DOMAIN_ID``).
        target: The target file (pixels: what is detected in the images).
        intrinsics: The camera's intrinsics file (pixels; None: from ``camera_info``, written
            beside the output as ``<out>.camera_info.yaml`` for ``calibrate --intrinsics``).
        camera_info: The ``CameraInfo`` topic (pixels, without ``intrinsics``).
    """

    plan: Path
    out: Path
    robot: str | Path
    frame: str | None = None
    offset: tuple[float, ...] | None = None
    observation: str = "target-in-camera"
    topics: tuple[str, ...] = ("/pose",)
    joint_states: str = "/joint_states"
    command: str = COMMAND_TOPIC
    repetitions: int = 5
    max_speed: float = 0.5
    min_duration: float = 0.5
    settle: SettleOptions = field(default_factory=SettleOptions)
    match: MatchOptions = field(default_factory=MatchOptions)
    resume: bool = False
    force: bool = False
    dry_run: bool = False
    check_collisions: bool = True
    seed: int = 0
    progress: bool = False
    domain_id: int | None = None
    target: Path | None = None
    intrinsics: Path | None = None
    camera_info: str = "/camera_info"

    def __post_init__(self) -> None:
        if self.observation not in KINDS:
            raise InvalidInput(
                f"unknown observation kind {self.observation!r}; valid: {', '.join(KINDS)}"
            )
        if self.observation == "pixels" and self.target is None:
            raise InvalidInput("--observation pixels needs --target (the target file)")
        if self.repetitions < 1:
            raise InvalidInput(f"--repetitions must be at least 1, got {self.repetitions}")
        if not self.topics:
            raise InvalidInput("at least one measurement topic is needed")
        if self.observation != "point-in-tracker" and len(self.topics) != 1:
            raise InvalidInput(
                f"{self.observation} takes one measurement topic, got {len(self.topics)}: "
                f"{', '.join(self.topics)} (several topics are for point-in-tracker markers)"
            )
        if not self.max_speed > 0:
            raise InvalidInput(f"--max-speed must be > 0 rad/s, got {self.max_speed}")
        if not self.min_duration >= 0:
            raise InvalidInput(f"--min-duration must be >= 0 s, got {self.min_duration}")


@dataclass(frozen=True)
class CaptureResult:
    """What a capture did.

    Attributes:
        out: The measurement file.
        motions: The motions, in order (the ones still to capture).
        written: Poses written by this run.
        resumed: Poses already in the file (``--resume``).
    """

    out: Path
    motions: tuple[Motion, ...]
    written: int
    resumed: int


def prepared(options: CaptureOptions) -> tuple[Robot, Plan, frozenset[int]]:
    """The robot, the plan and the poses already captured, everything checked before moving."""
    robot = load_robot(options.robot, options.frame, options.offset)
    plan = parse_plan_ids(read_text_file(options.plan, "plan file"), robot, str(options.plan))
    if options.check_collisions:
        from pinocal.plan.self_collision import SelfCollision

        checker = SelfCollision(robot, np.random.default_rng(options.seed))
        if not checker.n_geometries:
            log.warning("%s has no collision geometry: self-collision not checked", robot.name)
        check_collisions(plan, checker.free, str(options.plan))
    columns = header(robot.joint_names, options.observation)
    rows = rows_per_pose(options)
    if options.dry_run:
        done: frozenset[int] = frozenset()
        if options.resume and options.out.exists():
            done = prepare(options.out, columns, rows, True, False, rewrite=False)
        return robot, plan, done
    return robot, plan, prepare(options.out, columns, rows, options.resume, options.force)


def rows_per_pose(options: CaptureOptions) -> int | None:
    """Rows of a complete pose (None for pixels: one per detected point)."""
    return None if options.observation == "pixels" else options.repetitions * len(options.topics)


def camera_info_path(out: Path) -> Path:
    """Where the intrinsics heard on ``camera_info`` are written (pixels without a file)."""
    return out.with_name(out.name + ".camera_info.yaml")


def capture(options: CaptureOptions, link: Link | None = None) -> CaptureResult:
    """Run the capture (see the module docstring).

    Args:
        options: The options.
        link: The arm and sensors (default: ROS topics, through rclpy).

    Raises:
        InvalidInput: Before anything moves: the plan, the limits, self-collision, the output.
        CaptureFailed: The arm did not arrive, the joint states or a sensor stopped (the complete
            poses are in the file; ``--resume`` carries on).
        RosUnavailable: rclpy is not installed.
        KeyboardInterrupt: Ctrl-C (the complete poses are in the file).
    """
    robot, plan, done = prepared(options)
    if options.dry_run:
        start = angles_from_configuration(robot, plan.qs[:1])[0]
        planned = motions(robot, plan, start, options.max_speed, options.min_duration, done)
        return CaptureResult(options.out, tuple(planned), 0, len(done))
    if link is not None:
        return _run(link, robot, plan, done, options)
    from pinocal.ros.context import ros_context
    from pinocal.ros.link import RosLink

    with ros_context(options.domain_id) as context:
        ros = RosLink(
            context,
            robot.joint_names,
            options.observation,
            options.topics,
            options.joint_states,
            options.command,
            options.camera_info if options.intrinsics is None else None,
        )
        try:
            return _run(ros, robot, plan, done, options)
        finally:
            ros.close()


def _run(
    link: Link, robot: Robot, plan: Plan, done: frozenset[int], options: CaptureOptions
) -> CaptureResult:
    start = _current(link, options)
    planned = motions(robot, plan, start, options.max_speed, options.min_duration, done)
    loop = LoopOptions(options.repetitions, options.settle, options.match, _detector(link, options))
    with RowWriter(options.out, header(robot.joint_names, options.observation)) as writer:
        try:
            written = run_capture(link, robot, planned, loop, writer, options.progress)
        except (CaptureFailed, KeyboardInterrupt):
            log.info("%d poses written before the stop", writer.written)
            raise
    return CaptureResult(options.out, tuple(planned), written, len(done))


def _current(link: Link, options: CaptureOptions) -> np.ndarray:
    """The arm's joint values from ``/joint_states`` once every topic has been heard, or
    :class:`CaptureFailed` before anything moves (a silent driver or sensor)."""
    start, heard = link.now(), set[str]()
    while (
        link.history.latest() is None
        or len(heard) < len(options.topics)
        or _camera_info_pending(link, options)
    ):
        heard |= {m.topic for m in link.take()}
        if link.now() - start > max(options.match.timeout, DISCOVERY):
            if link.history.latest() is not None and len(heard) == len(options.topics):
                break  # no CameraInfo: the detector does without the image size (warned)
            if link.history.latest() is None:
                raise CaptureFailed(
                    f"{options.joint_states}: no message in {DISCOVERY:g} s; nothing moved: is "
                    "the driver running (same ROS_DOMAIN_ID), and does it publish the robot's "
                    "joints by name?"
                )
            silent = ", ".join(t for t in options.topics if t not in heard)
            raise CaptureFailed(
                f"{silent}: no message in {DISCOVERY:g} s; nothing moved: is the tracker or "
                "detector running, on this topic (PoseStamped, or PointStamped for markers)?"
            )
        link.spin(0.01)
    return link.history.latest()[1]  # type: ignore[index]


def _camera_info_pending(link: Link, options: CaptureOptions) -> bool:
    """Pixels without ``--intrinsics`` over a link that listens to ``camera_info``: none yet."""
    heard = getattr(link, "intrinsics", False)
    return options.observation == "pixels" and options.intrinsics is None and heard is None


def _detector(link: Link, options: CaptureOptions) -> ImageDetector | None:
    """The pixels kind's detector, its intrinsics from the file or the link's ``camera_info``
    (written beside the output); None for the other kinds."""
    if options.observation != "pixels" or options.target is None:
        return None
    from pinocal.vision.intrinsics import read_intrinsics, write_intrinsics
    from pinocal.vision.targets import read_target

    target = read_target(options.target)
    if options.intrinsics is not None:
        return ImageDetector(target, read_intrinsics(options.intrinsics))
    intrinsics = getattr(link, "intrinsics", None)
    if intrinsics is None:
        log.warning("no %s heard and no --intrinsics: image size not checked", options.camera_info)
    else:
        write_intrinsics(camera_info_path(options.out), intrinsics)
        log.info(
            "intrinsics of %s written to %s", options.camera_info, camera_info_path(options.out)
        )
    return ImageDetector(target, intrinsics)
