"""The Meshcat scene: geometry helpers, the recorded scene tree, loading output folders, the CLI."""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
import pytest

from pinocal.cli import main
from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.io import write_json_atomic
from pinocal.report import viewer
from pinocal.simulation.scenario import Case
from pinocal.workflows.demo import case_record, run_case


@pytest.fixture(scope="module")
def demo_folder(scenario, tmp_path_factory):
    """A small demo output folder (8 configurations, LM only) with results.json."""
    run = run_case(scenario, Case("small", 8, 2, 5), seed=1, methods=("lm",))
    folder = tmp_path_factory.mktemp("demo")
    results = {"robot": "space_arm", "seed": 1, "cases": [case_record(scenario, run)]}
    write_json_atomic(folder / "results.json", results)
    return folder


def test_frustum_is_a_pyramid_along_z():
    points = viewer.frustum_points(0.2, np.deg2rad(30))
    assert points.shape == (3, 16)
    assert np.allclose(points[:, ::4], 0) and np.allclose(points[2, 1::2], 0.2)
    assert np.allclose(np.abs(points[:2, 1::2]), 0.2 * np.tan(np.deg2rad(30)))


@pytest.mark.parametrize("end", [[1.0, 2.0, 3.0], [1.0, 0.0, 0.0], [0.0, 0.0, -2.0]])
def test_arrow_spans_start_to_end(end):
    start = np.array([0.5, -0.5, 0.2])
    T = viewer.arrow_transform(start, end)
    # meshcat's cylinder of height 1 runs along local y from -0.5 to 0.5
    assert np.allclose((T @ [0, 0.5, 0, 1])[:3], end)
    assert np.allclose((T @ [0, -0.5, 0, 1])[:3], start)
    assert viewer.arrow_transform(start, start) is None


def test_plate_mesh_has_four_holes():
    options = viewer.ViewOptions()
    plate = viewer.Plate()
    vertices, faces = viewer.plate_mesh(plate, options)
    import trimesh

    mesh = trimesh.Trimesh(vertices, faces)
    area = plate.size**2 - 4 * np.pi * options.hole_radius**2
    assert mesh.volume == pytest.approx(area * options.plate_thickness, rel=1e-2)
    assert vertices[:, 2].max() == pytest.approx(0.0)


def test_recorder_keeps_the_scene_tree():
    import meshcat.geometry as mg

    vis, recorder = viewer.recording_visualizer()
    vis["a/b"].set_object(mg.Box([1, 1, 1]))
    vis["a/b"].set_transform(np.eye(4))
    vis["a/c"].set_object(mg.Sphere(1))
    vis["a/c"].delete()
    assert len(recorder.commands()) == 2
    assert "c" not in recorder.tree["meshcat"]["a"]
    vis.delete()
    assert recorder.commands() == []


def test_scene_of_a_demo_folder(demo_folder, scenario):
    scene = viewer.load_scene(demo_folder)
    assert set(scene.models) == {"nominal", "identified", "true"}
    assert scene.calibration_qs.shape == (8, 6) and scene.reference_qs.shape == (5, 6)
    assert np.allclose(scene.plate.oMc.homogeneous, scenario.plate.oMc.homogeneous)
    vis, recorder = viewer.recording_visualizer()
    viewer.build_scene(vis, scene)
    root = recorder.tree["meshcat"]
    assert {"arm", "plate", "calibration", "errors", "floor"} <= set(root)
    assert {f"joint{j}" for j in range(1, 7)} <= set(root["arm"])
    assert recorder.tree.animation is not None  # meshcat sends animations to the root
    assert len(root["calibration"]) == 8
    assert {f"tool{k:03d}" for k in range(5)} <= set(root["errors"]["nominal"])
    assert root["plate"]["board"].object is not None


def test_static_page_is_self_contained(demo_folder, tmp_path):
    out = tmp_path / "scene.html"
    assert main(["view", str(demo_folder), "--static", str(out), "--error-scale", "20"]) == 0
    text = out.read_text()
    assert "MeshCat.Viewer" in text and "handle_command_bytearray" in text
    assert re.search(r"<(script|link|img|iframe)[^>]*\b(src|href)=", text) is None
    assert "&times;20" in text


def test_view_errors(tmp_path, demo_folder, capsys):
    with pytest.raises(InvalidInput, match="no calibration.json or results.json"):
        viewer.load_scene(tmp_path)
    with pytest.raises(InvalidName, match="valid cases: small"):
        viewer.load_scene(demo_folder, case="case9")
    assert main(["view", str(tmp_path), "--static", str(tmp_path / "x.html")]) == 2
    assert "no calibration.json" in capsys.readouterr().err


def test_scene_of_a_calibration_record(scenario):
    model = scenario.error_model
    qs = np.zeros((3, 6)) + [0.0, 0.3, 0.4, 0.1, 0.5, 0.0]
    record = {
        "robot": {"name": "space_arm", "urdf": str(model.robot.urdf), "camera_frame": "camera",
                  "camera_offset": None},
        "error_model": "dh",
        "parameters": model.as_dict(0.5 * scenario.p_true),
        "calibration_qs": qs.tolist(),
        "plate_pose": pin.SE3ToXYZQUAT(scenario.plate.oMc).tolist(),
        "true_parameters": None,
    }
    scene = viewer.scene_from_calibration(record)
    assert set(scene.models) == {"nominal", "identified"}
    assert scene.error_qs.shape == (3, 6)  # no reference set: errors at the calibration ones
    with pytest.raises(InvalidInput, match="lacks calibration_qs"):
        viewer.scene_from_calibration({k: v for k, v in record.items() if k != "calibration_qs"})


def test_import_pinocal_does_not_import_meshcat():
    import subprocess
    import sys

    code = "import pinocal, sys; print('meshcat' in sys.modules, 'matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
