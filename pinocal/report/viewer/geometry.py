"""The scene's geometry: plate, frustum and arrow shapes, the arm's meshes, poses and errors."""

from __future__ import annotations

import functools
import logging
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.model.robot import Robot, camera_in_base, target_in_base
from pinocal.report.viewer.scene import CalibrationScene, ViewOptions
from pinocal.simulation.camera import Plate

log = logging.getLogger(__name__)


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
    R = _y_towards(d / length)
    T = np.eye(4)
    T[:3, :3] = R @ np.diag([1.0, length, 1.0])
    T[:3, 3] = (start + end) / 2
    return T


def _y_towards(direction: np.ndarray) -> np.ndarray:
    """A rotation whose y axis is the unit vector ``direction``."""
    y = direction
    helper = np.array([1.0, 0, 0]) if abs(y[0]) < 0.9 else np.array([0, 0, 1.0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    return np.column_stack([x, y, np.cross(x, y)])


def error_colour(error: float, top: float) -> int:
    """0xRRGGBB of an error [m] on a green (0) → yellow → red (>= top) scale."""
    t = float(np.clip(error / top, 0.0, 1.0)) if top > 0 else 1.0
    red = min(1.0, 2 * t)
    green = min(1.0, 2 * (1 - t))
    return (int(255 * red) << 16) | (int(200 * green) << 8) | 0x20


def nice_ceiling(value: float) -> float:
    """The smallest of 1, 2, 5 × 10^k that is >= value (> 0)."""
    if value <= 0:
        return 1e-3
    exponent = np.floor(np.log10(value))
    for mantissa in (1.0, 2.0, 5.0, 10.0):
        if mantissa * 10**exponent >= value * (1 - 1e-12):
            return float(mantissa * 10**exponent)
    return float(10 ** (exponent + 1))


def visual_model(robot: Robot) -> pin.GeometryModel:
    """The URDF's visual geometry attached to ``robot.model`` (meshes resolved by package://)."""
    if robot.urdf is None:
        raise InvalidInput(f"robot {robot.name!r} has no URDF: nothing to draw")
    dirs = [str(p) for p in Path(robot.urdf).resolve().parents]
    return pin.buildGeomFromUrdf(
        robot.model, str(robot.urdf), pin.GeometryType.VISUAL, package_dirs=dirs
    )


#: Mesh files read with trimesh and sent as binary meshes, one per material.
MESH_SUFFIXES = (".dae", ".stl", ".obj", ".ply", ".glb", ".gltf", ".off")


@dataclass(frozen=True)
class MeshPart:
    """The triangles of one material of a mesh file, as they are sent to the viewer.

    Attributes:
        vertices: Vertex positions (V, 3), float32, in the file's units (placement and
            ``meshScale`` are applied by the node's transform).
        normals: Unit vertex normals (V, 3) × 127, int8 (a normalised attribute), or None for a
            faceted part (the file gives each triangle its own normal): it is drawn with flat
            shading, and its vertices are shared between triangles.
        faces: Vertex indices (F, 3), uint16 when V < 65536, else uint32.
        colour: Material colour 0xRRGGBB.
        opacity: Material opacity in [0, 1].
    """

    vertices: np.ndarray
    normals: np.ndarray | None
    faces: np.ndarray
    colour: int
    opacity: float


@functools.lru_cache(maxsize=128)
def mesh_parts(path: str) -> tuple[MeshPart, ...]:
    """The meshes of a file (Collada, STL, OBJ, ...), one :class:`MeshPart` per material.

    The file's scene graph is flattened (each sub-mesh moved by its node's transform, as the
    viewer's own loader and Pinocchio's do), then the sub-meshes of one colour are joined, so a
    Collada file with a housing of a second material gives two parts and both are drawn.

    Raises:
        InvalidInput: trimesh cannot read the file or it holds no triangles.
    """
    import trimesh

    try:
        loaded: Any = trimesh.load(path, force="scene", process=False)
    except Exception as exc:  # trimesh raises many kinds (ValueError, KeyError, XML errors)
        raise InvalidInput(f"{path}: not a mesh trimesh can read ({exc})") from exc
    groups: dict[tuple[int, float], list[Any]] = {}
    for mesh in loaded.dump(concatenate=False):
        if isinstance(mesh, trimesh.Trimesh) and len(mesh.faces):
            groups.setdefault(_mesh_colour(mesh), []).append(mesh)
    if not groups:
        raise InvalidInput(f"{path}: no triangles to draw")
    return tuple(_joined(meshes, *key) for key, meshes in groups.items())


def _mesh_colour(mesh: Any) -> tuple[int, float]:
    """(0xRRGGBB, opacity) of a trimesh mesh's material (its main colour for textures)."""
    visual = mesh.visual
    material = getattr(visual, "material", None)
    try:
        rgba = np.asarray(material.main_color if material is not None else visual.main_color)
    except (AttributeError, ValueError):
        rgba = np.array([230, 230, 230, 255])
    r, g, b, a = (int(v) for v in np.asarray(rgba, dtype=float).ravel()[:4])
    return (r << 16) | (g << 8) | b, round(a / 255, 3)


def _joined(meshes: list[Any], colour: int, opacity: float) -> MeshPart:
    vertices, normals, faces, offset = [], [], [], 0
    for mesh in meshes:
        vertices.append(np.asarray(mesh.vertices, dtype=np.float32))
        normals.append(np.asarray(mesh.vertex_normals, dtype=float))
        faces.append(np.asarray(mesh.faces, dtype=np.int64) + offset)
        offset += len(mesh.vertices)
    positions, index = np.vstack(vertices), np.vstack(faces)
    unit = np.clip(np.vstack(normals), -1, 1)
    corners = np.round(unit * 127).astype(np.int8)[index]  # (F, 3, 3)
    faceted = bool(np.mean(np.all(corners == corners[:, :1], axis=(1, 2))) > 0.99)
    # Collada files repeat a vertex for each triangle with its own normal (the Panda's, 2.7 per
    # triangle, normals a few degrees apart): a faceted part needs no normals (flat shading) and
    # shares its vertices; a smooth one merges the vertices of one position whose normals fall in
    # one bin of 1/4 per component (about 15 deg: sharper edges stay sharp), normals averaged.
    keys = positions.view(np.uint8)
    if not faceted:
        keys = np.hstack([keys, np.round(unit * 4).astype(np.int8).view(np.uint8)])
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    index = inverse[index]
    directions = None
    if not faceted:
        summed = np.zeros((len(first), 3))
        np.add.at(summed, inverse, unit)
        lengths = np.linalg.norm(summed, axis=1, keepdims=True)
        summed = np.divide(summed, lengths, out=np.zeros_like(summed), where=lengths > 0)
        directions = np.round(summed * 127).astype(np.int8)
    packed = MeshPart(
        positions[first],
        directions,
        index.astype(np.uint16 if len(first) < 2**16 else np.uint32),
        colour,
        opacity,
    )
    for array in (packed.vertices, packed.normals, packed.faces):
        if array is not None:
            array.setflags(write=False)  # shared through the cache
    return packed


#: msgpack extension codes and three.js array types of the viewer's typed arrays.
_TYPED = {
    np.dtype(np.int8): (0x11, "Int8Array"),
    np.dtype(np.uint16): (0x14, "Uint16Array"),
    np.dtype(np.uint32): (0x16, "Uint32Array"),
    np.dtype(np.float32): (0x17, "Float32Array"),
}


class MeshPartGeometry:
    """A :class:`MeshPart` as a three.js ``BufferGeometry`` for ``meshcat.geometry.Mesh``.

    meshcat's own ``TriangularMeshGeometry`` sends no normals (the viewer then averages them
    over shared vertices, rounding every edge) and only 32-bit arrays; this sends int8 normals
    (none for a faceted part) and 16-bit indices: 12-15 bytes per vertex and 6 per triangle.
    """

    def __init__(self, part: MeshPart) -> None:
        self.part = part
        self.uuid = str(uuid.uuid1())

    # The interface of meshcat.geometry.Geometry, whose module is imported only when drawing.
    def intrinsic_transform(self) -> np.ndarray:
        """The geometry's own pose in its object (none: the identity)."""
        return np.eye(4)

    def lower_in_object(self, object_data: dict) -> str:
        """Add the geometry to a ``set_object`` command's data; its uuid."""
        object_data.setdefault("geometries", []).append(self.lower(object_data))
        return self.uuid

    def lower(self, object_data: Any) -> dict:
        """The geometry's entry of a meshcat ``set_object`` command."""
        part = self.part
        attributes = {"position": _typed_array(part.vertices, 3)}
        if part.normals is not None:
            attributes["normal"] = _typed_array(part.normals, 3, normalized=True)
        return {
            "uuid": self.uuid,
            "type": "BufferGeometry",
            "data": {"attributes": attributes, "index": _typed_array(part.faces, 1)},
        }


def _typed_array(array: np.ndarray, item_size: int, normalized: bool = False) -> dict:
    import umsgpack

    code, name = _TYPED[array.dtype]
    data = umsgpack.Ext(code, np.ascontiguousarray(array).tobytes())
    return {"itemSize": item_size, "type": name, "array": data, "normalized": normalized}


def has_mesh_file(obj: Any) -> bool:
    """Whether a geometry object is drawn from a mesh file :func:`mesh_parts` reads."""
    path = Path(obj.meshPath) if obj.meshPath else None
    return path is not None and path.suffix.lower() in MESH_SUFFIXES and path.is_file()


def joint_poses(robot: Robot, q: npt.ArrayLike) -> list[np.ndarray]:
    """Homogeneous poses oMi (4x4) [m] of joints 1..njoints-1 at q."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, np.asarray(q, dtype=float))
    return [data.oMi[j].homogeneous for j in range(1, robot.model.njoints)]


def tool_positions(robot: Robot, qs: npt.ArrayLike) -> np.ndarray:
    """Measured-frame positions [m] in the base at each configuration, shape (N, 3)."""
    data = robot.model.createData()
    return np.array([camera_in_base(robot, data, q).translation for q in np.asarray(qs)])


def tool_poses(robot: Robot, qs: npt.ArrayLike) -> list[np.ndarray]:
    """Measured-frame poses (4x4) [m] in the base at each configuration."""
    data = robot.model.createData()
    return [camera_in_base(robot, data, q).homogeneous for q in np.asarray(qs)]


def board_poses(robot: Robot, plate: Plate, qs: npt.ArrayLike) -> list[np.ndarray] | None:
    """A target that rides on the robot (two chains): its poses (4x4) [m] in the base at each
    configuration, ``plate.oMc`` being its pose in its link; None for a target in the world."""
    if robot.target_frame is None:
        return None
    data = robot.model.createData()
    return [target_in_base(robot, data, q, plate.oMc).homogeneous for q in np.asarray(qs)]


def error_vectors(
    scene: CalibrationScene, qs: npt.ArrayLike | None = None
) -> dict[str, np.ndarray]:
    """Position error [m] of each model against ``scene.base`` at ``qs``, {label: (N, 3)}.

    In the aligned view the base is the truth in the identifiable parameters; without a truth it
    is the identified model (so ``nominal``'s vectors are the correction, with the sign flipped).
    """
    qs = scene.calibration_qs if qs is None else np.asarray(qs)
    base = tool_positions(scene.models[scene.base], scene.seen(scene.base, qs))
    return {
        label: tool_positions(robot, scene.seen(label, qs)) - base
        for label, robot in scene.models.items()
        if label != scene.base
    }


def colour_top(scene: CalibrationScene, options: ViewOptions) -> float:
    """The error [m] drawn red: ``options.colour_top`` or the identified's largest, rounded up."""
    if options.colour_top is not None:
        return options.colour_top
    if scene.base != "true" or "identified" not in scene.models:
        return 0.0
    errors = [
        np.linalg.norm(error_vectors(scene, qs)["identified"], axis=1).max()
        for qs in (scene.calibration_qs, scene.reference_qs)
        if len(qs)
    ]
    return nice_ceiling(max(errors))


def shown_configuration(scene: CalibrationScene, options: ViewOptions) -> int:
    """Index of the configuration drawn while the animation is not playing."""
    n = len(scene.calibration_qs)
    if options.shown is None:
        return 0
    if options.shown == "highest":
        return int(np.argmax(tool_positions(scene.arm, scene.calibration_qs)[:, 2]))
    if isinstance(options.shown, str) or not 0 <= options.shown < n:
        raise InvalidInput(
            f"shown must be 'highest' or an index in 0..{n - 1}; got {options.shown}"
        )
    return int(options.shown)
