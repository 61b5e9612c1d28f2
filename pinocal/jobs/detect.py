"""Finding the target in images: the job behind ``pinocal detect``.

:func:`detect_job` reads the images (a folder with a joints file, or the still configurations of a
ROS bag) and detects the chessboard, ChArUco board or circle grid in each; nothing is written
until :meth:`Detections.write` (the pixels CSV, ``<stem>_report.json``, the contact sheet
``<stem>_sheet.png`` and, for a bag without ``intrinsics``, its ``<stem>_camera_info.yaml``).
Images where detection fails are listed, not fatal.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from pinocal.exceptions import InvalidInput
from pinocal.io import make_folders, speaks_python
from pinocal.jobs.base_options import OutputOptions
from pinocal.jobs.declare import option
from pinocal.jobs.keywords import normalise

if TYPE_CHECKING:
    import numpy as np


@dataclass(frozen=True, kw_only=True)
class DetectOptions(OutputOptions):
    """The options of ``pinocal detect``, each declared once as a field
    (:mod:`pinocal.jobs.declare`) by the name of its flag; one of ``images`` (with ``joints``)
    and ``bag``. Checked once, here, with the messages the command prints."""

    job: ClassVar[str] = "detect"
    images: Path | None = option(
        "--images", default=None, metavar="DIR", group="images or bag", help="folder of images"
    )
    bag: Path | None = option(
        "--bag", default=None, group="images or bag", help="ROS 2 bag folder or ROS 1 .bag file"
    )
    joints: Path | None = option(
        "--joints",
        default=None,
        help="CSV 'image, [pose,] <joint>...' [rad or m] (with --images)",
    )
    target: Path = option("--target", help="target file (JSON)")
    intrinsics: Path | None = option(
        "--intrinsics",
        default=None,
        help="camera_info / OpenCV YAML (checked against the image size; a bag's camera_info "
        "is written next to OUT when not given)",
    )
    image_topic: str | None = option(
        "--image-topic", default=None, help="bag image topic (default: the first Image topic)"
    )
    joints_topic: str | None = option(
        "--joints-topic", default=None, help="bag JointState topic (default: the first)"
    )
    still_tolerance: float = option(
        "--still-tolerance",
        default=1e-3,
        unit="rad or m",
        help="largest joint motion of a still configuration in a bag [rad or m] (default 1e-3)",
    )
    min_still: float = option(
        "--min-still", default=0.5, unit="s", help="shortest still stretch [s] (default 0.5)"
    )
    out: Path = option(
        "--out",
        help="pixels CSV to write (missing folders are made); <stem>_report.json and "
        "<stem>_sheet.png go beside it",
    )
    help_order: ClassVar[tuple[str, ...]] = (
        "images", "bag", "joints", "target", "intrinsics", "image_topic", "joints_topic",
        "still_tolerance", "min_still", "out",
    )  # fmt: skip

    def __post_init__(self) -> None:
        normalise(self)
        if (self.images is None) == (self.bag is None):
            raise InvalidInput("give one of images= (a folder) or bag= (a ROS bag)")
        if self.images is not None and self.joints is None:
            raise InvalidInput("--images needs --joints (CSV 'image, [pose,] <joint>...')")


@dataclass(frozen=True)
class Detections:
    """The target found (or not) in each image.

    Attributes:
        out: The pixels CSV :meth:`write` writes.
        joint_names: The joints of the configurations, in the columns' order.
        joints: Each image's configuration, shape (N, n_joints) [rad or m].
        poses: Each image's configuration number (the CSV's ``pose`` column).
        names: Each image's name (file name, or ``bag@stamp``).
        images: The images (for the contact sheet).
        detections: What was found in each (:class:`pinocal.vision.detect.Detection`).
        camera_info: A bag's camera intrinsics to write beside ``out`` (no ``intrinsics`` given),
            else None.
    """

    out: Path
    joint_names: tuple[str, ...]
    joints: np.ndarray
    poses: tuple[int, ...]
    names: tuple[str, ...]
    images: tuple[Any, ...]
    detections: tuple[Any, ...]
    camera_info: Any = None

    @property
    def failed(self) -> list[str]:
        """The images where the target was not detected."""
        return [name for name, d in zip(self.names, self.detections, strict=True) if d.message]

    @property
    def n_detected(self) -> int:
        """How many images the target was detected in."""
        return len(self.detections) - len(self.failed)

    @speaks_python
    def write(self, force: bool = False) -> Path:
        """Write the pixels CSV, its report, the contact sheet (and a bag's camera_info); an
        existing file is replaced only with ``force``. Returns the CSV's path."""
        from pinocal.io import check_outputs
        from pinocal.vision import detect as vision
        from pinocal.vision.intrinsics import write_intrinsics

        check_outputs(output_paths(self.out, self.camera_info is not None), force)
        make_folders(self.out.parent, self.out)  # as simulate's and calibrate's --out
        if self.camera_info is not None:
            write_intrinsics(camera_info_path(self.out), self.camera_info)
        vision.write_outputs(
            self.out,
            list(self.joint_names),
            self.joints,
            list(self.poses),
            list(self.names),
            list(self.images),
            list(self.detections),
        )
        return self.out


def camera_info_path(out: Path) -> Path:
    """Where a bag's camera_info goes: ``<stem>_camera_info.yaml`` beside the pixels CSV."""
    return out.with_name(out.stem + "_camera_info.yaml")


def output_paths(out: Path, camera_info: bool) -> list[Path]:
    """Every file ``detect`` writes: the pixels CSV, its report and contact sheet (and a bag's
    camera_info when no intrinsics are given: ``camera_info``)."""
    paths = [out, out.with_name(out.stem + "_report.json"), out.with_name(out.stem + "_sheet.png")]
    return paths + ([camera_info_path(out)] if camera_info else [])


def outputs(args: DetectOptions) -> list[Path]:
    """Every file the detection of ``args`` may write (a bag's camera_info without
    ``intrinsics``)."""
    return output_paths(args.out, args.bag is not None and args.intrinsics is None)


@speaks_python
def detect_job(args: DetectOptions) -> Detections:
    """``pinocal detect``: detect the target in every image (``args``: its options); write
    nothing."""
    from pinocal.io import check_outputs
    from pinocal.vision import detect as vision
    from pinocal.vision.intrinsics import read_intrinsics
    from pinocal.vision.targets import read_target

    check_outputs(outputs(args), args.force)  # before the images are read
    target = vision.check_detectable(read_target(args.target))  # before the images are read
    intrinsics = read_intrinsics(args.intrinsics) if args.intrinsics else None
    camera_info = None
    if args.images is not None:
        assert args.joints is not None  # checked by DetectOptions
        joint_names, joints, poses, names, images, detections = vision.detect_folder(
            args.images, args.joints, target
        )
    else:
        from pinocal.vision.bags import StillOptions, read_bag

        assert args.bag is not None  # one of images and bag: DetectOptions
        options = StillOptions(args.still_tolerance, args.min_still)
        session = read_bag(args.bag, args.image_topic, args.joints_topic, options=options)
        joint_names, joints, images = session.joint_names, session.joints, list(session.images)
        poses = list(range(len(images)))
        names = [f"{args.bag.name}@{t}" for t in session.stamps]
        detections = [vision.detect(image, target) for image in images]
        if intrinsics is None:
            camera_info = session.intrinsics
        intrinsics = intrinsics or session.intrinsics
    _check_size(intrinsics, list(names), list(images), list(detections))
    return Detections(
        args.out,
        tuple(joint_names),
        joints,
        tuple(poses),
        tuple(names),
        tuple(images),
        tuple(detections),
        camera_info,
    )


def _check_size(intrinsics, names: list[str], images: list, detections: list) -> None:  # noqa: ANN001
    """Every image read is of the size the intrinsics are for (when they say one); the blank
    placeholder of a missing or unreadable image is not checked."""
    from pinocal.vision.detect import NOT_READ

    if intrinsics is None or not intrinsics.width:
        return
    for name, image, found in zip(names, images, detections, strict=True):
        h, w = image.shape[:2]
        if found.message not in NOT_READ and (w, h) != (intrinsics.width, intrinsics.height):
            raise InvalidInput(
                f"{name}: the image is {w}x{h} px but the intrinsics are for "
                f"{intrinsics.width}x{intrinsics.height}"
            )
