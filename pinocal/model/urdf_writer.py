"""The corrected URDF: the input file's text with the calibrated joint origins rewritten.

Pinocchio stores a joint placement relative to its parent *joint*, through any fixed joints in
between, while a URDF joint origin is relative to its parent *link*. A calibrated placement is
``M_j' = M_j · dM_j`` with ``dM_j = M_j^-1 M_j'``, so the URDF origin becomes ``O_j · dM_j``,
whatever fixed joints precede it. The camera mount correction goes into the fixed joint that
carries the camera link; if the camera frame is a link driven directly by a movable joint, or was
added with ``--camera-offset``, a new link ``<camera>_calibrated`` on a fixed joint holds it.

Only the ``<origin>`` tags of the corrected joints change (and the added link and joint, before
``</robot>``): comments, element order, indentation, mesh paths and ``<gazebo>`` or
``<transmission>`` elements stay as written, so ``diff`` shows the calibration and nothing else.
The rpy angles written are, among those of the corrected rotation, the nearest to the original's:
``0 1.5708 0`` stays near ``0 1.5708 0`` instead of turning into ``-2.8 1.567 -2.8``.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import cast

import numpy as np
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.model.robot import Robot

#: Below this |log6(dM)| [m, rad] a correction is no correction: the origin is left as written.
UNCHANGED = 1e-15


def corrected_urdf(nominal: Robot, calibrated: Robot) -> tuple[str, str]:
    """URDF text of the calibrated robot, and the name of its camera link.

    Args:
        nominal: The robot as loaded from its URDF (``nominal.urdf`` is read, never written).
        calibrated: The same robot with calibrated placements (``ErrorModel.apply``).
    """
    if nominal.urdf is None:
        raise InvalidInput("the nominal robot has no URDF file to correct")
    text = _read(nominal.urdf)
    origins = _joint_origins(text, nominal.urdf)
    model, new = nominal.model, calibrated.model
    for j in range(1, model.njoints):
        correction = model.jointPlacements[j].actInv(new.jointPlacements[j])
        text = _correct(text, model.names[j], origins, correction)
    fid = nominal.camera_frame_id
    frame, placement = model.frames[fid], new.frames[fid].placement
    parent = model.frames[frame.parentFrame]
    if frame.type == pin.FrameType.BODY and parent.type == pin.FrameType.FIXED_JOINT:
        if parent.name in origins:
            text = _correct(text, parent.name, origins, frame.placement.actInv(placement))
            return text, frame.name
    body = frame if frame.type == pin.FrameType.BODY else parent
    links = {link.get("name") for link in ET.fromstring(text).iter("link")}
    if body.type != pin.FrameType.BODY or body.name not in links:
        raise InvalidInput(
            f"camera frame {frame.name!r} is not on a URDF link; choose a link as --camera-frame"
        )
    name = f"{frame.name}_calibrated"
    return _add_mount(text, body.name, name, body.placement.actInv(placement)), name


def add_marker_links(text: str, parent: str, points: dict[str, list[float]]) -> str:
    """The URDF text with a link ``<parent>_marker_<id>`` on a fixed joint per marker.

    Args:
        text: URDF text (e.g. from :func:`corrected_urdf`).
        parent: The link of the measured frame the markers are fixed to.
        points: Marker id -> position [x, y, z] in ``parent`` [m].
    """
    for marker, xyz in points.items():
        origin = pin.SE3(np.eye(3), np.asarray(xyz, dtype=float))
        text = _add_mount(text, parent, f"{parent}_marker_{marker}", origin)
    return text


def add_target_link(text: str, parent: str, pose: pin.SE3) -> tuple[str, str]:
    """The URDF text with a link ``<parent>_target`` on a fixed joint at the target's pose in
    link ``parent`` (a target that rides on the robot), and that link's name."""
    name = f"{parent}_target"
    return _add_mount(text, parent, name, pose), name


def _read(path: Path) -> str:
    try:
        text = path.read_bytes().decode("utf-8")  # no newline translation: CRLF files stay CRLF
        ET.fromstring(text.encode("utf-8"))
    except OSError as exc:
        raise InvalidInput(f"{path}: cannot read the URDF ({exc.strerror})") from exc
    except (ET.ParseError, UnicodeDecodeError) as exc:
        raise InvalidInput(f"{path}: not a well-formed URDF ({exc})") from exc
    return text


def _joint_origins(text: str, path: Path) -> dict[str, pin.SE3]:
    """The origin of every URDF joint, {name: O_j} (identity where there is no ``<origin>``)."""
    out: dict[str, pin.SE3] = {}
    for joint in ET.fromstring(text.encode("utf-8")).findall("joint"):  # not <transmission>'s
        origin = joint.find("origin")
        xyz = _floats(origin, "xyz", path) if origin is not None else np.zeros(3)
        rpy = _floats(origin, "rpy", path) if origin is not None else np.zeros(3)
        name = cast(str, joint.get("name"))  # a URDF <joint> has a name (URDF schema)
        out[name] = pin.SE3(pin.rpy.rpyToMatrix(*rpy), xyz)
    return out


def _floats(origin: ET.Element, key: str, path: Path) -> np.ndarray:
    try:
        values = np.array([float(v) for v in origin.get(key, "0 0 0").split()])
    except ValueError:
        values = np.array([])
    if values.shape != (3,):
        raise InvalidInput(f"{path}: origin {key}={origin.get(key)!r} is not 3 numbers")
    return values


def _correct(text: str, joint: str, origins: dict[str, pin.SE3], correction: pin.SE3) -> str:
    """The text with joint ``joint``'s origin set to ``O_j · correction``."""
    if np.linalg.norm(pin.log6(correction).vector) <= UNCHANGED:
        return text
    if joint not in origins:
        raise InvalidInput(f"joint {joint!r} of the model is not in the URDF")
    element = _element_span(text, "joint", joint)
    start, end = element
    body = text[start:end]
    new = origins[joint] * correction
    tags = re.finditer(r"<origin\b[^>]*?/?>", body)
    tag = next((m for m in tags if not _in_comment(body, m.start())), None)
    if tag is None:  # no <origin>: identity; insert one as the joint's first child
        opening = re.match(r"<joint\b[^>]*>", body)
        assert opening is not None  # body is the span of a <joint ...> element
        indent = _child_indent(body, text, start)
        origin = f'{indent}<origin xyz="{_xyz(new)}" rpy="{_rpy(new, np.zeros(3))}"/>'
        body = body[: opening.end()] + _newline(text) + origin + body[opening.end() :]
        return text[:start] + body + text[end:]
    old_rpy = pin.rpy.matrixToRpy(origins[joint].rotation)
    old_rpy = _old_rpy(tag.group(0), old_rpy)
    origin = _set_attribute(tag.group(0), "xyz", _xyz(new))
    origin = _set_attribute(origin, "rpy", _rpy(new, old_rpy))
    body = body[: tag.start()] + origin + body[tag.end() :]
    return text[:start] + body + text[end:]


def _element_span(text: str, kind: str, name: str) -> tuple[int, int]:
    """Start and end of the ``<kind name="name" type=...> ... </kind>`` element in the text.

    The ``type`` attribute tells a URDF joint from a ``<transmission>``'s ``<joint>`` reference.
    """
    pattern = rf"<{kind}\b[^>]*\bname\s*=\s*([\"']){re.escape(name)}\1[^>]*?(/?)>"
    for match in re.finditer(pattern, text):
        if _in_comment(text, match.start()) or not re.search(r"\btype\s*=", match.group(0)):
            continue
        if match.group(2):
            return match.start(), match.end()
        close = text.find(f"</{kind}>", match.end())
        return match.start(), close + len(f"</{kind}>")
    raise InvalidInput(f"{kind} {name!r} not found in the URDF text")


def _in_comment(text: str, position: int) -> bool:
    return text.rfind("<!--", 0, position) > text.rfind("-->", 0, position)


def _child_indent(body: str, text: str, start: int) -> str:
    """Indentation of a joint's children: that of its second line, else its own plus two."""
    lines = body.splitlines()
    if len(lines) > 1 and lines[1].strip():
        return lines[1][: len(lines[1]) - len(lines[1].lstrip())]
    line_start = text.rfind("\n", 0, start) + 1
    return text[line_start:start] + "  "


def _old_rpy(tag: str, fallback: np.ndarray) -> np.ndarray:
    match = re.search(r"\brpy\s*=\s*([\"'])(.*?)\1", tag)
    if match is None:
        return np.zeros(3)
    try:
        return np.array([float(v) for v in match.group(2).split()])
    except ValueError:
        return fallback


def _set_attribute(tag: str, key: str, value: str) -> str:
    """The tag with attribute ``key`` set to ``value`` (in place if present, else appended)."""
    pattern = rf"(\b{key}\s*=\s*)([\"'])(.*?)\2"
    if re.search(pattern, tag):
        return re.sub(pattern, lambda m: f"{m.group(1)}{m.group(2)}{value}{m.group(2)}", tag)
    closing = "/>" if tag.endswith("/>") else ">"
    head = tag[: -len(closing)]
    space = head[len(head.rstrip()) :]  # keep "<origin xyz='0 0 0' />" spacing
    return f'{head.rstrip()} {key}="{value}"{space}{closing}'


def _number(v: float) -> str:
    text = f"{v:.12g}"
    return "0" if text in ("-0", "0") else text


def _xyz(M: pin.SE3) -> str:
    return " ".join(_number(v) for v in M.translation)


def _rpy(M: pin.SE3, near: np.ndarray) -> str:
    return " ".join(_number(v) for v in nearest_rpy(M.rotation, near))


def nearest_rpy(R: np.ndarray, near: np.ndarray) -> np.ndarray:
    """The roll, pitch, yaw [rad] of R (URDF convention) nearest to ``near``.

    R has two rpy triples, ``(r, p, y)`` and ``(r + pi, pi - p, y + pi)``, each up to 2 pi per
    angle; at pitch +-pi/2 (gimbal lock) only ``y - r`` (or ``y + r``) is defined, and the
    triple nearest to ``near`` on that line is taken.
    """
    near = np.asarray(near, dtype=float)
    r, p, y = pin.rpy.matrixToRpy(R)
    if abs(math.cos(p)) < 1e-12:  # gimbal lock: y - s r fixed, s the sign of sin p
        s = 1.0 if math.sin(p) > 0 else -1.0
        c = y - s * r
        # Nearest point to near on the line y - s r = c + 2 pi k.
        k = round(((near[2] - s * near[0]) - c) / (2 * math.pi))
        c += 2 * math.pi * k
        shift = (near[2] - s * near[0] - c) / 2
        roll = near[0] + s * shift
        return np.array([roll, near[1] + _wrap(p - near[1]), c + s * roll])
    branches = ([r, p, y], [r + math.pi, math.pi - p, y + math.pi])
    candidates = [near + [_wrap(a - b) for a, b in zip(rpy, near, strict=True)] for rpy in branches]
    return min(candidates, key=lambda rpy: float(np.linalg.norm(rpy - near)))


def _wrap(angle: float) -> float:
    """The angle in [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def _add_mount(text: str, parent: str, name: str, origin: pin.SE3) -> str:
    """The text with a link ``name`` on a fixed joint at ``origin`` from link ``parent``."""
    end = text.rfind("</robot>")
    if end < 0:
        raise InvalidInput("the URDF has no </robot> closing tag")
    first = re.search(r"^([ \t]*)<(link|joint)\b", text, re.MULTILINE)
    indent = first.group(1) if first else "  "
    inner = indent * 2 if indent else "  "
    lines = [
        f'{indent}<link name="{name}"/>',
        f'{indent}<joint name="{name}_mount" type="fixed">',
        f'{inner}<parent link="{parent}"/>',
        f'{inner}<child link="{name}"/>',
        f'{inner}<origin xyz="{_xyz(origin)}" rpy="{_rpy(origin, np.zeros(3))}"/>',
        f"{indent}</joint>",
    ]
    line_start = text.rfind("\n", 0, end) + 1
    newline = _newline(text)
    return text[:line_start] + newline.join(lines) + newline + text[line_start:]


def _newline(text: str) -> str:
    """The file's line ending, ``\\r\\n`` or ``\\n``."""
    return "\r\n" if "\r\n" in text else "\n"
