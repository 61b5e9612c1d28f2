"""The static page in a real browser: headless chromium must draw the arm and the plate.

The page of a scene is rendered twice: complete, and with the arm and plate removed. Pixels around
the arm's joints and the plate centre, projected through meshcat's camera, must differ between the
two, and the complete image must differ from the reduced one in many pixels.
"""

from __future__ import annotations

import importlib.util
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
pytestmark = pytest.mark.skipif(
    shots.chromium() is None, reason="chromium is not installed (apt-get install chromium)"
)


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
