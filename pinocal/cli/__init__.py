"""The ``pinocal`` command line: thin subcommands over the library.

Exit codes: 0 success, 1 a calibration that did not converge or failed the goodness-of-fit test
(no corrected URDF written), 2 bad input or out of memory (message on stderr), 130 interrupted;
never a traceback on any of them.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import logging
import os
import sys
from collections.abc import Collection, Iterator, Sequence

from pinocal.cli.arguments import Parser, subcommands
from pinocal.cli.commands import COMMANDS, command_in
from pinocal.exceptions import PinocalError

log = logging.getLogger("pinocal")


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


def build_parser(full: Collection[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser of every subcommand.

    Args:
        full: The subcommands built in full (their flags, description and job; None: all). The
            others get their name and help line only (:data:`pinocal.cli.commands.COMMANDS`),
            which is all that ``pinocal --help`` and argparse's errors of the top level show, and
            import none of their modules.
    """
    parser = Parser(
        prog="pinocal",
        description="Geometric calibration of URDF robot arms from hand-eye camera measurements.",
        epilog="Exit codes: 0 success, 1 fit did not converge or failed the goodness-of-fit "
        "test, 2 bad input, 130 interrupted.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    parser.add_argument("--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module, register, line) in COMMANDS.items():
        if full is not None and name not in full:
            sub.add_parser(name, help=line)
            continue
        add = getattr(importlib.import_module(f"pinocal.cli.{module}"), register)
        if name == "example":  # its calibrations run in this process, by this module's function
            add(sub, calibrate_in_process)
        else:
            add(sub)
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
        given = list(sys.argv[1:] if argv is None else argv)
        command = command_in(given)
        parser = build_parser(full=() if command is None else (command,))  # its modules only
        args = parse_args(parser, given)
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


@contextlib.contextmanager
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


def calibrate_in_process(argv: Sequence[str]) -> tuple[int, str]:
    """``pinocal calibrate argv`` in this process: its exit status and all it printed or logged.

    What ``pinocal example`` runs its calibrations with (:data:`pinocal.examples.talos.Calibrate`);
    here, beside :func:`main`, so that ``pinocal.cli.example`` does not import this module back.
    """
    buffer = io.StringIO()
    handler = logging.StreamHandler(buffer)
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    loggers = [logging.getLogger(name) for name in ("pinocal", "py.warnings")]
    propagate = [logger.propagate for logger in loggers]
    root, guard = logging.getLogger(), logging.NullHandler()
    root.addHandler(guard)  # main's basicConfig must not bind the root logger to the buffer
    for logger in loggers:
        logger.addHandler(handler)
        logger.propagate = False
    try:
        with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(buffer):
            code = main(["calibrate", *argv])
    finally:
        root.removeHandler(guard)
        for logger, before in zip(loggers, propagate, strict=True):
            logger.removeHandler(handler)
            logger.propagate = before
    return code, buffer.getvalue()
