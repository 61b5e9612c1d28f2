"""Subsets of an error model's directions: fewer parameters where the data are few.

A generic model perturbs every joint placement in all six directions; on a few dozen real
postures the weakest of them fit noise. The D-H-like directions (what a D-H/Hayati table
parameterises: rotation about and translation along a joint's own z axis, translation along and
rotation about its x) carry most of a real arm's geometric error.
"""

from __future__ import annotations

from collections.abc import Sequence

from pinocal.model.error_models.base import ErrorModel

#: Subsets of a generic model's directions: the D-H-like ones of each joint placement (rotation
#: about and translation along the joint's z, translation along and rotation about its x), and
#: the measured frame's whole mount.
DIRECTIONS = {"D-H directions": (".rz", ".tz", ".tx", ".rx")}


def restricted(model: ErrorModel, free: Sequence[int], directions: str | None) -> tuple[int, ...]:
    """The parameters of ``free`` in ``directions`` (the mount and any joint compliance always:
    directions restrict the geometry), all for None."""
    if directions is None:
        return tuple(free)
    suffixes = (*DIRECTIONS[directions], ".compliance")
    names = model.names
    return tuple(i for i in free if "_mount." in names[i] or names[i].endswith(suffixes))
