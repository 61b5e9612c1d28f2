"""A Meshcat view of a ``demo`` or ``calibrate`` output folder (or a plan): the job behind
``pinocal view``.

:func:`view_job` builds the scene; :meth:`View.write` writes it as a self-contained offline page,
:meth:`View.serve` draws it on a live Meshcat server (the caller stops it with :meth:`View.stop`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pinocal.jobs import coerce


@dataclass(frozen=True)
class ViewOptions:
    """The options of ``pinocal view``, by the names of its flags (``static`` is also ``--out``).

    Not :class:`pinocal.report.viewer.ViewOptions`, how a scene is drawn: that one is made from
    ``error_scale`` here.

    Attributes:
        folder: The folder with results.json (demo) or calibration.json (calibrate), or a plan's
            JSON file.
        static: Where to write a self-contained offline page; None: serve live.
        case: The demo case to show (None: the last).
        solver: The demo solver whose result is shown (None: lm).
        error_scale: Factor on the drawn position errors [m/m].
        force: Replace an existing ``static`` page.
        quiet: The command prints nothing but errors.
    """

    folder: Path
    static: Path | None = None
    case: str | None = None
    solver: str | None = None
    error_scale: float = 50.0
    force: bool = False
    quiet: bool = False

    def __post_init__(self) -> None:
        coerce.set_field(self, "folder", coerce.path(self.folder))
        coerce.set_field(self, "static", coerce.path(self.static))
        coerce.set_field(self, "error_scale", coerce.number("error_scale", self.error_scale))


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


def view_job(args: ViewOptions) -> View:
    """``pinocal view``: load the folder's scene (``args``: its options); write nothing."""
    from pinocal.io import check_outputs
    from pinocal.report import viewer

    if args.static is not None:
        check_outputs([args.static], args.force)  # before the scene is built
    scene = viewer.load_scene(args.folder, args.case, args.solver)
    return View(args.folder, scene, viewer.ViewOptions(error_scale=args.error_scale))
