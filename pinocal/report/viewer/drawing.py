"""Building a scene into a meshcat window: the arm, the sensor, the fixed frame, the errors."""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.report.viewer.geometry import (
    MeshPartGeometry,
    _y_towards,
    board_poses,
    colour_top,
    error_colour,
    error_vectors,
    frustum_points,
    has_mesh_file,
    joint_poses,
    mesh_parts,
    plate_mesh,
    shown_configuration,
    tool_poses,
    tool_positions,
    visual_model,
)
from pinocal.report.viewer.scene import (
    CAMERA_COLOUR,
    COLOURS,
    MARKER_COLOUR,
    TRACKER_COLOUR,
    VIEW_DIRECTION,
    CalibrationScene,
    ViewOptions,
)
from pinocal.simulation.camera import Plate

log = logging.getLogger(__name__)


def build_scene(vis: Any, scene: CalibrationScene, options: ViewOptions = ViewOptions()) -> None:
    """Draw ``scene`` into a ``meshcat.Visualizer`` (server-backed or a :class:`SceneRecorder`).

    Nodes: ``arm`` (animated, with ``arm/sensor``: camera or triad and markers), ``plate`` or
    ``tracker``, ``errors`` (the animated arrows of the configuration shown; not for a plan),
    ``all_configurations`` (hidden, except for a plan) and ``reference_configurations`` (hidden,
    when there are reference configurations), ``floor``.
    """
    import meshcat.animation

    vis.delete()
    animation = meshcat.animation.Animation(default_framerate=1.0 / options.frame_duration)
    _draw_arm(vis["arm"], animation, scene, options)
    if scene.tracker is not None:
        _draw_tracker(vis["tracker"], scene.tracker, options)
    elif scene.arm.target_frame is None:  # a board in the hand is drawn with the arm
        _draw_plate(vis["plate"], scene.plate, options)
    top = 0.0 if scene.plan else colour_top(scene, options)
    if not scene.plan:
        _draw_current_errors(vis["errors"], animation, scene, options)
    every = vis["all_configurations"]
    _draw_every_configuration(every, scene, scene.calibration_qs, options, top)
    every.set_property("visible", scene.plan)
    if len(scene.reference_qs):
        reference = vis["reference_configurations"]
        _draw_error_markers(reference, scene, scene.reference_qs, options, top)
        reference.set_property("visible", False)
    _frame_view(vis, scene, options)
    vis["arm"].set_animation(animation, play=False, repetitions=1000)


def _material(colour: int, opacity: float = 1.0) -> Any:
    import meshcat.geometry as mg

    return mg.MeshLambertMaterial(color=colour, opacity=opacity, transparent=opacity < 1)


def _draw_arm(vis: Any, animation: Any, scene: CalibrationScene, options: ViewOptions) -> None:
    """Each geometry under the node of its joint; joint nodes animated over the configurations."""
    from pinocchio.visualize import MeshcatVisualizer
    from pinocchio.visualize.meshcat_visualizer import applyScalingOnHomegeneousTransform

    robot, qs = scene.arm, scene.seen(scene.arm_label, scene.calibration_qs)
    geometry = visual_model(robot)
    loader = MeshcatVisualizer(robot.model, None, geometry)
    loader.viewer = vis
    for obj in geometry.geometryObjects:
        node = vis[f"joint{obj.parentJoint}"][obj.name]
        if not _draw_mesh_file(node, obj):  # primitives, and files trimesh cannot read
            loader.viewerVisualGroupName = f"joint{obj.parentJoint}"
            loader.loadViewerGeometryObject(obj, pin.GeometryType.VISUAL)
        T = applyScalingOnHomegeneousTransform(obj.placement.homogeneous, obj.meshScale)
        node.set_transform(T)
    shown = shown_configuration(scene, options)
    for j, T in enumerate(joint_poses(robot, qs[shown]), start=1):
        vis[f"joint{j}"].set_transform(T)
    poses = tool_poses(robot, qs)
    boards = board_poses(robot, scene.plate, qs)  # a board in the hand moves with it
    for k, q in enumerate(qs):
        with animation.at_frame(vis, k) as frame:
            for j, T in enumerate(joint_poses(robot, q), start=1):
                frame[f"joint{j}"].set_transform(T)
            frame["sensor"].set_transform(poses[k])
            if boards is not None:
                frame["board"].set_transform(boards[k])
    _draw_sensor(vis["sensor"], scene, options, 0xFF7F0E, 0.1)
    vis["sensor"].set_transform(poses[shown])
    if boards is not None:
        _draw_plate(vis["board"], Plate(pin.SE3(boards[shown])), options)


def _draw_mesh_file(node: Any, obj: Any) -> bool:
    """Draw a geometry object's mesh file as one mesh per material under ``node``.

    The URDF's own colour, when it gives one, paints every part. False (nothing drawn) when the
    object has no mesh file :func:`mesh_parts` reads.
    """
    import meshcat.geometry as mg

    if not has_mesh_file(obj):
        return False
    try:
        parts = mesh_parts(str(obj.meshPath))
    except InvalidInput as exc:
        log.warning("%s: drawn by meshcat's own loader (%s)", obj.name, exc)
        return False
    for i, part in enumerate(parts):
        colour, opacity = part.colour, part.opacity
        if obj.overrideMaterial:
            rgba = np.asarray(obj.meshColor, dtype=float)
            colour = (int(255 * rgba[0]) << 16) | (int(255 * rgba[1]) << 8) | int(255 * rgba[2])
            opacity = float(rgba[3])
        material = mg.MeshPhongMaterial(
            color=colour,
            opacity=opacity,
            transparent=opacity < 1,
            shininess=30,
            flatShading=part.normals is None,
        )
        node[f"part{i}"].set_object(mg.Mesh(MeshPartGeometry(part), material))
    return True


def _draw_sensor(
    vis: Any,
    scene: CalibrationScene,
    options: ViewOptions,
    colour: int,
    triad: float,
    body: bool = True,
) -> None:
    """The measured frame: a camera (frustum, and body) for camera kinds, a triad; markers."""
    import meshcat.geometry as mg

    vis["frame"].set_object(mg.triad(triad))
    if scene.tracker is None:
        _draw_camera(vis, options, colour, body)
    for i, p in enumerate(scene.markers):
        vis[f"marker{i}"].set_object(mg.Sphere(options.marker_radius), _material(MARKER_COLOUR))
        vis[f"marker{i}"].set_transform(pin.SE3(np.eye(3), p).homogeneous)


def _draw_camera(vis: Any, options: ViewOptions, colour: int, body: bool = True) -> None:
    """A camera to scale: a body box behind the optical centre and a view frustum along +z."""
    import meshcat.geometry as mg

    points = frustum_points(options.frustum_depth, options.frustum_half_angle)
    vis["frustum"].set_object(
        mg.LineSegments(mg.PointsGeometry(points), mg.LineBasicMaterial(color=colour))
    )
    if not body:
        return
    width, height, depth = options.camera_size
    # see-through: arrows that start at the optical centre may run inside the body
    vis["body"].set_object(mg.Box([width, height, depth]), _material(0x3A3F47, 0.55))
    vis["body"].set_transform(pin.SE3(np.eye(3), np.array([0, 0, -depth / 2])).homogeneous)


def _draw_plate(vis: Any, plate: Plate, options: ViewOptions) -> None:
    import meshcat.geometry as mg

    vertices, faces = plate_mesh(plate, options)
    vis["board"].set_object(mg.TriangularMeshGeometry(vertices, faces), _material(0xE8D8A0))
    vis["frame"].set_object(mg.triad(0.15))
    vis.set_transform(plate.oMc.homogeneous)


def _draw_tracker(vis: Any, oMw: pin.SE3, options: ViewOptions) -> None:
    """The tracker: a bar (long along its x) behind its origin, its triad, a view cone along z."""
    import meshcat.geometry as mg

    length, height, depth = options.tracker_size
    vis["body"].set_object(mg.Box([length, height, depth]), _material(TRACKER_COLOUR))
    vis["body"].set_transform(pin.SE3(np.eye(3), np.array([0, 0, -depth / 2])).homogeneous)
    vis["frame"].set_object(mg.triad(0.25))
    cone_depth, half_angle = options.tracker_cone
    points = frustum_points(cone_depth, half_angle)
    vis["cone"].set_object(
        mg.LineSegments(mg.PointsGeometry(points), mg.LineBasicMaterial(color=TRACKER_COLOUR))
    )
    vis.set_transform(oMw.homogeneous)


def _draw_current_errors(
    vis: Any, animation: Any, scene: CalibrationScene, options: ViewOptions
) -> None:
    """At the configuration the arm shows: a sphere at the base model's measured frame and an
    arrow to each other model's, scaled, animated with the arm.

    An arrow is a group at its start, turned so that its y axis points along the error, holding
    a unit shaft scaled to the arrow's length and a cone head at its end.
    """
    import meshcat.geometry as mg

    qs = scene.calibration_qs
    start = tool_positions(scene.models[scene.base], scene.seen(scene.base, qs))
    vis["base"].set_object(mg.Sphere(0.012), _material(COLOURS[scene.base]))
    head = 0.03
    for label, errors in error_vectors(scene, qs).items():
        node = vis[label]
        node["shaft"].set_object(mg.Cylinder(1.0, 0.005), _material(COLOURS[label]))
        node["head"].set_object(
            mg.Cylinder(head, radiusTop=0.0, radiusBottom=0.012), _material(COLOURS[label])
        )
        for k, error in enumerate(errors):
            parts = _arrow_parts(start[k], options.error_scale * error, head)
            with animation.at_frame(vis, k) as frame:
                for part, (T, scale) in parts.items():
                    track = frame[label] if part == "group" else frame[f"{label}/{part}"]
                    track.set_transform(T)
                    track.set_property("scale", "vector3", list(scale))
            if k == shown_configuration(scene, options):
                for part, (T, scale) in parts.items():
                    target = node if part == "group" else node[part]
                    target.set_transform(T @ np.diag([*scale, 1.0]))
    for k, p in enumerate(start):
        with animation.at_frame(vis, k) as frame:
            frame["base"].set_transform(pin.SE3(np.eye(3), p).homogeneous)
    shown = shown_configuration(scene, options)
    vis["base"].set_transform(pin.SE3(np.eye(3), start[shown]).homogeneous)


def _arrow_parts(
    start: npt.ArrayLike, vector: npt.ArrayLike, head: float
) -> dict[str, tuple[np.ndarray, tuple[float, float, float]]]:
    """(pose 4x4, scale) of an arrow's group, shaft and head (a cone of height ``head``) [m].

    The group sits at ``start`` with its y axis along ``vector``; the shaft (a unit cylinder)
    spans 0 .. length - h along y and the head, scaled to h = min(head, 0.4 length), the rest.
    """
    start, vector = np.asarray(start, dtype=float), np.asarray(vector, dtype=float)
    length = float(np.linalg.norm(vector))
    R = _y_towards(vector / length) if length > 1e-12 else np.eye(3)
    tip = max(min(head, 0.4 * length), 1e-9)
    shaft = max(length - tip, 1e-9)
    s = tip / head
    return {
        "group": (pin.SE3(R, start).homogeneous, (1.0, 1.0, 1.0)),
        "shaft": (pin.SE3(np.eye(3), np.array([0, shaft / 2, 0])).homogeneous, (1.0, shaft, 1.0)),
        "head": (pin.SE3(np.eye(3), np.array([0, length - tip / 2, 0])).homogeneous, (s, s, s)),
    }


def _draw_every_configuration(
    vis: Any, scene: CalibrationScene, qs: np.ndarray, options: ViewOptions, top: float
) -> None:
    """The measured frame (camera or triad, markers) at every configuration, error markers, and
    for a plan the tour joining the configurations in visiting order."""
    import meshcat.geometry as mg

    for k, T in enumerate(tool_poses(scene.arm, scene.seen(scene.arm_label, qs))):
        node = vis[f"config{k:03d}"]
        _draw_sensor(node, scene, options, CAMERA_COLOUR, 0.05, body=False)
        node.set_transform(T)
    if scene.plan:
        points = tool_positions(scene.arm, qs)
        segments = np.repeat(points, 2, axis=0)[1:-1].T
        vis["tour"].set_object(
            mg.LineSegments(mg.PointsGeometry(segments), mg.LineBasicMaterial(color=0x8A8F99))
        )
    elif top > 0:
        _draw_error_markers(vis["errors"], scene, qs, options, top)


def _draw_error_markers(
    vis: Any, scene: CalibrationScene, qs: np.ndarray, options: ViewOptions, top: float
) -> None:
    """At each configuration a sphere at the identified measured frame, coloured by its error."""
    import meshcat.geometry as mg

    if top <= 0 or "identified" not in scene.models:
        return
    positions = tool_positions(scene.models["identified"], scene.seen("identified", qs))
    errors = np.linalg.norm(error_vectors(scene, qs)["identified"], axis=1)
    for k, (p, e) in enumerate(zip(positions, errors, strict=True)):
        vis[f"error{k:03d}"].set_object(mg.Sphere(0.02), _material(error_colour(e, top)))
        vis[f"error{k:03d}"].set_transform(pin.SE3(np.eye(3), p).homogeneous)


def scene_bounds(scene: CalibrationScene) -> tuple[np.ndarray, float]:
    """Centre [m] and radius [m] of the base, the fixed frame and the measured-frame poses."""
    listed = [np.zeros(3), scene.fixed_frame.translation]
    listed += list(tool_positions(scene.arm, scene.calibration_qs))
    points = np.array(listed)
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


def camera_eye(radius: float, distance: float = ViewOptions.view_distance) -> np.ndarray:
    """Viewpoint [m] relative to the scene centre: in front of the arm, right, above.

    Args:
        radius: Scene radius [m].
        distance: Distance from the centre [scene radii].
    """
    return radius * distance * VIEW_DIRECTION / np.linalg.norm(VIEW_DIRECTION)


def _frame_view(vis: Any, scene: CalibrationScene, options: ViewOptions) -> None:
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
    eye = camera_eye(radius, options.view_distance)
    vis["/Cameras/default/rotated/<object>"].set_property("position", [eye[0], eye[2], -eye[1]])
    vis["/Background"].set_property("top_color", [0.93, 0.94, 0.96])
    vis["/Background"].set_property("bottom_color", [0.80, 0.82, 0.86])
