"""ROS 2 and ROS 1 bags (via the pure-Python ``rosbags``): joint states, images, camera_info.

A recorded calibration session moves the arm, stops, takes images, and moves on. The static
configurations are the stretches where every joint stays within ``tolerance`` of the stretch's
first joint state for at least ``min_still`` seconds; each gives one configuration (the mean joint
state) and the image nearest the middle of the stretch. Topics are found by message type when not
named: ``sensor_msgs/JointState``, ``sensor_msgs/Image`` or ``CompressedImage``, ``CameraInfo``.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.vision.intrinsics import Intrinsics, from_camera_info

log = logging.getLogger(__name__)

if TYPE_CHECKING:
    from rosbags.interfaces import Connection

JOINT_STATE = ("sensor_msgs/msg/JointState", "sensor_msgs/JointState")
IMAGE = ("sensor_msgs/msg/Image", "sensor_msgs/Image")
COMPRESSED = ("sensor_msgs/msg/CompressedImage", "sensor_msgs/CompressedImage")
CAMERA_INFO = ("sensor_msgs/msg/CameraInfo", "sensor_msgs/CameraInfo")


@dataclass(frozen=True)
class StillOptions:
    """When the arm counts as still.

    Attributes:
        tolerance: Largest joint motion within a still stretch [rad or m].
        min_still: Shortest still stretch [s].
    """

    tolerance: float = 1e-3
    min_still: float = 0.5


@dataclass(frozen=True)
class BagSession:
    """The static configurations of a bag.

    Attributes:
        joint_names: The joint state's joint names.
        joints: Mean joint values of each static configuration, shape (N, n) [rad or m].
        images: One image per configuration (grey or BGR uint8).
        stamps: Bag time of each image [ns].
        intrinsics: From the first camera_info message (None if the bag has none).
    """

    joint_names: tuple[str, ...]
    joints: np.ndarray
    images: tuple[np.ndarray, ...]
    stamps: tuple[int, ...]
    intrinsics: Intrinsics | None


def _typestore(path: Path):  # noqa: ANN202 - rosbags type
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC if path.suffix == ".bag" else Stores.ROS2_HUMBLE)


def _topic(
    connections: Sequence[Connection], types: Sequence[str], name: str | None, what: str
) -> Connection | None:
    if name is not None:
        match = [c for c in connections if c.topic == name]
        if not match:
            raise InvalidName(f"{what} topic", name, sorted({c.topic for c in connections}))
        return match[0]
    match = [c for c in connections if c.msgtype in types]
    return match[0] if match else None


def image_from_message(message: Any, msgtype: str) -> np.ndarray:  # a deserialised rosbags msg
    """The pixels of a sensor_msgs Image (mono8/16, bgr8, rgb8) or CompressedImage."""
    import cv2

    data = np.asarray(message.data, dtype=np.uint8)
    if msgtype in COMPRESSED:
        image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
        if image is None:
            raise InvalidInput(f"a compressed image of type {msgtype} cannot be decoded")
        return cast(np.ndarray, image)
    h, w, encoding = int(message.height), int(message.width), str(message.encoding)
    rows = data.reshape(h, int(message.step))
    if encoding in ("mono8", "8UC1"):
        return np.ascontiguousarray(rows[:, :w])
    if encoding in ("mono16", "16UC1"):
        dtype = ">u2" if message.is_bigendian else "<u2"
        return (rows[:, : 2 * w].copy().view(dtype).astype(np.float64) / 257).astype(np.uint8)
    if encoding in ("bgr8", "rgb8"):
        image = np.ascontiguousarray(rows[:, : 3 * w].reshape(h, w, 3))
        return image if encoding == "bgr8" else image[:, :, ::-1].copy()
    raise InvalidInput(f"image encoding {encoding!r}; valid: mono8, mono16, bgr8, rgb8")


def still_stretches(
    stamps: np.ndarray, joints: np.ndarray, options: StillOptions = StillOptions()
) -> list[tuple[int, int]]:
    """(first, last) joint-state indices of each stretch where the arm is still."""
    out, start = [], 0
    for k in range(1, len(stamps) + 1):
        if k == len(stamps) or np.abs(joints[k] - joints[start]).max() > options.tolerance:
            if (stamps[k - 1] - stamps[start]) * 1e-9 >= options.min_still:
                out.append((start, k - 1))
            start = k
    return out


def read_bag(
    path: str | Path,
    image_topic: str | None = None,
    joints_topic: str | None = None,
    info_topic: str | None = None,
    options: StillOptions = StillOptions(),
) -> BagSession:
    """The static configurations of a ROS 2 bag folder or a ROS 1 ``.bag`` file.

    Raises:
        InvalidInput: No joint states, no images, or no still stretch with an image.
        InvalidName: A named topic that is not in the bag (the message lists its topics).
    """
    from rosbags.highlevel import AnyReader

    path = Path(path)
    if not path.exists():
        raise InvalidInput(f"bag {path} does not exist")
    with AnyReader([path], default_typestore=_typestore(path)) as reader:
        connections = list(reader.connections)
        joints_conn = _topic(connections, JOINT_STATE, joints_topic, "joint state")
        image_conn = _topic(connections, IMAGE + COMPRESSED, image_topic, "image")
        info_conn = _topic(connections, CAMERA_INFO, info_topic, "camera_info")
        if joints_conn is None or image_conn is None:
            raise InvalidInput(
                f"bag {path}: needs a sensor_msgs JointState and an Image topic; topics: "
                + ", ".join(f"{c.topic} ({c.msgtype})" for c in connections)
            )
        names: tuple[str, ...] = ()
        t_joints: list[int] = []
        q: list[np.ndarray] = []
        for _, t, raw in reader.messages(connections=[joints_conn]):
            message: Any = reader.deserialize(raw, joints_conn.msgtype)  # a JointState
            names = names or tuple(message.name)
            order = [list(message.name).index(n) for n in names]
            t_joints.append(t)
            q.append(np.asarray(message.position, dtype=float)[order])
        intrinsics = None
        if info_conn is not None:
            for _, _, raw in reader.messages(connections=[info_conn]):
                intrinsics = from_camera_info(reader.deserialize(raw, info_conn.msgtype))
                break
        t_images = [t for _, t, _ in reader.messages(connections=[image_conn])]
        stretches = still_stretches(np.array(t_joints), np.array(q), options)
        wanted: dict[int, tuple[int, int]] = {}
        times = np.array(t_images)
        for first, last in stretches:
            inside = np.flatnonzero((times >= t_joints[first]) & (times <= t_joints[last]))
            if inside.size:
                middle = 0.5 * (t_joints[first] + t_joints[last])
                wanted[int(inside[np.argmin(np.abs(times[inside] - middle))])] = (first, last)
        images: list[np.ndarray] = []
        stamps: list[int] = []
        joints: list[np.ndarray] = []
        for index, (_, t, raw) in enumerate(reader.messages(connections=[image_conn])):
            if index in wanted:
                first, last = wanted[index]
                try:
                    message = reader.deserialize(raw, image_conn.msgtype)
                    images.append(image_from_message(message, image_conn.msgtype))
                except InvalidInput as exc:  # one bad image is skipped, not fatal
                    log.warning("bag %s: image at %d ns skipped: %s", path, int(t), exc)
                    continue
                stamps.append(int(t))
                joints.append(np.mean(q[first : last + 1], axis=0))
    if not images:
        raise InvalidInput(
            f"bag {path}: no still stretch (joints within {options.tolerance} for "
            f"{options.min_still} s) with an image"
        )
    return BagSession(names, np.array(joints), tuple(images), tuple(stamps), intrinsics)


def write_bag(
    path: str | Path,
    joint_names: Sequence[str],
    joint_stamps: Sequence[int],
    joints: np.ndarray,
    image_stamps: Sequence[int],
    images: Sequence[np.ndarray],
    intrinsics: Intrinsics | None = None,
    ros1: bool = False,
) -> Path:
    """Write joint states, mono8 images and camera_info to a bag (tests and simulation).

    Args:
        path: A new ROS 2 bag folder, or a ROS 1 ``.bag`` file when ``ros1``.
        joint_names: Joint names of the joint states.
        joint_stamps, image_stamps: Bag times [ns].
        joints: Joint values at ``joint_stamps``, shape (T, n).
        images: Grey uint8 images at ``image_stamps``.
        intrinsics: Written as one camera_info per image when given.
    """
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import Writer as Writer2

    path = Path(path)
    store = _typestore(path if not ros1 else path.with_suffix(".bag"))
    types = store.types
    ns = "msg/"  # rosbags names ROS 1 types the ROS 2 way too
    T = types[f"sensor_msgs/{ns}JointState"]
    Img = types[f"sensor_msgs/{ns}Image"]
    Info = types[f"sensor_msgs/{ns}CameraInfo"]
    Header, Time = types[f"std_msgs/{ns}Header"], types["builtin_interfaces/msg/Time"]
    Roi = types[f"sensor_msgs/{ns}RegionOfInterest"]

    def header(t: int, frame: str):  # noqa: ANN202
        stamp = Time(sec=int(t // 10**9), nanosec=int(t % 10**9))
        return Header(seq=0, stamp=stamp, frame_id=frame) if ros1 else Header(stamp, frame)

    serialize = store.serialize_ros1 if ros1 else store.serialize_cdr
    writer = Writer1(path) if ros1 else Writer2(path, version=8)
    with writer:
        kw = {"typestore": store}
        c_joints = writer.add_connection("/joint_states", T.__msgtype__, **kw)
        c_image = writer.add_connection("/camera/image_raw", Img.__msgtype__, **kw)
        c_info = writer.add_connection("/camera/camera_info", Info.__msgtype__, **kw)
        zeros = np.zeros(len(joint_names))
        for t, q in zip(joint_stamps, joints, strict=True):
            message = T(header(t, ""), list(joint_names), np.asarray(q, float), zeros, zeros)
            writer.write(c_joints, int(t), serialize(message, T.__msgtype__))
        for t, image in zip(image_stamps, images, strict=True):
            h, w = image.shape
            data = np.ascontiguousarray(image, dtype=np.uint8).ravel()
            message = Img(header(t, "camera_optical_frame"), h, w, "mono8", 0, w, data)
            writer.write(c_image, int(t), serialize(message, Img.__msgtype__))
            if intrinsics is not None:
                K = intrinsics.K.ravel()
                P = np.hstack([intrinsics.K, np.zeros((3, 1))]).ravel()
                model = "plumb_bob" if intrinsics.model == "none" else intrinsics.model
                d = intrinsics.dist if intrinsics.distortion else np.zeros(5)
                fields = dict(header=header(t, "camera_optical_frame"), height=h, width=w,
                              distortion_model=model, binning_x=0, binning_y=0,
                              roi=Roi(0, 0, 0, 0, False))  # fmt: skip
                if ros1:
                    fields.update(D=d, K=K, R=np.eye(3).ravel(), P=P)
                else:
                    fields.update(d=d, k=K, r=np.eye(3).ravel(), p=P)
                writer.write(c_info, int(t), serialize(Info(**fields), Info.__msgtype__))
    return path
