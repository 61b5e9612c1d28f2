"""The static page in a real browser: headless chromium must draw the arm and the plate.

The page of a scene is rendered twice: complete, and with the arm and plate removed. Pixels around
the arm's joints and the plate centre, projected through meshcat's camera, must differ between the
two, and the complete image must differ from the reduced one in many pixels.

The UR5 is checked whole: the three.js scene chromium built must hold every triangle of every
material of its mesh files (meshcat 0.3.2's own Collada loader drops the second material: the
shoulder and wrist housings), and removing a housing must change the pixels where it stands.
"""

from __future__ import annotations

import importlib.util
import re
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

from pinocal.report import viewer

ROOT = Path(__file__).resolve().parents[1]
SIZE = (1024, 768)


def _screenshots_module():
    path = ROOT / "scripts" / "screenshots.py"
    spec = importlib.util.spec_from_file_location("screenshots", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


shots = _screenshots_module()
# In the slow tier (.ci/run runs it): a headless chromium per page, ~20 s of mostly waiting
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        shots.chromium() is None, reason="chromium is not installed (apt-get install chromium)"
    ),
]


def project(points: np.ndarray, scene: viewer.CalibrationScene) -> np.ndarray:
    """Pixel coordinates (u, v) of base-frame points [m] in the page's default view."""
    centre, radius = viewer.scene_bounds(scene)
    eye = viewer.camera_eye(radius)
    forward = -eye / np.linalg.norm(eye)
    right = np.cross(forward, [0, 0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    d = np.asarray(points) - centre - eye
    depth = d @ forward
    f = 1 / np.tan(np.deg2rad(viewer.CAMERA_FOV_DEG) / 2)
    x = f * (d @ right) / depth / (SIZE[0] / SIZE[1])
    y = f * (d @ up) / depth
    return np.column_stack([(x + 1) / 2 * SIZE[0], (1 - y) / 2 * SIZE[1]])


def render(scene: viewer.CalibrationScene, path: Path, drop: tuple[str, ...] = ()) -> np.ndarray:
    """RGB image (H, W, 3) of the static page of ``scene`` without the nodes ``drop``."""
    from PIL import Image

    vis, recorder = viewer.recording_visualizer()
    viewer.build_scene(vis, scene)
    for node in drop:
        vis[node].delete()
    page = path.with_suffix(".html")
    page.write_text(viewer.static_html(recorder, scene.title))
    shots.screenshot(page, path, SIZE)
    return np.asarray(Image.open(path).convert("RGB"), dtype=int)


#: Appended to a static page: counts the meshes and triangles three.js holds under given nodes
#: (only visible ones) and writes them into the legend, read back from chromium's --dump-dom.
COUNT_SCRIPT = """<script>
(function () {{
  let meshes = 0, triangles = 0;
  for (const path of {paths}) {{
    viewer.scene_tree.find(path).object.traverseVisible(function (o) {{
      if (!o.isMesh) return;
      meshes += 1;
      const g = o.geometry;
      triangles += (g.index ? g.index.count : g.attributes.position.count) / 3;
    }});
  }}
  document.getElementById("legend").textContent = "drawn " + meshes + " " + triangles;
}})();
</script>
</body>"""


def drawn_in_browser(page_html: str, paths: list[list[str]], folder: Path) -> tuple[int, int]:
    """(meshes, triangles) chromium's three.js scene holds under the scene-tree ``paths``."""
    import json

    page = folder / "count.html"
    script = COUNT_SCRIPT.format(paths=json.dumps(paths))
    page.write_text(page_html.replace("</body>", script, 1))
    dom = folder / "dom.html"
    with tempfile.TemporaryDirectory() as profile, open(dom, "wb") as out:
        command = [shots.chromium(), *shots.CHROMIUM_FLAGS, f"--user-data-dir={profile}"]
        command += ["--dump-dom", page.resolve().as_uri()]
        # stdout to a file, never a pipe (STACK.md: capturing chromium's output hung once)
        subprocess.run(command, stdout=out, stderr=subprocess.DEVNULL, timeout=60, check=True)
    found = re.search(r"drawn (\d+) (\d+)", dom.read_text())
    assert found, "the counting script did not run"
    return int(found[1]), int(found[2])


def changed(a: np.ndarray, b: np.ndarray, uv: np.ndarray, half: int = 5) -> np.ndarray:
    """Per point: number of pixels within ``half`` of (u, v) that differ between a and b."""
    diff = np.abs(a - b).max(axis=2) > 30
    counts = []
    for u, v in np.round(uv).astype(int):
        window = diff[max(v - half, 0) : v + half + 1, max(u - half, 0) : u + half + 1]
        counts.append(int(window.sum()))
    return np.array(counts)


@pytest.fixture(scope="module")
def space_arm_scene(scenario):
    from pinocal.simulation.camera import (
        sample_calibration_configurations,
        sample_reference_configurations,
    )

    model = scenario.error_model
    rng = np.random.default_rng(3)
    qs = sample_calibration_configurations(model.robot, scenario.plate, 8, rng)
    reference = sample_reference_configurations(model.robot, 5, rng)
    models = {"nominal": model.robot, "true": model.apply(scenario.p_true)}
    return viewer.CalibrationScene("browser test", models, qs, reference, scenario.plate)


def test_chromium_draws_arm_and_plate(space_arm_scene, tmp_path):
    scene = space_arm_scene
    full = render(scene, tmp_path / "full.png")
    bare = render(scene, tmp_path / "bare.png", drop=("arm", "plate"))
    assert full.shape == (SIZE[1], SIZE[0], 3)
    background = np.abs(full - bare).max(axis=2) > 30
    assert background.sum() > 3000, "the arm and plate changed too few pixels"
    joints = np.array([T[:3, 3] for T in viewer.joint_poses(scene.arm, scene.calibration_qs[0])])
    links = (joints[:-1] + joints[1:]) / 2
    arm_hits = changed(full, bare, project(np.vstack([joints, links]), scene))
    assert np.mean(arm_hits > 10) >= 0.7, f"arm not drawn where it stands: {arm_hits}"
    plate_hits = changed(full, bare, project(scene.plate.oMc.translation[None], scene), half=8)
    assert plate_hits[0] > 40, f"plate not drawn at its pose: {plate_hits}"


@pytest.fixture(scope="module")
def ur5_scene():
    """The UR5 in one configuration where its shoulder and wrist housings face the camera."""
    from pinocal.model.robot import load_robot

    robot = load_robot("ur5")
    qs = np.array([[0.6, -1.9, 1.5, -1.2, -1.2, 0.0]])
    models = {"nominal": robot, "identified": robot}
    return viewer.CalibrationScene("ur5 whole", models, qs, np.zeros((0, 6)))


def test_chromium_draws_every_material_of_the_ur5(ur5_scene, tmp_path):
    """Every triangle of every material is in the browser's scene, not only the first one's."""
    scene = ur5_scene
    geometry = viewer.visual_model(scene.arm)
    parts = [viewer.mesh_parts(obj.meshPath) for obj in geometry.geometryObjects]
    assert all(len(p) >= 2 for p in parts)  # every UR5 mesh file has a second material
    vis, recorder = viewer.recording_visualizer()
    viewer.build_scene(vis, scene)
    joints = sorted({obj.parentJoint for obj in geometry.geometryObjects})
    paths = [["meshcat", "arm", f"joint{j}"] for j in joints]
    meshes, triangles = drawn_in_browser(viewer.static_html(recorder), paths, tmp_path)
    assert meshes == sum(len(p) for p in parts)
    assert triangles == sum(len(part.faces) for p in parts for part in p)


def housings(scene: viewer.CalibrationScene) -> dict[str, np.ndarray]:
    """{scene node: base-frame vertices (V, 3) [m]} of the shoulder, upper-arm and wrist
    housings: the darkest part (of at least 1000 triangles) of those links' meshes, the material
    meshcat's own Collada loader dropped."""
    geometry = viewer.visual_model(scene.arm)
    oMi = viewer.joint_poses(scene.arm, scene.calibration_qs[0])
    out = {}
    for obj in geometry.geometryObjects:
        if not obj.name.startswith(("shoulder", "upper_arm", "wrist_1", "wrist_2")):
            continue
        parts = viewer.mesh_parts(obj.meshPath)
        big = [i for i, p in enumerate(parts) if len(p.faces) >= 1000]
        i = min(big, key=lambda k: sum(divmod(parts[k].colour, 256)))
        local = parts[i].vertices.astype(float) * obj.meshScale
        oMg = oMi[obj.parentJoint - 1] @ obj.placement.homogeneous
        out[f"arm/joint{obj.parentJoint}/{obj.name}/part{i}"] = local @ oMg[:3, :3].T + oMg[:3, 3]
    return out


def changed_over(a: np.ndarray, b: np.ndarray, uv: np.ndarray) -> int:
    """Pixels that differ between a and b among those the points (u, v) fall on (and their 8
    neighbours)."""
    diff = np.abs(a - b).max(axis=2) > 30
    mask = np.zeros_like(diff)
    u, v = np.round(uv).astype(int).T
    inside = (u >= 1) & (u < diff.shape[1] - 1) & (v >= 1) & (v < diff.shape[0] - 1)
    for du in (-1, 0, 1):
        for dv in (-1, 0, 1):
            mask[v[inside] + dv, u[inside] + du] = True
    return int((diff & mask).sum())


def test_chromium_draws_the_ur5_housings(ur5_scene, tmp_path):
    """Removing the housings changes the pixels where each must stand (they are drawn there)."""
    scene = ur5_scene
    nodes = housings(scene)
    assert len(nodes) == 4
    full = render(scene, tmp_path / "full.png")
    bare = render(scene, tmp_path / "bare.png", drop=tuple(nodes))
    hits = {node: changed_over(full, bare, project(v, scene)) for node, v in nodes.items()}
    assert all(n > 100 for n in hits.values()), f"housings not drawn where they stand: {hits}"
