"""``pinocal ros capture --observation pixels``: images matched to the joint states, the target
detected by pinocal's detector, the pixels rows that ``calibrate --observation pixels`` reads.

The logic runs without ROS over the virtual-time simulated link (an image matched and detected,
or refused with its topic and stamp); one loopback capture runs against the simulated arm node
over real topics (Image + CameraInfo), skipped without the extra.
"""

from __future__ import annotations

import json
import os
import threading
from dataclasses import replace

import numpy as np
import pytest

os.environ.setdefault("ROS_DOMAIN_ID", str(1 + (os.getpid() + 50) % 100))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from pinocal.cli import main  # noqa: E402
from pinocal.exceptions import InvalidInput  # noqa: E402
from pinocal.model.robot import load_robot  # noqa: E402
from pinocal.plan.planfile import write_plan  # noqa: E402
from pinocal.ros.capture import CaptureOptions, capture  # noqa: E402
from pinocal.ros.capture_loop import CaptureFailed, Measurement  # noqa: E402
from pinocal.ros.images import ImageDetector  # noqa: E402
from pinocal.ros.matching import MatchOptions, Refusal  # noqa: E402
from pinocal.ros.rows import header, prepare  # noqa: E402
from pinocal.ros.settle import SettleOptions  # noqa: E402
from pinocal.ros.simulated_arm import ArmSimulation, SimulatedLink, angles_of, make_truth  # noqa: E402
from pinocal.simulation.camera import sample_calibration_configurations  # noqa: E402
from pinocal.simulation.pixels import centred, detectable_view  # noqa: E402
from pinocal.simulation.placement import place_plate  # noqa: E402
from pinocal.vision.intrinsics import Intrinsics, write_intrinsics  # noqa: E402
from pinocal.vision.pixelfile import read_pixels  # noqa: E402
from pinocal.vision.targets import chessboard, write_target  # noqa: E402

TARGET = chessboard((7, 4), 0.04)
CAMERA = Intrinsics(320, 240, 260.0, 260.0, 160.0, 120.0)  # small images: fast to render
FAST = dict(
    robot="ur5",
    observation="pixels",
    repetitions=2,
    max_speed=50.0,
    min_duration=0.05,
    settle=SettleOptions(1e-4, 0.05, 1.0),
    match=MatchOptions(0.5, 0.05, 0.5),
    check_collisions=False,
)


@pytest.fixture(scope="module")
def scene():
    """The robot, the target's pose oMt and 6 configurations that see the whole board."""
    robot = load_robot("ur5")
    rng = np.random.default_rng(0)
    plate = place_plate(robot, rng)
    oMt = centred(TARGET, plate.oMc)
    accept = detectable_view(TARGET, CAMERA, oMt, 30.0, 30.0)
    qs = sample_calibration_configurations(robot, plate, 6, rng, accept=accept)
    return robot, oMt, qs


@pytest.fixture
def files(tmp_path, scene):
    robot, _, qs = scene
    write_plan(tmp_path / "plan.csv", robot, qs)
    write_target(tmp_path / "target.json", TARGET)
    write_intrinsics(tmp_path / "cam.yaml", CAMERA)
    return tmp_path


def _arm(scene, seed=1, every=10):
    robot, oMt, qs = scene
    rng = np.random.default_rng(seed)
    truth = make_truth(robot, rng, "target-in-camera", compliance_scale=0.0)
    truth = replace(truth, kind="pixels", frame=oMt, target=TARGET, intrinsics=CAMERA, every=every)
    return ArmSimulation(truth, angles_of(robot, qs[0]), rng, lag=0.005)


def _options(t, **extra):
    return CaptureOptions(t / "plan.csv", t / "px.csv", **FAST, target=t / "target.json",
                          intrinsics=t / "cam.yaml", **extra)  # fmt: skip


def test_a_target_opencv_cannot_find_is_refused_before_anything_moves():
    from pinocal.vision.targets import chessboard

    with pytest.raises(InvalidInput, match="2x5 chessboard"):
        ImageDetector(chessboard((2, 5), 0.03), CAMERA)


def test_an_image_gives_a_row_per_target_point_or_is_refused_with_its_topic_and_stamp(scene):
    arm = _arm(scene)
    image = arm.measure()[0][1]
    detector = ImageDetector(TARGET, CAMERA)
    rows = detector(Measurement("/image", 1.25, 1.26, None, image))
    assert [i for i, _ in rows] == list(range(len(TARGET)))  # type: ignore[union-attr]
    exact = np.array([uv for _, uv in rows])  # type: ignore[union-attr]
    assert exact.shape == (28, 2) and np.all((exact > 0) & (exact < [320, 240]))
    blank = detector(Measurement("/image", 2.5, 2.51, None, np.full((240, 320), 128, np.uint8)))
    assert isinstance(blank, Refusal) and blank.topic == "/image"
    assert "target not found in image stamped 2.500 s: no 7x4 chessboard found" in str(blank)
    wrong = detector(Measurement("/image", 3.0, 3.0, None, np.zeros((120, 160), np.uint8)))
    assert "is 160x120 px, the camera's 320x240" in str(wrong)


def test_capture_writes_the_pixels_rows_calibrate_reads(scene, files):
    robot = scene[0]
    capture(_options(files), SimulatedLink(_arm(scene), topics=("/image",)))
    data = read_pixels(files / "px.csv", robot, TARGET, CAMERA)
    assert len(data.qs) == 6 and np.all(data.repetitions == 2) and len(data.uv) == 6 * 28
    gaps = np.abs(data.qs[:, None] - scene[2][None]).max(axis=2).min(axis=1)
    assert gaps.max() < 1e-4  # each pose's readings: the plan's, within the tolerance
    argv = ["calibrate", "--robot", "ur5", "--observation", "pixels",
            "--data", str(files / "px.csv"), "--target", str(files / "target.json"),
            "--intrinsics", str(files / "cam.yaml"),
            "--out", str(files / "cal"), "--no-report", "-q"]  # fmt: skip
    assert main(argv) == 0
    record = json.loads((files / "cal" / "calibration.json").read_text())
    fit = record["fit"]["residuals"]
    nominal, calibrated = fit["nominal"]["pixel_rms_px"], fit["calibrated"]["pixel_rms_px"]
    print("pixel RMS [px]:", nominal, "->", calibrated)
    assert record["observation"] == "pixels" and record["n_measurements"] == 6 * 28 * 2
    # the detector's noise on the rendered images (grey noise 2, blur 0.7 px): about 0.1 px
    assert calibrated < 0.3 < nominal


def test_an_image_without_the_target_is_refused_and_stops_the_run(scene, files, caplog):
    arm = _arm(scene, every=25)  # a slow camera: a failed search of the board takes time
    arm.truth = replace(arm.truth, target=chessboard((5, 4), 0.04))  # another board
    with pytest.raises(CaptureFailed, match=r"/image: 0 of 2 measurements accepted .* last "
                       r"refused: target not found in image stamped [\d.]+ s: no 7x4"):  # fmt: skip
        capture(_options(files), SimulatedLink(arm, topics=("/image",)))
    assert "target not found" in caplog.text


def test_loopback_capture_of_images_and_camera_info_over_ros(scene, files):
    pytest.importorskip("rclpy", reason="the ros extra is not installed: pip install -e '.[ros]'")
    from rclpy.executors import SingleThreadedExecutor

    from pinocal.ros.context import ros_context
    from pinocal.ros.simulated_arm_node import SimulatedArmNode

    robot = scene[0]
    arm, stop, ready = _arm(scene, every=10), threading.Event(), threading.Event()

    def spin():
        with ros_context() as context:
            node = SimulatedArmNode(context, arm, robot.joint_names, ("/image",))
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node.node)
            ready.set()
            while not stop.is_set():
                executor.spin_once(timeout_sec=0.005)
            executor.shutdown()
            node.destroy()

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    assert ready.wait(10)
    try:
        argv = ["ros", "capture", "--plan", str(files / "plan.csv"), "--out", str(files / "px.csv"),
                "--robot", "ur5", "--observation", "pixels", "--topic", "/image", "--target",
                str(files / "target.json"), "--repetitions", "2", "--max-speed", "100",
                "--min-duration", "0.05", "--tolerance", "1e-4", "--dwell", "0.05",
                "--sensor-timeout", "2", "--no-collision-check", "-q"]  # fmt: skip
        assert main(argv) == 0
    finally:
        stop.set()
        thread.join(10)
    heard = files / "px.csv.camera_info.yaml"  # the intrinsics heard on /camera_info
    data = read_pixels(files / "px.csv", robot, TARGET, CAMERA)
    assert len(data.qs) == 6 and np.all(data.repetitions == 2)
    argv = ["calibrate", "--robot", "ur5", "--observation", "pixels",
            "--data", str(files / "px.csv"), "--target", str(files / "target.json"),
            "--intrinsics", str(heard),
            "--out", str(files / "cal"), "--no-report", "-q"]  # fmt: skip
    assert main(argv) == 0


def test_resume_of_pixels_counts_every_pose_but_a_torn_last_one(tmp_path):
    columns = header(("a", "b"), "pixels")
    assert columns == ["pose", "a", "b", "point", "u", "v"]
    path = tmp_path / "px.csv"
    rows = "0,0.1,0.2,0,1.5,2.5\n0,0.1,0.2,3,4.5,5.5\n1,0.3,0.4,0,1.5,2.5\n"  # 2 points, then 1
    path.write_text(",".join(columns) + "\n" + rows)
    assert prepare(path, columns, None, True, False) == {0, 1}
    path.write_text(",".join(columns) + "\n" + rows + "2,0.5,0.6,0,1.5,2.5\n2,0.5,0.6,3,4")
    assert prepare(path, columns, None, True, False) == {0, 1}  # pose 2 was torn: again
    assert path.read_text() == ",".join(columns) + "\n" + rows


def test_interrupt_then_resume_of_pixels_captures_each_pose_once(scene, files):
    class Interrupted(SimulatedLink):
        sent = 0

        def send(self, angles, duration):
            self.sent += 1
            if self.sent == 3:
                raise KeyboardInterrupt
            super().send(angles, duration)

    with pytest.raises(KeyboardInterrupt):
        capture(_options(files), Interrupted(_arm(scene), topics=("/image",)))
    result = capture(_options(files, resume=True), SimulatedLink(_arm(scene), topics=("/image",)))
    assert (result.resumed, result.written) == (2, 4)
    lines = (files / "px.csv").read_text().splitlines()[1:]
    counts = {p: sum(line.split(",")[0] == p for line in lines) for p in map(str, range(6))}
    assert counts == {str(k): 2 * 28 for k in range(6)}  # 2 images x 28 corners, nothing twice


def test_image_messages_become_arrays_whatever_their_encoding_and_row_padding():
    from types import SimpleNamespace

    from pinocal.ros.link import image_array

    grey = np.arange(12, dtype=np.uint8).reshape(3, 4)
    padded = np.hstack([grey, np.zeros((3, 2), np.uint8)])  # step 6 > width 4
    msg = SimpleNamespace(encoding="mono8", height=3, width=4, step=6, is_bigendian=0,
                          data=padded.tobytes())  # fmt: skip
    assert np.array_equal(image_array(msg), grey)
    bgr = np.arange(36, dtype=np.uint8).reshape(3, 4, 3)
    rgb = SimpleNamespace(encoding="rgb8", height=3, width=4, step=12, is_bigendian=0,
                          data=bgr[..., ::-1].tobytes())  # fmt: skip
    assert np.array_equal(image_array(rgb), bgr)
    deep = np.arange(12, dtype=">u2").reshape(3, 4)
    big = SimpleNamespace(encoding="mono16", height=3, width=4, step=8, is_bigendian=1,
                          data=deep.tobytes())  # fmt: skip
    assert np.array_equal(image_array(big), deep.astype(np.uint16))
    with pytest.raises(InvalidInput, match="encoding 'yuv422' not supported; valid: mono8"):
        image_array(SimpleNamespace(encoding="yuv422"))
