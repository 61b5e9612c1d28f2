"""Windows: the recorder of a static page and its HTML, the legend, the live server."""

from __future__ import annotations

import logging
from html import escape as html_escape
from pathlib import Path
from typing import Any

from pinocal.io import write_text_atomic
from pinocal.observations.words import words
from pinocal.report.viewer.drawing import build_scene
from pinocal.report.viewer.geometry import colour_top, shown_configuration
from pinocal.report.viewer.scene import COLOURS, CSS_COLOURS, CalibrationScene, ViewOptions

log = logging.getLogger(__name__)


class SceneRecorder:
    """A meshcat window that keeps the scene tree, as the server does, without any server."""

    def __init__(self) -> None:
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()

    def send(self, command: Any) -> None:
        """Record one command (set_object, set_transform, set_property, set_animation, delete)."""
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        kind, packed = data["type"], umsgpack.packb(data)
        path = [part for part in data["path"].split("/") if part]
        if kind == "delete":
            if path:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed

    def commands(self) -> list[bytes]:
        """The packed commands that rebuild the scene, parents first."""
        from meshcat.servers.tree import walk

        out: list[bytes] = []
        for node in walk(self.tree):
            out += [node.object] if node.object is not None else []
            out += node.properties
            out += [node.transform] if node.transform is not None else []
            out += [node.animation] if node.animation is not None else []
        return out


def recording_visualizer() -> tuple[Any, SceneRecorder]:
    """A ``meshcat.Visualizer`` writing into a new :class:`SceneRecorder`."""
    import meshcat

    recorder = SceneRecorder()
    return meshcat.Visualizer(window=recorder), recorder


def static_html(recorder: SceneRecorder, title: str = "pinocal", legend: str = "") -> str:
    """A self-contained page (viewer JavaScript inlined) that replays the recorded scene offline."""
    import base64

    from meshcat.servers.zmqserver import VIEWER_ROOT

    script = (Path(VIEWER_ROOT) / "main.min.js").read_text()
    replay = "\n".join(
        f'viewer.handle_command_bytearray(b64("{base64.b64encode(c).decode()}"));'
        for c in recorder.commands()
    )
    return _PAGE.format(title=title, script=script, replay=replay, legend=legend)


_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#legend {{ position: fixed; left: 8px; bottom: 8px; padding: 6px 9px; font: 13px sans-serif;
  background: rgba(255, 255, 255, 0.85); border-radius: 4px; max-width: 46em; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="legend"><b>{title}</b><br>{legend}</div>
<script>{script}</script>
<script>
function b64(s) {{
  const raw = atob(s); const out = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) out[i] = raw.charCodeAt(i);
  return out;
}}
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{replay}
</script>
</body>
</html>
"""


def legend(scene: CalibrationScene, options: ViewOptions = ViewOptions()) -> str:
    """HTML legend of the colours, scales and toggles of a scene."""
    n = len(scene.calibration_qs)
    what = "planned" if scene.plan else "calibration"
    w = words(scene.observation)
    sensor = "tracker (grey bar, view cone)" if scene.tracker is not None else "target (beige)"
    sensor += f"; the {w.measured_frame}: {'a camera' if w.sensor == 'camera' else 'a triad'}"
    lines = [
        f"Arm at {what} configuration {shown_configuration(scene, options) + 1} of {n} "
        f"(Animations &rarr; play steps through them{'' if scene.plan else ', with the arrows'}); "
        f"{sensor}.",
    ]
    if scene.plan:
        lines.append(
            f"Measured frame at every planned configuration, joined in visiting order "
            f"(scene tree: <i>all_configurations</i>). {scene.note}"
        )
        return "<br>".join(lines)
    swatch = _swatches(scene)
    if scene.base == "true":
        truth = (
            "the truth expressed in the identifiable parameters (aligned view: the base offset "
            "and other combinations no calibration can see are left out)"
            if scene.view == "aligned"
            else "the raw truth (absolute view)"
        )
        lines.append(
            f"Arrows &times;{options.error_scale:g}: {w.measured_frame} position error of "
            f"{swatch['nominal']} and {swatch['identified']} from {swatch['true']}, {truth}."
        )
        top = colour_top(scene, options)
        lines.append(
            f"Tick <i>all_configurations</i> in the scene tree: every configuration at once, "
            f"spheres coloured by the identified model's error (green 0 &rarr; red &ge; "
            f"{top * 1e3:.3g} mm)."
        )
    else:
        lines.append(
            f"No truth: arrows &times;{options.error_scale:g} show the correction, from the "
            f"{swatch['identified']} to the {swatch['nominal']} model. "
            "Tick <i>all_configurations</i> in the scene tree for every configuration."
        )
    if len(scene.markers):
        lines.append(f"Orange spheres: the {len(scene.markers)} markers on the {w.measured_frame}.")
    if scene.bent:  # a calibration with joint compliance
        lines.append(
            f"{html_escape(scene.note)}: at the joint readings q, the arm is drawn at "
            "q + c &middot; &tau;<sub>g</sub>(q)."
        )
    return "<br>".join(lines)


def _swatches(scene: CalibrationScene) -> dict[str, str]:
    names = {"nominal": "nominal", "identified": "identified", "true": "true"}
    return {
        label: f'<span style="color:{CSS_COLOURS[label]}">&#9679; {names[label]}</span>'
        for label in COLOURS
    }


def export_static(
    scene: CalibrationScene,
    path: str | Path,
    options: ViewOptions = ViewOptions(),
    show: tuple[str, ...] = (),
) -> Path:
    """Write the scene as a self-contained HTML page (no server is started).

    Args:
        show: Top-level nodes hidden by default to show (e.g. ``all_configurations``).
    """
    vis, recorder = recording_visualizer()
    build_scene(vis, scene, options)
    for node in show:
        vis[node].set_property("visible", True)
    return write_text_atomic(path, static_html(recorder, scene.title, legend(scene, options)))


def serve(scene: CalibrationScene, options: ViewOptions = ViewOptions()) -> Any:
    """Start a Meshcat server on 127.0.0.1, draw the scene, return the visualizer.

    The caller owns the server: stop it with :func:`stop`.
    """
    import meshcat

    vis = meshcat.Visualizer(zmq_url=None)
    build_scene(vis, scene, options)
    return vis


def stop(vis: Any) -> None:
    """Terminate the server process a :func:`serve` visualizer started."""
    proc = getattr(vis.window, "server_proc", None)
    if proc is not None:
        proc.terminate()
        proc.wait(timeout=10)
