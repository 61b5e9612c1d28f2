"""What a measurement is: one module per observation kind, and the measurement file.

Every kind follows :class:`~pinocal.observations.base.ObservationKind`: residual, its Jacobian
through the measured frame's pose, nuisance unknowns, noise in the sensor's frame, initial guess.

The kinds' modules are imported on first use (:data:`KINDS` on look-up, the classes by module
``__getattr__``): a target-in-camera file does not load the pixels kind and :mod:`pinocal.vision`.
"""

from __future__ import annotations

from collections.abc import Iterator, MutableMapping
from typing import TYPE_CHECKING

from pinocal.lazy import lazy_names
from pinocal.observations.base import Nuisance, ObservationKind

if TYPE_CHECKING:  # for type checkers and IDEs; at run time the names come from __getattr__
    from pinocal.observations.pixels import Pixels
    from pinocal.observations.point_in_tracker import PointInTracker
    from pinocal.observations.target_in_camera import TargetInCamera, check_formulation
    from pinocal.observations.tool_in_tracker import ToolInTracker

# public name -> the module of this package that defines it
_SOURCES = {
    "TargetInCamera": "target_in_camera",
    "check_formulation": "target_in_camera",
    "ToolInTracker": "tool_in_tracker",
    "PointInTracker": "point_in_tracker",
    "Pixels": "pixels",
}


class _Kinds(MutableMapping[str, type[ObservationKind]]):
    """Kind classes by their command-line name, each module imported when its kind is looked up
    (``KINDS[name]``); ``in``, iteration and ``len`` import nothing."""

    def __init__(self, names: dict[str, str]) -> None:
        """``names``: kind name -> its class's name in :data:`_SOURCES`."""
        self._entries: dict[str, type[ObservationKind] | str] = dict(names)

    def __getitem__(self, name: str) -> type[ObservationKind]:
        entry = self._entries[name]
        if isinstance(entry, str):
            entry = self._entries[name] = __getattr__(entry)
        return entry

    def __setitem__(self, name: str, kind: type[ObservationKind]) -> None:
        self._entries[name] = kind

    def __delitem__(self, name: str) -> None:
        del self._entries[name]

    def __contains__(self, name: object) -> bool:  # Mapping's would look the kind up
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"KINDS({list(self._entries)})"


#: Observation kinds by their command-line name: the registry a new kind's class is added to
#: (each name is its class's ``name``; tests/test_layout.py checks it).
KINDS: MutableMapping[str, type[ObservationKind]] = _Kinds(
    {
        "target-in-camera": "TargetInCamera",
        "tool-in-tracker": "ToolInTracker",
        "point-in-tracker": "PointInTracker",
        "pixels": "Pixels",
    }
)
#: The kind of a problem that names none: a camera on the arm seeing a fixed target.
DEFAULT_KIND = "target-in-camera"
#: Kinds that report a full pose (x, y, z, qx, qy, qz, qw) per configuration.
POSE_KINDS = ("target-in-camera", "tool-in-tracker")

__all__ = [
    "DEFAULT_KIND",
    "KINDS",
    "POSE_KINDS",
    "Nuisance",
    "ObservationKind",
    "Pixels",
    "PointInTracker",
    "TargetInCamera",
    "ToolInTracker",
    "check_formulation",
]


__getattr__, __dir__ = lazy_names(__name__, _SOURCES, globals(), __all__, "pinocal.observations.")
