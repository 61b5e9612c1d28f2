"""The Python API (pinocal.calibrate_files, pinocal.simulate_files) and the README's Python."""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

import pytest

import pinocal
from pinocal.cli import main

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> pinocal.SimulatedFiles:
    folder = tmp_path_factory.mktemp("api")
    return pinocal.simulate_files(
        folder / "data.csv", robot="ur5", n_poses=20, repetitions=5, holdout=8, seed=4
    )


def test_simulate_files_writes_what_simulate_writes(files: pinocal.SimulatedFiles) -> None:
    assert files.data.is_file() and files.truth.is_file() and files.holdout.is_file()
    assert json.loads(files.truth.read_text())["n_poses"] == 20


def test_calibrate_files_is_the_command_and_writes_only_when_asked(
    files: pinocal.SimulatedFiles, tmp_path: Path
) -> None:
    before = sorted(os.listdir(files.data.parent))
    result = pinocal.calibrate_files(
        files.data, robot="ur5", validate=[files.holdout], truth=files.truth, seed=2
    )
    assert sorted(os.listdir(files.data.parent)) == before  # nothing written
    assert result.ok and result.exit_code == 0 and result.urdf is not None
    assert result.error_model == result.record["error_model"]
    assert set(result.standard_errors) <= set(result.parameters)  # the dropped: no error
    assert 0 < result.held_out_rms_mm() < result.held_out["nominal"]["position_rms_mm"]

    written = result.write(tmp_path / "api")
    status = main(
        [
            "calibrate", "--robot", "ur5", "--data", str(files.data), "--validate",
            str(files.holdout), "--truth", str(files.truth), "--seed", "2",
            "--out", str(tmp_path / "cli"), "-q",
        ]
    )  # fmt: skip
    assert status == 0
    api = json.loads((written / "calibration.json").read_text())
    cli = json.loads((tmp_path / "cli" / "calibration.json").read_text())
    assert api == cli  # the same record, its paths relative to its own folder
    assert (written / "ur5_calibrated.urdf").read_text() == result.urdf
    assert sorted(os.listdir(written)) == sorted(os.listdir(tmp_path / "cli"))


def test_write_refuses_to_overwrite_without_force(
    files: pinocal.SimulatedFiles, tmp_path: Path
) -> None:
    result = pinocal.calibrate_files(files.data, robot="ur5", error_model="frames")
    result.write(tmp_path / "out", report=False)
    with pytest.raises(pinocal.InvalidInput, match="force"):
        result.write(tmp_path / "out", report=False)
    result.write(tmp_path / "out", force=True, report=False)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"noise_cm": 1.0}, "unknown option.*noise_cm.*valid: .*noise_mm"),
        ({"error_model": "huge"}, "error_model='huge' is not valid; choose from frames"),
        ({"cv": "five"}, "cv='five': not a number"),
        ({"offset": (0, 0, 1)}, "six numbers"),
        ({"urdf": "arm.urdf"}, "one of robot= .* or urdf="),
    ],
)
def test_bad_options_raise_invalid_input(
    files: pinocal.SimulatedFiles, options: dict, message: str
) -> None:
    with pytest.raises(pinocal.InvalidInput, match=message):
        pinocal.calibrate_files(files.data, robot="ur5", **options)


def python_blocks(text: str) -> list[str]:
    """The ```python blocks of a Markdown text."""
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def is_ros_launch_file(block: str) -> bool:
    """A ROS 2 launch file (``from launch import ...``): it runs in a ROS install's ``ros2
    launch``, and ``launch`` is not on the package registry, so it is not run here."""
    return re.search(r"^from launch(_ros)?[. ]", block, flags=re.M) is not None


def test_the_readme_python_section_uses_top_level_names_only() -> None:
    for block in python_blocks(README.read_text()):
        if is_ros_launch_file(block):
            continue
        imports = re.findall(r"^\s*(?:from (\S+) import|import (\S+))", block, flags=re.M)
        modules = {a or b for a, b in imports}
        assert modules <= {"pinocal", "numpy"}, modules


@pytest.mark.parametrize("index", range(len(python_blocks(README.read_text()))))
def test_every_readme_python_block_runs(
    index: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # the blocks write into the working folder
    block = python_blocks(README.read_text())[index]
    if is_ros_launch_file(block):
        pytest.skip("a ROS 2 launch file: needs a ROS install's launch package")
    scope: dict = {"__name__": f"readme_block_{index}"}
    exec(compile(block, f"README.md python block {index}", "exec"), scope)  # noqa: S102
    for name, value in list(scope.items()):  # a pytest-style example: run its tests
        if name.startswith("test_") and callable(value):
            folder = tmp_path / name
            folder.mkdir()
            value(folder)
    shutil.rmtree(tmp_path, ignore_errors=True)


def test_python_messages_name_force_true_not_the_flag(
    files: pinocal.SimulatedFiles, tmp_path: Path
) -> None:
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "old.txt").write_text("x")
    with pytest.raises(pinocal.InvalidInput, match=r"use force=True to overwrite") as caught:
        pinocal.calibrate_files(files.data, robot="ur5", out=tmp_path / "out")
    assert "--force" not in str(caught.value)
    with pytest.raises(pinocal.InvalidInput, match=r"exists; use force=True"):
        pinocal.simulate_files(files.data, robot="ur5", n_poses=5)
