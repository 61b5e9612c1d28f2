"""The ``pinocal`` command line: thin subcommands over the library.

Exit codes: 0 success, 1 a calibration that did not converge or failed the goodness-of-fit test
(no corrected URDF written), 2 bad input or out of memory (message on stderr), 130 interrupted;
never a traceback on any of them.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from pinocal.cli.arguments import (
    Parser,
    add_force,
    add_out,
    add_quiet,
    add_seed,
    check_outputs,
    subcommands,
)
from pinocal.exceptions import PinocalError

log = logging.getLogger("pinocal")


def _demo(args: argparse.Namespace) -> int:
    from pinocal.io import check_output_dir, staged_output_dir, write_json_atomic, write_text_atomic
    from pinocal.report import html as report
    from pinocal.report import plots, viewer
    from pinocal.workflows import demo

    check_output_dir(args.out, args.force)  # fail before the work, not after
    results, runs = demo.run_demo(seed=args.seed, show_progress=not args.quiet)
    table = demo.format_table(results)
    with staged_output_dir(args.out, args.force) as staging:
        write_json_atomic(staging / "results.json", results)
        write_text_atomic(staging / "table.txt", table + "\n")
        plots.convergence(runs, staging / "convergence.png")
        plots.per_configuration(runs, "calibration", staging / "calibration_errors.png")
        plots.per_configuration(runs, "reference", staging / "reference_errors.png")
        aligned = staging / "reference_errors_aligned.png"
        plots.per_configuration(runs, "reference", aligned, "aligned")
        viewer.export_static(viewer.scene_from_demo(results), staging / "scene.html")
        report.write_demo_report(staging, results, runs, scene="scene.html")
    out = args.out
    if not args.quiet:
        for case in results["cases"]:
            print(
                f"{case['name']}: identified {len(case['identified'])} parameters; "
                f"unidentifiable: {', '.join(case['unidentifiable'])}"
            )
        print(table)
        print(f"wrote {out}/results.json, table.txt, plots, scene.html and report.html")
    return 0


def _view(args: argparse.Namespace) -> int:
    """Show a demo or calibrate folder in Meshcat: a static page, or a live server until Ctrl-C."""
    import signal
    import time

    from pinocal.report import viewer

    if args.static is not None:
        check_outputs([args.static], args.force)  # before the scene is built
    scene = viewer.load_scene(args.folder, args.case, args.solver)
    options = viewer.ViewOptions(error_scale=args.error_scale)
    if args.static is not None:
        path = viewer.export_static(scene, args.static, options)
        if not args.quiet:
            print(f"wrote {path}")
        return 0
    vis = viewer.serve(scene, options)
    if not args.quiet:
        print(f"Meshcat view of {args.folder}: {vis.url()} (Ctrl-C to stop)", flush=True)
    # A SIGTERM would otherwise leave meshcat's server running on its ports (STACK.md).
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        if not args.quiet:
            print(f"stopped the Meshcat view of {args.folder}", file=sys.stderr)
        return 130  # the shell's code for Ctrl-C, as every other subcommand
    finally:
        viewer.stop(vis)


def _add_view_parser(sub: argparse._SubParsersAction) -> None:
    view = sub.add_parser("view", help="Meshcat view of a demo or calibrate output folder")
    view.add_argument("folder", type=Path, help="folder with results.json or calibration.json")
    view.add_argument(
        "--static",
        "--out",
        dest="static",
        type=Path,
        metavar="FILE.html",
        help="write a self-contained offline page to FILE.html instead of serving (--out is the "
        "same option)",
    )
    view.add_argument("--case", help="demo case to show (default: the last)")
    view.add_argument("--solver", help="demo solver whose result is shown (default: lm)")
    view.add_argument(
        "--error-scale",
        type=float,
        default=50.0,
        help="factor on the drawn position errors (default 50)",
    )
    add_force(view)
    add_quiet(view)
    view.set_defaults(run=_view)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("pinocal")
    except PackageNotFoundError:
        return "unknown"


class _VersionAction(argparse.Action):
    """``--version``, reading the installed version only when asked (importlib.metadata costs
    ~50 ms, a fifth of ``pinocal --help``)."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: object) -> None:
        super().__init__(option_strings, dest, nargs=0, help="show the version and exit")

    def __call__(self, parser: argparse.ArgumentParser, *_: object) -> None:
        print(f"pinocal {_version()}")  # on stdout, as argparse's own version action
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = Parser(
        prog="pinocal",
        description="Geometric calibration of URDF robot arms from hand-eye camera measurements.",
        epilog="Exit codes: 0 success, 1 fit did not converge or failed the goodness-of-fit "
        "test, 2 bad input, 130 interrupted.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    parser.add_argument("--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="reproduce the paper on the embedded space arm")
    add_out(
        demo, "output folder (default pinocal-demo)", required=False, default=Path("pinocal-demo")
    )
    add_seed(demo, "the simulated errors, noise and configurations")
    add_force(demo)
    add_quiet(demo)
    demo.set_defaults(run=_demo)
    _add_view_parser(sub)
    from pinocal.cli import calibrate

    calibrate.add_parsers(sub)
    from pinocal.cli import plan

    plan.add_parser(sub)
    from pinocal.cli import detect

    detect.add_parser(sub)
    from pinocal.cli import compensate

    compensate.add_parser(sub)
    from pinocal.cli import ros

    ros.add_parser(sub)
    from pinocal.cli import example

    example.add_parser(sub)
    from pinocal.cli import check

    check.add_parser(sub)
    return parser


def _single_threaded_blas() -> None:
    """One BLAS thread unless the user chose otherwise (before numpy loads; the subcommands import
    it). pinocal's matrices are small (thousands of rows, tens of columns): threads only add
    hand-off cost, and on a busy machine OpenBLAS's spinning threads make a 2400 x 42 QR take
    1.7 s instead of 10 ms (measured on 2 shared cores, scripts/startup.py)."""
    for name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")


def _log_level(args: argparse.Namespace) -> int:
    """ERROR with --quiet (silent except errors), INFO with --verbose, else WARNING."""
    if getattr(args, "quiet", False):
        return logging.ERROR
    return logging.INFO if args.verbose else logging.WARNING


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (130 for Ctrl-C, during start-up too)."""
    try:
        _single_threaded_blas()
        parser = build_parser()
        args = parse_args(parser, argv)
    except KeyboardInterrupt:
        print("pinocal: interrupted; nothing was written", file=sys.stderr)
        return 130
    level = _log_level(args)
    handler = logging.StreamHandler()
    handler.setFormatter(_LogFormat(f"pinocal {args.command}"))
    logging.basicConfig(level=level, handlers=[handler])
    with _logging_at(level):
        for note in getattr(args, "_deprecated", ()):
            log.warning("%s", note)
        return _run(args)


class _LogFormat(logging.Formatter):
    """``pinocal calibrate: warning: ...``: the command and the level, as the error lines say
    them, and no internal module name."""

    def __init__(self, command: str):
        super().__init__()
        self.command = command

    def format(self, record: logging.LogRecord) -> str:
        line = f"{self.command}: {record.levelname.lower()}: {record.getMessage()}"
        return f"{line}\n{self.formatException(record.exc_info)}" if record.exc_info else line


def parse_args(parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> argparse.Namespace:
    """``parser.parse_args(argv)``, but an unknown option after the subcommand is reported with
    that subcommand's usage.

    argparse's subparsers collect the arguments they do not know and hand them back to the
    top-level parser, whose ``parse_args`` then fails with its own usage (``pinocal [-h] ...``),
    which does not show the options of the subcommand that was run.
    """
    args, extra = parser.parse_known_args(argv)
    if extra:
        given = list(sys.argv[1:] if argv is None else argv)
        # The top level takes no option values, so the first bare word is the subcommand.
        first = next((k for k, a in enumerate(given) if a == args.command), len(given))
        before = set(given[:first])
        if not any(a in before for a in extra):
            sub = subcommands(parser)[args.command]
            action = getattr(args, f"{args.command}_command", None)  # a group's (ros capture)
            sub = subcommands(sub).get(action, sub) if action else sub
            sub.error(f"unrecognized arguments: {' '.join(extra)}")
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    return args


def _run(args: argparse.Namespace) -> int:
    try:
        return int(args.run(args))
    except PinocalError as exc:
        print(f"pinocal {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            f"pinocal {args.command}: interrupted; no partial output was written", file=sys.stderr
        )
        return 130
    except MemoryError:
        print(
            f"pinocal {args.command}: error: out of memory; the problem is too large for this "
            "machine: use fewer configurations or the plate or adjacent formulation",
            file=sys.stderr,
        )
        return 2
    except OSError as exc:  # a file the command reads or writes (disk full, permissions)
        print(f"pinocal {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:
        if type(exc).__name__ != "LinAlgError":  # numpy's, without importing numpy here
            raise
        print(
            f"pinocal {args.command}: error: the fit failed: {exc} (the data cannot determine "
            "the unknowns)",
            file=sys.stderr,
        )
        return 1


@contextmanager
def _logging_at(level: int) -> Iterator[None]:
    """pinocal's and Python's warnings at ``level`` during one command (restored after it, for
    callers of main() such as tests): basicConfig does nothing once logging is configured."""
    loggers = [logging.getLogger(name) for name in ("pinocal", "py.warnings")]
    before = [logger.level for logger in loggers]
    logging.captureWarnings(True)
    for logger in loggers:
        logger.setLevel(level)
    try:
        yield
    finally:
        logging.captureWarnings(False)
        for logger, old in zip(loggers, before, strict=True):
            logger.setLevel(old)
