"""The corrected URDF: the calibrated placements written back with yourdfpy.

Pinocchio stores a joint placement relative to its parent *joint*, through any fixed joints in
between, while a URDF joint origin is relative to its parent *link*. A calibrated placement is
``M_j' = M_j · dM_j`` with ``dM_j = M_j^-1 M_j'``, so the URDF origin becomes ``O_j · dM_j``,
whatever fixed joints precede it. The camera mount correction goes into the fixed joint that
carries the camera link; if the camera frame is a link driven directly by a movable joint, or was
added with ``--camera-offset``, a new link ``<camera>_calibrated`` on a fixed joint holds it. Mesh
paths (``package://``) are kept as written.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.model.robot import Robot


def _load(path: Path):  # noqa: ANN202 (yourdfpy.URDF, imported lazily)
    import yourdfpy

    try:
        return yourdfpy.URDF.load(
            str(path),
            filename_handler=yourdfpy.filename_handler_null,
            load_meshes=False,
            load_collision_meshes=False,
            build_scene_graph=False,
        )
    except Exception as exc:  # yourdfpy raises many kinds on bad XML
        raise InvalidInput(f"{path}: yourdfpy cannot read the URDF ({exc})") from exc


def corrected_urdf(nominal: Robot, calibrated: Robot) -> tuple[str, str]:
    """URDF text of the calibrated robot, and the name of its camera link.

    Args:
        nominal: The robot as loaded from its URDF (``nominal.urdf`` is read, never written).
        calibrated: The same robot with calibrated placements (``ErrorModel.apply``).
    """
    import yourdfpy

    if nominal.urdf is None:
        raise InvalidInput("the nominal robot has no URDF file to correct")
    urdf = _load(nominal.urdf)
    joints = {joint.name: joint for joint in urdf.robot.joints}
    links = {link.name for link in urdf.robot.links}
    model, new = nominal.model, calibrated.model
    for j in range(1, model.njoints):
        correction = model.jointPlacements[j].actInv(new.jointPlacements[j])
        joints[model.names[j]].origin = joints[model.names[j]].origin @ correction.homogeneous
    fid = nominal.camera_frame_id
    frame, placement = model.frames[fid], new.frames[fid].placement
    parent = model.frames[frame.parentFrame]
    if frame.type == pin.FrameType.BODY and parent.type == pin.FrameType.FIXED_JOINT:
        correction = frame.placement.actInv(placement)
        joint = joints[parent.name]
        joint.origin = joint.origin @ correction.homogeneous
        return _text(urdf), frame.name
    body = frame if frame.type == pin.FrameType.BODY else parent
    if body.type != pin.FrameType.BODY or body.name not in links:
        raise InvalidInput(
            f"camera frame {frame.name!r} is not on a URDF link; choose a link as --camera-frame"
        )
    name = f"{frame.name}_calibrated"
    origin = body.placement.actInv(placement).homogeneous
    urdf.robot.links.append(yourdfpy.Link(name=name))
    urdf.robot.joints.append(
        yourdfpy.Joint(
            name=f"{name}_mount",
            type="fixed",
            parent=body.name,
            child=name,
            origin=np.array(origin),
        )
    )
    return _text(urdf), name


def _text(urdf) -> str:  # noqa: ANN001
    data = urdf.write_xml_string()
    return data.decode() if isinstance(data, bytes) else data
