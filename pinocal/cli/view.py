"""The ``view`` subcommand: a Meshcat view of a demo or calibrate folder, a static page or a live
server until Ctrl-C.

The job is :func:`pinocal.jobs.view.view_job`; its options are the fields of
:class:`pinocal.jobs.view.ViewOptions`, from which the parser is built. This prints and keeps the
server up.
"""

from __future__ import annotations

import argparse
import sys

from pinocal.cli.commands import help_of
from pinocal.cli.table import add_options, values
from pinocal.jobs.view import ViewOptions


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``view``, its options from the fields of its options dataclass."""
    view = sub.add_parser("view", help=help_of("view"))
    add_options(view, ViewOptions)
    view.set_defaults(run=run_view)


def run_view(args: argparse.Namespace) -> int:
    """Show a demo or calibrate folder in Meshcat: a static page, or a live server until Ctrl-C."""
    import signal
    import time

    from pinocal.io import check_outputs
    from pinocal.jobs.view import view_job

    options = ViewOptions(**values(args, ViewOptions))
    if options.static is not None:  # in the command's words, before the scene is built
        check_outputs([options.static], args.force)
    view = view_job(options)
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
