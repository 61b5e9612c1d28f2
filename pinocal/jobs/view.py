"""A Meshcat view of a ``demo`` or ``calibrate`` output folder (or a plan): the job behind
``pinocal view``.

:func:`view_job` builds the scene; :meth:`View.write` writes it as a self-contained offline page,
:meth:`View.serve` draws it on a live Meshcat server (the caller stops it with :meth:`View.stop`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from pinocal.io import speaks_python
from pinocal.jobs.base_options import OutputOptions
from pinocal.jobs.declare import option
from pinocal.jobs.keywords import normalise


@dataclass(frozen=True, kw_only=True)
class ViewOptions(OutputOptions):
    """The options of ``pinocal view``, each declared once as a field (:mod:`pinocal.jobs.declare`)
    by the name of its flag (``static`` is also ``--out``; ``folder`` is the positional argument;
    ``force`` replaces an existing ``static`` page).

    Not :class:`pinocal.report.viewer.ViewOptions`, how a scene is drawn: that one is made from
    ``error_scale`` here.
    """

    job: ClassVar[str] = "view"
    folder: Path = option("folder", help="folder with results.json or calibration.json")
    static: Path | None = option(
        "--static",
        "--out",
        default=None,
        metavar="FILE.html",
        help="write a self-contained offline page to FILE.html instead of serving (--out is the "
        "same option)",
    )
    case: str | None = option("--case", default=None, help="demo case to show (default: the last)")
    solver: str | None = option(
        "--solver", default=None, help="demo solver whose result is shown (default: lm)"
    )
    #: factor on the drawn position errors [m/m]
    error_scale: float = option(
        "--error-scale", default=50.0, help="factor on the drawn position errors (default 50)"
    )
    help_order: ClassVar[tuple[str, ...]] = ("folder", "static", "case", "solver", "error_scale")

    def __post_init__(self) -> None:
        normalise(self)


@dataclass(frozen=True)
class View:
    """A scene to show and how to draw it.

    Attributes:
        folder: The folder (or plan file) it shows.
        scene: What is drawn (:class:`pinocal.report.viewer.CalibrationScene`).
        drawing: How (:class:`pinocal.report.viewer.ViewOptions`).
    """

    folder: Path
    scene: Any
    drawing: Any

    @speaks_python
    def write(self, path: str | Path, force: bool = False) -> Path:
        """Write the scene as a self-contained HTML page ``path`` (replaced only with ``force``)."""
        from pinocal.io import check_outputs
        from pinocal.report import viewer

        check_outputs([Path(path)], force)
        return viewer.export_static(self.scene, path, self.drawing)

    def serve(self) -> Any:  # noqa: ANN401 - a meshcat.Visualizer
        """Start a Meshcat server on 127.0.0.1 and draw the scene; stop it with :meth:`stop`."""
        from pinocal.report import viewer

        return viewer.serve(self.scene, self.drawing)

    @staticmethod
    def stop(visualizer: Any) -> None:  # noqa: ANN401 - what :meth:`serve` returned
        """Terminate the server :meth:`serve` started."""
        from pinocal.report import viewer

        viewer.stop(visualizer)


@speaks_python
def view_job(args: ViewOptions) -> View:
    """``pinocal view``: load the folder's scene (``args``: its options); write nothing."""
    from pinocal.io import check_outputs
    from pinocal.report import viewer

    if args.static is not None:
        check_outputs([args.static], args.force)  # before the scene is built
    scene = viewer.load_scene(args.folder, args.case, args.solver)
    return View(args.folder, scene, viewer.ViewOptions(error_scale=args.error_scale))
