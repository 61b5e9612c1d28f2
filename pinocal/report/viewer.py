"""Meshcat view of a calibration: the arm, the plate, the camera and the tool-frame errors.

The scene shows, in the robot base frame Σ0:

- the arm (the identified model if there is one) stepping through the calibration configurations
  as a Meshcat animation (open "Animations" in the page's controls and press play);
- the calibration plate with its 4 holes at its pose ``oMc``;
- a camera frustum and camera frame at every calibration configuration;
- at every reference configuration (or, without them, every calibration configuration) a sphere at
  the tool frame of each model (nominal red, identified blue, true green) and arrows from the
  reference model's tool position to each other's, scaled by ``ViewOptions.error_scale``.

A scene is built into any meshcat window. :class:`SceneRecorder` is a window that only records the
commands, so a self-contained static page is written without starting a server; :func:`serve`
starts Meshcat's server (on 127.0.0.1) for a live view. Meshcat is imported lazily.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.io import write_text_atomic
from pinocal.model.robot import Robot, camera_pose, load_robot
from pinocal.simulation.camera import Plate

log = logging.getLogger(__name__)

#: Model colours (0xRRGGBB) in the scene.
COLOURS = {"nominal": 0xD62728, "identified": 0x1F77B4, "true": 0x2CA02C}
#: Direction of the viewpoint from the scene centre, in units of the scene radius.
VIEW_DIRECTION = np.array([0.8, -1.4, 0.7])
#: Vertical field of view of meshcat's default perspective camera [deg].
CAMERA_FOV_DEG = 75.0
CSS_COLOURS = {"nominal": "#d62728", "identified": "#1f77b4", "true": "#2ca02c"}


@dataclass(frozen=True)
class ViewOptions:
    """How the scene is drawn.

    Attributes:
        error_scale: Factor applied to the position errors drawn as arrows [m/m].
        frustum_depth: Depth of the camera frustums [m].
        frustum_half_angle: Half opening angle of the frustums [rad].
        frame_duration: Time each calibration configuration is shown in the animation [s].
        hole_radius: Radius of the plate's holes [m].
        plate_thickness: Thickness of the plate [m].
    """

    error_scale: float = 50.0
    frustum_depth: float = 0.18
    frustum_half_angle: float = np.deg2rad(25.0)
    frame_duration: float = 1.0
    hole_radius: float = 0.025
    plate_thickness: float = 0.012


@dataclass(frozen=True)
class CalibrationScene:
    """What a view shows.

    Attributes:
        title: Page title.
        models: Robots by label (``nominal``, ``identified``, ``true``), same structure.
        calibration_qs: Calibration configurations, shape (N, nq) [rad or m].
        reference_qs: Reference configurations, shape (M, nq) (M may be 0).
        plate: Plate pose and holes.
    """

    title: str
    models: dict[str, Robot]
    calibration_qs: np.ndarray
    reference_qs: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    plate: Plate = field(default_factory=Plate)

    @property
    def arm(self) -> Robot:
        """The model that draws the arm: identified if present, else nominal."""
        return self.models.get("identified", self.models["nominal"])

    @property
    def error_qs(self) -> np.ndarray:
        """Where tool-frame errors are drawn: the reference configurations, else calibration."""
        return self.reference_qs if len(self.reference_qs) else self.calibration_qs


# --- loading a scene from an output folder ------------------------------------------------------


def plate_from_xyzquat(xyzquat: npt.ArrayLike) -> Plate:
    """A plate at pose (x, y, z, qx, qy, qz, qw) [m] in the base."""
    values = np.asarray(xyzquat, dtype=float)
    if values.shape != (7,):
        raise InvalidInput(f"plate_pose must be 7 numbers x,y,z,qx,qy,qz,qw; got {values}")
    return Plate(pin.XYZQUATToSE3(values))


def load_scene(folder: str | Path, case: str | None = None, solver: str | None = None):
    """The scene of a ``pinocal demo`` (results.json) or ``pinocal calibrate`` folder.

    Args:
        folder: Output folder.
        case: Demo case name (default: the last case).
        solver: Demo solver whose parameters are shown (default ``lm`` if present).

    Raises:
        InvalidInput: The folder has neither results.json nor calibration.json, or they lack
            the configurations.
    """
    folder = Path(folder)
    if (folder / "calibration.json").is_file():
        return scene_from_calibration(_read_json(folder / "calibration.json"))
    if (folder / "results.json").is_file():
        return scene_from_demo(_read_json(folder / "results.json"), case, solver)
    raise InvalidInput(f"{folder}: no calibration.json or results.json to view")


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise InvalidInput(f"{path}: not valid JSON ({exc})") from exc


def _pick(items: list[dict], name: str | None, kind: str) -> dict:
    names = [item["name"] for item in items]
    if name is None:
        return items[-1]
    if name not in names:
        raise InvalidName(kind, name, names)
    return items[names.index(name)]


def _require(record: dict, keys: tuple[str, ...], where: str) -> None:
    missing = [k for k in keys if k not in record]
    if missing:
        raise InvalidInput(
            f"{where} lacks {', '.join(missing)}; re-run the command with this pinocal version"
        )


def scene_from_demo(results: dict, case: str | None = None, solver: str | None = None):
    """Scene of one case of a demo's results.json (space arm, D-H error model, known truth)."""
    from pinocal.model.error_models import space_arm_error_model

    record = _pick(results["cases"], case, "case")
    _require(record, ("calibration_qs", "reference_qs", "plate_pose"), f"case {record['name']!r}")
    solvers = record["solvers"]
    solver = solver or ("lm" if "lm" in solvers else next(iter(solvers)))
    if solver not in solvers:
        raise InvalidName("solver", solver, solvers)
    model = space_arm_error_model()
    models = {
        "nominal": model.robot,
        "identified": model.apply(model.vector(solvers[solver]["parameters"])),
        "true": model.apply(model.vector(record["true_errors"])),
    }
    return CalibrationScene(
        f"pinocal demo: case {record['name']}, {solver}",
        models,
        np.asarray(record["calibration_qs"], dtype=float),
        np.asarray(record["reference_qs"], dtype=float),
        plate_from_xyzquat(record["plate_pose"]),
    )


def error_model_of(calibration: dict):
    """The error model named in a calibration.json record, on its robot."""
    from pinocal.model.error_models import GenericErrorModel, space_arm_error_model

    spec = calibration["robot"]
    robot = load_robot(spec.get("urdf") or spec["name"], spec.get("camera_frame"))
    if spec.get("camera_offset") is not None:
        robot = load_robot(
            spec.get("urdf") or spec["name"], spec.get("camera_frame"), spec["camera_offset"]
        )
    kind = calibration.get("error_model", "generic")
    if kind == "dh":
        return space_arm_error_model(robot)
    if kind == "generic":
        return GenericErrorModel(robot)
    raise InvalidName("error model", kind, ("generic", "dh"))


def scene_from_calibration(calibration: dict) -> CalibrationScene:
    """Scene of a ``pinocal calibrate`` calibration.json (truth shown only if recorded)."""
    _require(calibration, ("robot", "parameters", "calibration_qs"), "calibration.json")
    model = error_model_of(calibration)
    models = {
        "nominal": model.robot,
        "identified": model.apply(model.vector(calibration["parameters"])),
    }
    if calibration.get("true_parameters"):
        models["true"] = model.apply(model.vector(calibration["true_parameters"]))
    plate = calibration.get("plate_pose")
    qs = np.asarray(calibration["calibration_qs"], dtype=float)
    reference = np.asarray(calibration.get("reference_qs") or np.zeros((0, qs.shape[1])))
    return CalibrationScene(
        f"pinocal calibrate: {calibration['robot'].get('name', '')}",
        models,
        qs,
        reference,
        plate_from_xyzquat(plate) if plate is not None else _plate_in_view(model.robot, qs),
    )


def _plate_in_view(robot: Robot, qs: np.ndarray) -> Plate:
    """Without a plate estimate: a plate 0.6 m in front of the first camera pose."""
    oMt = camera_pose(robot, robot.model.createData(), qs[0])
    return Plate(oMt * pin.SE3(pin.rpy.rpyToMatrix(np.pi, 0, 0), np.array([0, 0, 0.6])))


# --- geometry -----------------------------------------------------------------------------------


def plate_mesh(plate: Plate, options: ViewOptions) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) [m] and faces (F, 3) of the plate with its holes, top face at z = 0."""
    import trimesh
    from shapely.geometry import Point, box

    half = plate.size / 2
    outline = box(-half, -half, half, half)
    for x, y, _ in plate.holes:
        outline = outline.difference(Point(x, y).buffer(options.hole_radius, 32))
    mesh = trimesh.creation.extrude_polygon(outline, options.plate_thickness)
    vertices = np.asarray(mesh.vertices) - [0.0, 0.0, options.plate_thickness]
    return vertices, np.asarray(mesh.faces)


def frustum_points(depth: float, half_angle: float) -> np.ndarray:
    """Line-segment end points (3, 16) of a camera frustum along +z of the camera [m]."""
    w = depth * np.tan(half_angle)
    corners = [np.array([sx * w, sy * w, depth]) for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
    segments = []
    for i, corner in enumerate(corners):
        segments += [np.zeros(3), corner, corner, corners[(i + 1) % 4]]
    return np.array(segments).T


def arrow_transform(start: npt.ArrayLike, end: npt.ArrayLike) -> np.ndarray | None:
    """4x4 pose of a unit-height cylinder (axis y) scaled to span start -> end, None if empty."""
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    d = end - start
    length = float(np.linalg.norm(d))
    if length < 1e-9:
        return None
    y = d / length
    helper = np.array([1.0, 0, 0]) if abs(y[0]) < 0.9 else np.array([0, 0, 1.0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y * length, np.cross(x, y)])
    T[:3, 3] = (start + end) / 2
    return T


def visual_model(robot: Robot) -> pin.GeometryModel:
    """The URDF's visual geometry attached to ``robot.model`` (meshes resolved by package://)."""
    if robot.urdf is None:
        raise InvalidInput(f"robot {robot.name!r} has no URDF: nothing to draw")
    dirs = [str(p) for p in Path(robot.urdf).resolve().parents]
    return pin.buildGeomFromUrdf(
        robot.model, str(robot.urdf), pin.GeometryType.VISUAL, package_dirs=dirs
    )


def joint_poses(robot: Robot, q: npt.ArrayLike) -> list[np.ndarray]:
    """Homogeneous poses oMi (4x4) [m] of joints 1..njoints-1 at q."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, np.asarray(q, dtype=float))
    return [data.oMi[j].homogeneous for j in range(1, robot.model.njoints)]


def tool_positions(robot: Robot, qs: npt.ArrayLike) -> np.ndarray:
    """Camera-frame positions [m] in the base at each configuration, shape (N, 3)."""
    data = robot.model.createData()
    return np.array([camera_pose(robot, data, q).translation for q in np.asarray(qs)])


# --- building the scene -------------------------------------------------------------------------


def build_scene(vis: Any, scene: CalibrationScene, options: ViewOptions = ViewOptions()) -> None:
    """Draw ``scene`` into a ``meshcat.Visualizer`` (server-backed or a :class:`SceneRecorder`)."""
    vis.delete()
    _draw_arm(vis["arm"], scene.arm, scene.calibration_qs, options)
    _draw_plate(vis["plate"], scene.plate, options)
    _draw_cameras(vis["calibration"], scene.arm, scene.calibration_qs, options)
    _draw_errors(vis["errors"], scene, options)
    _frame_view(vis, scene)


def _material(colour: int, opacity: float = 1.0) -> Any:
    import meshcat.geometry as mg

    return mg.MeshLambertMaterial(color=colour, opacity=opacity, transparent=opacity < 1)


def _draw_arm(vis: Any, robot: Robot, qs: np.ndarray, options: ViewOptions) -> None:
    """Each geometry under the node of its joint; joint nodes animated over the configurations."""
    import meshcat.animation
    from pinocchio.visualize import MeshcatVisualizer
    from pinocchio.visualize.meshcat_visualizer import applyScalingOnHomegeneousTransform

    geometry = visual_model(robot)
    loader = MeshcatVisualizer(robot.model, None, geometry)
    loader.viewer = vis
    for obj in geometry.geometryObjects:
        loader.viewerVisualGroupName = f"joint{obj.parentJoint}"
        loader.loadViewerGeometryObject(obj, pin.GeometryType.VISUAL)
        T = applyScalingOnHomegeneousTransform(obj.placement.homogeneous, obj.meshScale)
        vis[f"joint{obj.parentJoint}"][obj.name].set_transform(T)
    for j, T in enumerate(joint_poses(robot, qs[0]), start=1):
        vis[f"joint{j}"].set_transform(T)
    animation = meshcat.animation.Animation(default_framerate=1.0 / options.frame_duration)
    for k, q in enumerate(qs):
        with animation.at_frame(vis, k) as frame:
            for j, T in enumerate(joint_poses(robot, q), start=1):
                frame[f"joint{j}"].set_transform(T)
            frame["camera"].set_transform(
                camera_pose(robot, robot.model.createData(), q).homogeneous
            )
    _draw_camera(vis["camera"], options, 0xFF7F0E, 0.12)
    vis["camera"].set_transform(camera_pose(robot, robot.model.createData(), qs[0]).homogeneous)
    vis.set_animation(animation, play=False, repetitions=1000)


def _draw_camera(vis: Any, options: ViewOptions, colour: int, triad: float) -> None:
    import meshcat.geometry as mg

    points = frustum_points(options.frustum_depth, options.frustum_half_angle)
    vis["frustum"].set_object(
        mg.LineSegments(mg.PointsGeometry(points), mg.LineBasicMaterial(color=colour))
    )
    vis["frame"].set_object(mg.triad(triad))


def _draw_plate(vis: Any, plate: Plate, options: ViewOptions) -> None:
    import meshcat.geometry as mg

    vertices, faces = plate_mesh(plate, options)
    vis["board"].set_object(mg.TriangularMeshGeometry(vertices, faces), _material(0xE8D8A0))
    vis["frame"].set_object(mg.triad(0.15))
    vis.set_transform(plate.oMc.homogeneous)


def _draw_cameras(vis: Any, robot: Robot, qs: np.ndarray, options: ViewOptions) -> None:
    data = robot.model.createData()
    for k, q in enumerate(qs):
        _draw_camera(vis[f"config{k:03d}"], options, 0x9467BD, 0.05)
        vis[f"config{k:03d}"].set_transform(camera_pose(robot, data, q).homogeneous)


def _draw_errors(vis: Any, scene: CalibrationScene, options: ViewOptions) -> None:
    """Spheres at each model's tool position; scaled arrows from the reference model to the others.

    The reference is the true model when known (simulation), else the identified one, so the
    arrows show the remaining error (or, on real data, the correction the calibration made).
    """
    import meshcat.geometry as mg

    qs = scene.error_qs
    positions = {label: tool_positions(robot, qs) for label, robot in scene.models.items()}
    base = "true" if "true" in positions else "identified"
    for label, points in positions.items():
        node = vis[label]
        for k, p in enumerate(points):
            node[f"tool{k:03d}"].set_object(mg.Sphere(0.018), _material(COLOURS[label]))
            node[f"tool{k:03d}"].set_transform(pin.SE3(np.eye(3), p).homogeneous)
            if label == base:
                continue
            end = positions[base][k] + options.error_scale * (p - positions[base][k])
            T = arrow_transform(positions[base][k], end)
            if T is not None:
                node[f"arrow{k:03d}"].set_object(mg.Cylinder(1.0, 0.007), _material(COLOURS[label]))
                node[f"arrow{k:03d}"].set_transform(T)


def scene_bounds(scene: CalibrationScene) -> tuple[np.ndarray, float]:
    """Centre [m] and radius [m] of the base, the plate and the calibration camera poses."""
    points = [np.zeros(3), scene.plate.oMc.translation]
    points += list(tool_positions(scene.arm, scene.calibration_qs))
    points = np.array(points)
    low, high = points.min(axis=0), points.max(axis=0)
    return (low + high) / 2, float(np.linalg.norm(high - low) / 2) + 0.3


def _draw_floor(vis: Any, centre: np.ndarray, radius: float, cell: float = 0.25) -> None:
    """A square grid at z = 0 around the scene centre [m], and the base frame's axes."""
    import meshcat.geometry as mg

    half = cell * np.ceil(1.5 * radius / cell)
    ticks = np.arange(-half, half + cell / 2, cell)
    cx, cy = np.round(centre[:2] / cell) * cell
    points = []
    for t in ticks:
        points += [[cx + t, cy - half, 0], [cx + t, cy + half, 0]]
        points += [[cx - half, cy + t, 0], [cx + half, cy + t, 0]]
    geometry = mg.PointsGeometry(np.array(points).T)
    vis["grid"].set_object(mg.LineSegments(geometry, mg.LineBasicMaterial(color=0x9099A8)))
    vis["base"].set_object(mg.triad(0.3))


def camera_eye(radius: float) -> np.ndarray:
    """Viewpoint [m] relative to the scene centre: in front of the arm, right, above."""
    return radius * VIEW_DIRECTION


def _frame_view(vis: Any, scene: CalibrationScene) -> None:
    """Centre the scene at the origin (the orbit target) and set the camera back from it.

    Meshcat's orbit controls always look at the world origin, so the scene is shifted instead.
    The camera node lives in a y-up frame: world (x, y, z) is (x, z, -y) there.
    """
    centre, radius = scene_bounds(scene)
    vis["/meshcat"].set_transform(pin.SE3(np.eye(3), -centre).homogeneous)
    # meshcat's own grid and axes cannot be moved (a transform drops the grid's rotation): hide
    # them and draw a floor grid and base axes inside the shifted scene instead.
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    _draw_floor(vis["floor"], centre, radius)
    eye = camera_eye(radius)
    vis["/Cameras/default/rotated/<object>"].set_property("position", [eye[0], eye[2], -eye[1]])
    vis["/Background"].set_property("top_color", [0.93, 0.94, 0.96])
    vis["/Background"].set_property("bottom_color", [0.80, 0.82, 0.86])


# --- windows: static recording and live server --------------------------------------------------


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
    """HTML legend of the colours and scales of a scene."""
    spans = ", ".join(
        f'<span style="color:{CSS_COLOURS[label]}">&#9679; {label}</span>' for label in scene.models
    )
    base = "true" if "true" in scene.models else "identified"
    where = "reference" if len(scene.reference_qs) else "calibration"
    return (
        f"Tool frames at the {len(scene.error_qs)} {where} configurations: {spans}; "
        f"arrows: position error from the {base} model &times;{options.error_scale:g}. "
        f"Purple frustums: camera at the {len(scene.calibration_qs)} calibration "
        "configurations (Animations &rarr; play steps the arm through them). "
        "Plate with its 4 holes in beige."
    )


def export_static(
    scene: CalibrationScene, path: str | Path, options: ViewOptions = ViewOptions()
) -> Path:
    """Write the scene as a self-contained HTML page (no server is started)."""
    vis, recorder = recording_visualizer()
    build_scene(vis, scene, options)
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
