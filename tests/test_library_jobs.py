"""plan, demo, view, detect and example called from Python (no CLI): each job's options checked
once with the command's messages, its typed result, nothing written until the result's write,
and the same files as the command writes."""

from __future__ import annotations

import csv
import dataclasses
import json

import numpy as np
import pinocchio as pin
import pytest

import pinocal.jobs
from pinocal import (
    DemoOptions,
    DetectOptions,
    ExampleOptions,
    PlanOptions,
    ViewOptions,
    demo_job,
    detect_job,
    example_job,
    plan_job,
    view_job,
)
from pinocal.cli import build_parser, main
from pinocal.cli.arguments import subcommands
from pinocal.cli.table import CLASS
from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.jobs.declare import options_of
from pinocal.jobs.plan import PlannedConfigurations

OPTIONS = {
    "plan": PlanOptions,
    "demo": DemoOptions,
    "view": ViewOptions,
    "detect": DetectOptions,
    "example": ExampleOptions,
}

SMALL_PLAN = {"robot": "ur5", "n_poses": 6, "candidates": 300, "seed": 1}


@pytest.mark.parametrize("job", OPTIONS)
def test_the_parser_is_built_from_the_options_fields(job):
    """Each flag (or positional argument) of the subcommand is a field of its options dataclass,
    with its help and default, in the --help order the class gives; nothing else declares it."""
    cls, parser = OPTIONS[job], subcommands(build_parser())[job]
    assert parser.get_default(CLASS) is cls
    actions = [a for a in parser._actions if a.dest != "help"]
    assert [a.dest for a in actions] == [o.name for o in options_of(cls)]
    assert {f.name for f in dataclasses.fields(cls)} == {a.dest for a in actions}
    for action, declared in zip(actions, options_of(cls), strict=True):
        assert (action.option_strings or [action.dest]) == list(declared.flags)
        assert (action.help or "") == declared.help and action.default == declared.default


def test_every_job_name_of_pinocal_jobs_imports():
    for name in pinocal.jobs.__all__:
        assert getattr(pinocal.jobs, name) is not None, name
    assert pinocal.jobs.plan_job is plan_job and pinocal.jobs.PlanOptions is PlanOptions


@pytest.fixture(scope="module")
def plan(tmp_path_factory) -> PlannedConfigurations:
    """A small ur5 plan, computed by the job and written."""
    out = tmp_path_factory.mktemp("plan") / "plan.csv"
    planned = plan_job(PlanOptions(out=str(out), **SMALL_PLAN))
    assert not out.exists() and not planned.record_path.exists()  # nothing before write()
    planned.write()
    return planned


def test_plan_job_returns_the_configurations_and_writes_what_the_command_writes(
    plan, tmp_path, capsys
):
    assert isinstance(plan, PlannedConfigurations)
    assert plan.qs.shape == (6, 6) and plan.purpose == "calibration"
    lower, upper = plan.robot.model.lowerPositionLimit, plan.robot.model.upperPositionLimit
    assert np.all((plan.qs >= lower) & (plan.qs <= upper))
    record = json.loads(plan.record_path.read_text())
    assert record["n_poses"] == 6 and record["robot"] == "ur5" and record["seed"] == 1
    assert record["noise"] == {"sigma_position_mm": 0.8, "sigma_angle_deg": 0.1}
    assert plan.report_path is not None and plan.report_path.is_file()
    assert plan.summary.startswith("ur5: 6 planned configurations (target-in-camera")
    with open(plan.out) as f:
        rows = list(csv.reader(f))[1:]
    assert len(rows) == 6
    out = tmp_path / "cli.csv"
    flags = ["--robot", "ur5", "--n-poses", "6", "--candidates", "300", "--seed", "1"]
    assert main(["plan", *flags, "--out", str(out), "-q"]) == 0
    assert out.read_text() == plan.out.read_text()  # the same plan, seed for seed
    assert main(["plan", *flags, "--out", str(out), "-q"]) == 2  # the command's words, not ours
    assert "exists; use --force to overwrite" in capsys.readouterr().err
    with pytest.raises(InvalidInput, match="use force=True"):
        plan.write()
    assert plan.write(force=True) == plan.out


def test_plan_options_convert_and_check_as_the_command_does(tmp_path):
    options = PlanOptions(
        out=str(tmp_path / "p.csv"),
        robot="ur5",
        observation="point-in-tracker",
        marker_positions="0,0,0;0.05,0,0",
        plate="0.5,0,0.2,0,0,0",
        range=(0.4, 2),
    )
    assert options.out == tmp_path / "p.csv"
    assert options.marker_positions == ((0.0, 0.0, 0.0), (0.05, 0.0, 0.0))
    assert options.plate == (0.5, 0.0, 0.2, 0.0, 0.0, 0.0) and options.range == (0.4, 2.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.n_poses = 3  # type: ignore[misc]
    with pytest.raises(InvalidInput, match="--noise-mm and --noise-deg must be > 0 to plan"):
        PlanOptions(out=tmp_path / "p.csv", robot="ur5", noise_mm=0)
    with pytest.raises(InvalidInput, match="give one of robot="):
        PlanOptions(out=tmp_path / "p.csv", robot="ur5", urdf="arm.urdf")
    with pytest.raises(InvalidInput, match="criterion='F' is not valid; choose from D, E, A"):
        PlanOptions(out=tmp_path / "p.csv", robot="ur5", criterion="F")
    with pytest.raises(InvalidInput, match="plate: six numbers expected"):
        PlanOptions(out=tmp_path / "p.csv", robot="ur5", plate="1,2,3")


def test_check_plan_job_is_a_short_set_with_its_power(tmp_path):
    out = tmp_path / "check.csv"
    check = plan_job(PlanOptions(out=out, robot="ur5", n_poses=5, candidates=300, purpose="check"))
    assert check.purpose == "check" and check.qs.shape == (5, 6) and check.report_path is None
    assert check.record["for"] == "check" and check.record["robot"] == "ur5"
    check.write()
    assert out.is_file() and check.record_path.is_file()
    assert not out.with_name("check.html").exists()


def test_view_job_writes_the_scene_of_a_plan(plan, tmp_path):
    page = tmp_path / "view.html"
    view = view_job(ViewOptions(folder=plan.record_path, static=str(page), error_scale=20))
    assert view.drawing.error_scale == 20.0 and not page.exists()
    assert view.write(page) == page
    assert page.read_text().startswith("<!DOCTYPE html>")
    with pytest.raises(InvalidInput, match="use force=True"):
        view_job(ViewOptions(folder=plan.record_path, static=page))  # before the scene is built


def test_demo_options_and_the_refusal_before_the_work(tmp_path, monkeypatch):
    from pinocal.workflows import demo

    assert DemoOptions().out.name == "pinocal-demo" and DemoOptions(seed="3").seed == 3
    (tmp_path / "keep.txt").write_text("mine")

    def never(**_):  # the folder is refused before the cases run
        raise AssertionError("demo ran")

    monkeypatch.setattr(demo, "run_demo", never)
    with pytest.raises(InvalidInput, match="use force=True"):
        demo_job(DemoOptions(out=tmp_path))


@pytest.mark.slow
def test_demo_job_gives_the_commands_results(tmp_path):
    """The whole demo (~30 s): the job's results are the command's results.json, timings aside."""
    done = demo_job(DemoOptions(out=tmp_path / "job", seed=3, quiet=True))
    assert [c["name"] for c in done.results["cases"]] == ["case1", "case2"]
    assert done.lines[1].startswith("case2: identified 22 parameters; unidentifiable: theta1")
    assert "case" in done.table.splitlines()[0]
    assert not (tmp_path / "job").exists()
    done.write(tmp_path / "job")
    assert main(["demo", "--out", str(tmp_path / "cli"), "--seed", "3", "-q"]) == 0
    assert (tmp_path / "job" / "table.txt").read_text() == (tmp_path / "cli/table.txt").read_text()


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    """3 rendered chessboard images and a blank one, their joints file and target file."""
    cv2 = pytest.importorskip("cv2")
    from pinocal.vision.intrinsics import Intrinsics, write_intrinsics
    from pinocal.vision.render import render, texture
    from pinocal.vision.targets import chessboard, write_target

    folder = tmp_path_factory.mktemp("images")
    camera = Intrinsics(640, 480, 600.0, 602.0, 321.0, 239.0, "plumb_bob", (0, 0, 0, 0, 0))
    target, rng = chessboard((9, 6), 0.025), np.random.default_rng(1)
    centre = 0.5 * (target.points.min(axis=0) + target.points.max(axis=0))
    board = texture(target)
    images = []
    for _ in range(3):  # the board facing the camera 0.5 m away
        R = pin.rpy.rpyToMatrix(np.pi + rng.normal(0, 0.2), rng.normal(0, 0.2), 0.0)
        cMt = pin.SE3(R, np.array([0.0, 0.0, 0.5])) * pin.SE3(np.eye(3), -centre)
        images.append(render(target, camera, cMt, rng, board=board))
    images.insert(1, np.full((480, 640), 128, np.uint8))  # no board in view
    (folder / "images").mkdir()
    with open(folder / "joints.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["image", "j1", "j2"])
        for k, image in enumerate(images):
            cv2.imwrite(str(folder / "images" / f"{k:03d}.png"), image)
            writer.writerow([f"{k:03d}.png", 0.1 * k, -0.1 * k])
    write_target(folder / "target.json", target)
    write_intrinsics(folder / "camera.yaml", camera)
    return folder


def test_detect_job_finds_the_board_and_lists_the_failure(images, tmp_path):
    out = tmp_path / "det.csv"
    options = DetectOptions(
        out=out,
        target=images / "target.json",
        images=str(images / "images"),
        joints=images / "joints.csv",
        intrinsics=images / "camera.yaml",
    )
    found = detect_job(options)
    assert found.joint_names == ("j1", "j2") and found.joints.shape == (4, 2)
    assert found.n_detected == 3 and found.failed == ["001.png"]
    assert not out.exists()
    found.write()
    report = json.loads((tmp_path / "det_report.json").read_text())
    assert report["failed"] == ["001.png"] and report["detected"] == 3
    with open(out) as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["pose", "j1", "j2", "point", "u", "v"] and len(rows) == 1 + 3 * 54
    assert (tmp_path / "det_sheet.png").is_file()


def test_detect_options_are_checked_with_the_commands_messages(tmp_path):
    with pytest.raises(InvalidInput, match="--images needs --joints"):
        DetectOptions(out=tmp_path / "d.csv", target=tmp_path / "t.json", images=tmp_path)
    with pytest.raises(InvalidInput, match="give one of images="):
        DetectOptions(out=tmp_path / "d.csv", target=tmp_path / "t.json")


def test_example_job_result_and_its_exit_code(tmp_path, monkeypatch):
    """The example's runs are given (the real ones are test_talos_example's): the result says
    the report and exits 1 when a calibration the example expects to succeed did not."""
    from pinocal.examples import talos

    with pytest.raises(InvalidName, match="talos"):
        ExampleOptions(name="tiago", out=tmp_path)
    seen = []

    def calibrate(argv):
        return 0, ""

    def fake(out, runner, seed, force):
        seen.append((out, runner, seed, force))
        run = talos.Run("run", "pinocal calibrate ...", 0, "", {})
        failed = dataclasses.replace(run, exit_code=1)
        repaired = run if not seen[1:] else failed  # the second call: the repair failed
        return talos.Example(run, failed, repaired, failed, report="# the report\n")

    monkeypatch.setattr(talos, "run_example", fake)
    done = example_job(ExampleOptions(name="talos", out=str(tmp_path), seed="2"), calibrate)
    assert seen == [(tmp_path, calibrate, 2, False)]
    assert done.report == "# the report\n" and done.exit_code == 0 and done.out == tmp_path
    assert example_job(ExampleOptions(name="talos", out=tmp_path), calibrate).exit_code == 1
