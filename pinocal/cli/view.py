"""The ``view`` subcommand: a Meshcat view of a demo or calibrate folder, a static page or a live
server until Ctrl-C.

The job is :func:`pinocal.jobs.view.view_job`; this parses the flags into its options, prints,
and keeps the server up.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pinocal.cli.arguments import add_force, add_quiet, options_of


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``view``."""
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
    view.set_defaults(run=run_view)


def run_view(args: argparse.Namespace) -> int:
    """Show a demo or calibrate folder in Meshcat: a static page, or a live server until Ctrl-C."""
    import signal
    import time

    from pinocal.jobs.view import ViewOptions, view_job

    view = view_job(options_of(args, ViewOptions))
    if args.static is not None:
        path = view.write(args.static, args.force)
        if not args.quiet:
            print(f"wrote {path}")
        return 0
    vis = view.serve()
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
        view.stop(vis)
