"""What each observation kind's frames, sensor, errors and units are called, for people.

The summary of ``pinocal calibrate``, ``calibration.json``'s labels, the HTML report and the
Meshcat viewer say "camera" only for the camera kinds, "tracker" and "tool" or "marker body" for
the tracker kinds, and give each figure the unit its kind measures (``px`` for image points, no
angle for marker positions). This module itself imports nothing heavy (the summary of a record
reads it by the record's ``observation``). Each kind class carries its entry
(:attr:`pinocal.observations.base.ObservationKind.words`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from pinocal.exceptions import InvalidName


@dataclass(frozen=True)
class Words:
    """A kind's vocabulary.

    Attributes:
        sensor: What measures: ``camera`` or ``tracker``.
        fixed_frame: The frame fixed in the cell whose pose is estimated: ``target`` or
            ``tracker``.
        measured_frame: The frame on the arm the sensor sees: ``camera frame``, ``tool frame``
            or ``marker body``.
        measured: What one row measures, as a noun phrase (``the target pose in the camera``).
        noise_units: Units of the sensor noise, in order: ``("mm", "deg")`` for poses,
            ``("mm",)`` for marker positions, ``("px",)`` for image points.
    """

    sensor: str
    fixed_frame: str
    measured_frame: str
    measured: str
    noise_units: tuple[str, ...]

    @property
    def has_angles(self) -> bool:
        """Whether the sensor measures an orientation (its noise and errors have an angle)."""
        return "deg" in self.noise_units

    @property
    def length_unit(self) -> str:
        """Unit of a measured coordinate's error: ``mm`` or ``px``."""
        return self.noise_units[0]

    def as_dict(self) -> dict:
        """The labels as JSON (``labels`` of calibration.json)."""
        return {**asdict(self), "noise_units": list(self.noise_units)}


#: The vocabulary of every observation kind, by its command-line name.
WORDS: dict[str, Words] = {
    "target-in-camera": Words(
        "camera", "target", "camera frame", "the target pose in the camera", ("mm", "deg")
    ),
    "tool-in-tracker": Words(
        "tracker", "tracker", "tool frame", "the tool pose in the tracker", ("mm", "deg")
    ),
    "point-in-tracker": Words(
        "tracker", "tracker", "marker body", "the marker positions in the tracker", ("mm",)
    ),
    "pixels": Words("camera", "target", "camera frame", "the target points in the image", ("px",)),
}

#: Solvers in words, by ``--method``.
SOLVERS = {
    "lm": "Levenberg-Marquardt",
    "pso": "particle swarm",
    "pso+lm": "particle swarm, then Levenberg-Marquardt",
}


def words(observation: str) -> Words:
    """The vocabulary of the kind ``observation``.

    Raises:
        InvalidName: Not a kind (the message lists the valid ones).
    """
    if observation not in WORDS:
        raise InvalidName("observation kind", observation, tuple(WORDS))
    return WORDS[observation]


def formulation_words(formulation: str, observation: str) -> str:
    """A residual formulation in words: ``absolute, tracker pose estimated`` for ``plate``."""
    if formulation == "plate":
        fixed = words(observation).fixed_frame
        points = " and marker positions" if observation == "point-in-tracker" else ""
        return f"absolute, {fixed} pose{points} estimated"
    return {"adjacent": "relative poses of adjacent configurations",
            "all-pairs": "relative poses of all pairs"}.get(formulation, formulation)  # fmt: skip


def solver_words(method: str) -> str:
    """``lm (Levenberg-Marquardt)``: a solver's name and what it is."""
    return f"{method} ({SOLVERS[method]})" if method in SOLVERS else method


def noise_words(sigma_position: float, sigma_angle_deg: float | None, observation: str,
                spec: str = "g") -> str:  # fmt: skip
    """A sensor noise in its kind's units: ``0.8 mm, 0.1 deg``, ``0.8 mm`` or ``0.5 px``.

    Args:
        sigma_position: Position noise per axis [mm], or [px] for image points.
        sigma_angle_deg: Angle noise [deg] (left out for kinds that measure no angle).
        observation: The kind.
        spec: Format of the numbers.
    """
    w = words(observation)
    text = f"{sigma_position:{spec}} {w.length_unit}"
    if w.has_angles and sigma_angle_deg is not None:
        text += f", {sigma_angle_deg:{spec}} deg"
    return text
