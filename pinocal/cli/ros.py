"""``pinocal ros capture | compensate | description``: the ROS 2 loop on a live arm.

Only parses flags into the jobs' options (:mod:`pinocal.ros.capture`,
:mod:`pinocal.ros.compensate_node`, :mod:`pinocal.ros.description`) and prints. Exit codes: 0
done, 1 the arm or a sensor failed during the capture (complete poses kept; ``--resume``), 2 bad
input or ROS not installed (the message says how to install it), 130 interrupted (complete poses
kept).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from pinocal.cli.arguments import add_force, add_out, add_quiet, add_robot_arguments, add_seed
from pinocal.cli.commands import help_of
from pinocal.ros import COMMAND_TOPIC

KINDS = ("target-in-camera", "tool-in-tracker", "point-in-tracker", "pixels")


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``ros`` and its subcommands."""
    ros = sub.add_parser(
        "ros",
        help=help_of("ros"),
        description="ROS 2 Jazzy nodes (install with: pip install 'pinocal[ros]').",
    )
    actions = ros.add_subparsers(dest="ros_command", required=True)
    _subcommand(
        actions,
        "capture",
        _capture_flags,
        run_capture,
        help="drive the arm through a plan and write the measurement file",
        description="Order the plan's poses for short motions from the current state, refuse "
        "any outside the limits or in self-collision, send each as a JointTrajectory, wait "
        "until /joint_states has settled, record the repetitions matched in time to the joint "
        "states, and append each pose's rows as soon as they are complete.",
    )
    _subcommand(
        actions,
        "compensate",
        _compensate_flags,
        run_compensate,
        help="republish JointTrajectory messages with every point compensated",
        description="Take JointTrajectory messages on --input and publish them on --output "
        "with every point compensated: for the joint compliance (default), or with --geometry "
        "also for the geometry (the commands with which the calibrated arm reaches the pose the "
        "nominal URDF gives; for planners that use the nominal URDF).",
    )
    _subcommand(
        actions,
        "description",
        _description_flags,
        run_description,
        help="publish the corrected URDF on /robot_description (transient local)",
    )


def _subcommand(
    actions: argparse._SubParsersAction,
    name: str,
    flags: Callable[[argparse.ArgumentParser], None],
    run: Callable[[argparse.Namespace], int],
    help: str,
    description: str | None = None,
) -> None:
    """Register ``pinocal ros NAME``: its own ``flags``, then ``--quiet``, which all take."""
    p = actions.add_parser(name, help=help, description=description)
    flags(p)
    add_quiet(p)
    p.set_defaults(run=run)


def _capture_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--plan", type=Path, required=True, help="plan file (pinocal plan's CSV)")
    add_out(p, "measurement file to write (what pinocal calibrate reads)")
    add_robot_arguments(p)
    p.add_argument("--observation", default="target-in-camera", choices=KINDS)
    p.add_argument(
        "--topic",
        dest="topics",
        action="append",
        metavar="TOPIC",
        help="measurement topic: geometry_msgs/PoseStamped (pose kinds), or PointStamped "
        "(point-in-tracker: repeat once per marker, marker id = its order), or sensor_msgs/Image "
        "(pixels) (default /pose)",
    )
    p.add_argument(
        "--target", type=Path, help="pixels: the target file detected in the images (JSON)"
    )
    p.add_argument(
        "--intrinsics",
        type=Path,
        help="pixels: the camera's intrinsics (camera_info YAML; default: heard on --camera-info "
        "and written to OUT.camera_info.yaml)",
    )
    p.add_argument(
        "--camera-info",
        default="/camera_info",
        help="pixels: CameraInfo topic, without --intrinsics (default /camera_info)",
    )
    p.add_argument("--joint-states", default="/joint_states", help="JointState topic")
    p.add_argument(
        "--command",
        dest="command_topic",  # args.command is the subcommand's name
        default=COMMAND_TOPIC,
        help=f"JointTrajectory topic of the controller (default {COMMAND_TOPIC})",
    )
    p.add_argument(
        "--repetitions", type=int, default=5, help="measurements per pose and topic (default 5)"
    )
    p.add_argument(
        "--max-speed", type=float, default=0.5, help="speed cap per joint [rad/s] (default 0.5)"
    )
    p.add_argument(
        "--min-duration", type=float, default=0.5, help="shortest motion [s] (default 0.5)"
    )
    p.add_argument(
        "--tolerance",
        type=float,
        default=1e-3,
        help="settled: every joint within this of the command [rad or m] (default 1e-3)",
    )
    p.add_argument(
        "--dwell", type=float, default=0.5, help="... for this long before measuring [s] (0.5)"
    )
    p.add_argument(
        "--settle-timeout",
        type=float,
        default=10.0,
        help="the arm has not arrived this long after the motion's duration [s] (default 10)",
    )
    p.add_argument(
        "--max-age",
        type=float,
        default=0.5,
        help="refuse a measurement received longer than this after its stamp [s] (0.5)",
    )
    p.add_argument(
        "--max-gap",
        type=float,
        default=0.05,
        help="refuse a measurement without joint states this close to its stamp [s] (0.05)",
    )
    p.add_argument(
        "--sensor-timeout",
        type=float,
        default=2.0,
        help="a sensor or /joint_states silent (or refused) this long has stopped [s] (2)",
    )
    p.add_argument("--resume", action="store_true", help="carry on an interrupted capture")
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="print the motions (from the plan's first pose) and exit; moves and writes nothing",
    )
    p.add_argument("--no-collision-check", action="store_true", help="do not check self-collision")
    add_seed(p, "the configurations that find links in contact by design (robots without SRDF)")
    add_force(p)


def _compensate_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--calibration", type=Path, required=True, help="pinocal calibrate folder")
    p.add_argument("--geometry", action="store_true", help="compensate the geometry too")
    p.add_argument(
        "--position-only",
        action="store_true",
        help="with --geometry: reach the nominal position alone (arms with fewer than 6 joints)",
    )
    p.add_argument("--input", default="/pinocal/joint_trajectory", help="planner's topic")
    p.add_argument(
        "--output",
        default=COMMAND_TOPIC,
        help="controller's topic",
    )


def _description_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("calibration", type=Path, help="pinocal calibrate folder")
    p.add_argument("--topic", default="/robot_description", help="(default /robot_description)")


def capture_options(args: argparse.Namespace):  # noqa: ANN201  (no import of the job for --help)
    """The job's options from the flags."""
    from pinocal.ros.capture import CaptureOptions
    from pinocal.ros.matching import MatchOptions
    from pinocal.ros.settle import SettleOptions

    return CaptureOptions(
        plan=args.plan,
        out=args.out,
        robot=args.robot or args.urdf,
        frame=args.camera_frame,
        offset=None if args.camera_offset is None else tuple(args.camera_offset),
        observation=args.observation,
        topics=tuple(args.topics or ("/pose",)),
        joint_states=args.joint_states,
        command=args.command_topic,
        repetitions=args.repetitions,
        max_speed=args.max_speed,
        min_duration=args.min_duration,
        settle=SettleOptions(args.tolerance, args.dwell, args.settle_timeout),
        match=MatchOptions(args.max_age, args.max_gap, args.sensor_timeout),
        resume=args.resume,
        force=args.force,
        dry_run=args.dry_run,
        check_collisions=not args.no_collision_check,
        seed=args.seed,
        progress=not args.quiet,
        target=args.target,
        intrinsics=args.intrinsics,
        camera_info=args.camera_info,
    )


def run_capture(args: argparse.Namespace) -> int:
    """Capture; on a stop, say what was kept and how to carry on."""
    from pinocal.model.robot import load_robot
    from pinocal.ros.capture import capture
    from pinocal.ros.capture_loop import CaptureFailed
    from pinocal.ros.plan_order import describe

    options = capture_options(args)
    try:
        result = capture(options)
    except CaptureFailed as exc:
        print(f"pinocal ros capture: error: {exc}", file=sys.stderr)
        print(_kept(options), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"pinocal ros capture: interrupted; {_kept(options)}", file=sys.stderr)
        return 130
    if options.dry_run:
        robot = load_robot(options.robot, options.frame, options.offset)
        print(describe(list(result.motions), robot))
        if result.resumed:
            print(f"{result.resumed} poses already in {result.out} (--resume): not visited")
    elif not args.quiet:
        print(
            f"captured {result.written} poses ({result.resumed} already in the file) "
            f"x {options.repetitions} repetitions; wrote {result.out}"
        )
    return 0


def _kept(options) -> str:  # noqa: ANN001
    from pinocal.model.robot import load_robot
    from pinocal.ros.capture import rows_per_pose
    from pinocal.ros.rows import header, prepare

    if not options.out.exists():
        return f"no pose was written to {options.out}"
    robot = load_robot(options.robot, options.frame, options.offset)
    columns = header(robot.joint_names, options.observation)
    done = prepare(options.out, columns, rows_per_pose(options), True, False, False)
    return (
        f"{len(done)} complete poses are in {options.out}; carry on with the same command and "
        "--resume"
    )


def run_compensate(args: argparse.Namespace) -> int:
    """Run the compensate node until Ctrl-C."""
    from pinocal.geometric_compensation import IkOptions
    from pinocal.ros.compensate_node import CompensateOptions, serve

    mode = "geometry" if args.geometry else "compliance"
    ik = IkOptions(position_only=args.position_only)
    options = CompensateOptions(args.calibration, mode, args.input, args.output, ik)
    line = f"compensating ({options.mode}) {options.input} -> {options.output} (Ctrl-C to stop)"
    return _until_interrupted(serve, options, None if args.quiet else line)


def run_description(args: argparse.Namespace) -> int:
    """Publish the corrected URDF until Ctrl-C."""
    from pinocal.ros.description import DescriptionOptions, corrected_urdf_text, serve

    options = DescriptionOptions(args.calibration, args.topic)
    path, _ = corrected_urdf_text(options.calibration)
    line = f"publishing {path} on {options.topic} (transient local; Ctrl-C to stop)"
    return _until_interrupted(serve, options, None if args.quiet else line)


def _until_interrupted(serve: Callable[..., None], options: object, line: str | None) -> int:
    """Run a node's ``serve(options, ready)`` until Ctrl-C (exit status 130); ``line`` is
    printed once the node is up (None: nothing)."""

    def ready(node) -> None:  # noqa: ANN001
        if line is not None:
            print(line, flush=True)

    try:
        serve(options, ready)
    except KeyboardInterrupt:
        return 130
    return 0
