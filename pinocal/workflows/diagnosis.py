"""Why a fit failed: the two commonest causes seen, each tested by a cheap refit of the data.

When the goodness-of-fit test or the plausibility guard rejects a calibration, two mistakes of a
first hour explain most cases, and each can be tested on the data themselves:

- **quaternions in w, x, y, z order** in the columns named ``qx, qy, qz, qw`` (what many tools
  write): the file is read again with the four columns taken as w, x, y, z;
- **a robot of the same joint names but other lengths** (ur5 data with ``--robot ur10``): the data
  are read again with every catalogued robot whose joints have the same names.

Each hypothesis is refitted with the measured frame's mount and the fixed frame only (the
``frames`` level, a few LM iterations): that is the nominal lengths' misfit, which a wrong robot
or a wrong quaternion order makes tens of times the noise, and the right one a few times at most.
The data's own fit at the same level is the reference; a hypothesis *explains* the data when its
residual is below a fifth of the reference's and below :data:`EXPLAINS` noise units.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pinocal.exceptions import PinocalError
from pinocal.fit.identifiability import analyse, consistent_problem
from pinocal.fit.problem import Problem, default_kw
from pinocal.fit.solvers import LMOptions, calibrate
from pinocal.fit.uncertainty import covariance
from pinocal.io import read_text_file
from pinocal.model.robot import Robot, load_robot
from pinocal.simulation.camera import NoiseModel

log = logging.getLogger(__name__)
#: Pose kinds whose files carry a quaternion (the hypotheses are tested on these).
POSE_KINDS = ("target-in-camera", "tool-in-tracker")
#: Residual [noise units] below which a hypothesis can explain the data (with the factor 5).
EXPLAINS = 20.0
#: The quaternion columns as written, and what they are read as under the w, x, y, z hypothesis.
WXYZ = {"qx": "qw", "qy": "qx", "qz": "qy", "qw": "qz"}


@dataclass(frozen=True)
class Hypothesis:
    """One cause tested on the data.

    Attributes:
        cause: The cause in words.
        residual_scale: Residual of the refit under it [noise units, 1 is the noise].
        explains: Whether it explains the data (see the module docstring).
        remedy: What to do if it does.
    """

    cause: str
    residual_scale: float
    explains: bool
    remedy: str


def frames_misfit(
    robot: Robot, text: str, source: str, kind: str, noise: NoiseModel
) -> float | None:
    """The residual [noise units] of the ``frames`` fit of a measurement text, or None when the
    text does not read or fit with this robot."""
    from pinocal.model.error_models.by_name import make_error_model
    from pinocal.observations.datafile import parse_measurements
    from pinocal.workflows.pipeline import start_parameters

    try:
        measurements = parse_measurements(text, robot, source, kind)
        model = make_error_model(robot, "frames")
        p0 = start_parameters(model, measurements, kind, "hand-eye")
        full = Problem(model, measurements, "plate", None, default_kw(noise), p0, kind)
        problem = full.with_free(analyse(consistent_problem(full)).free)
        result = calibrate(problem, "lm", lm=LMOptions(max_iterations=30))
        return float(covariance(problem, result.x, noise).residual_scale)
    except (PinocalError, ValueError, np.linalg.LinAlgError) as exc:
        log.debug("%s with %s: %s", source, robot.name, exc)
        return None


def with_wxyz_header(text: str) -> str | None:
    """The text with its quaternion columns renamed as if written w, x, y, z (None if it has no
    such header)."""
    head, sep, rest = text.partition("\n")
    cells = [c.strip() for c in head.split(",")]
    if not set(WXYZ) <= set(cells):
        return None
    return ",".join(WXYZ.get(c, c) for c in cells) + sep + rest


def same_joint_robots(robot: Robot) -> tuple[str, ...]:
    """Catalogued robots whose chain has the same joint names as this one's and other lengths,
    one name per geometry (the one its URDF file is named after: example-robot-data's ``ur3``
    loads ``ur5_robot.urdf``)."""
    from pinocal.model.catalogue import arm_names

    seen: list[tuple[str, Robot]] = [(robot.name, robot)]
    for name in arm_names():
        try:
            other = load_robot(name)
        except PinocalError:
            continue
        if other.joint_names != robot.joint_names:
            continue
        same = next((k for k, (_, r) in enumerate(seen) if _same_geometry(r, other)), None)
        if same is None:
            seen.append((name, other))
        elif same > 0 and other.urdf is not None and other.urdf.name.startswith(name):
            seen[same] = (name, other)  # the name of its URDF file
    return tuple(name for name, _ in seen[1:])


def _same_geometry(a: Robot, b: Robot) -> bool:
    pairs = zip(a.model.jointPlacements, b.model.jointPlacements, strict=True)
    return all(x.isApprox(y, 1e-9) for x, y in pairs)


def try_hypotheses(
    path: str | Path, robot: Robot, kind: str, noise: NoiseModel
) -> tuple[float | None, list[Hypothesis]]:
    """The data's own ``frames`` misfit and each hypothesis tested (see the module docstring)."""
    if kind not in POSE_KINDS:
        return None, []
    text = read_text_file(path, "measurement file")
    source = str(path)
    reference = frames_misfit(robot, text, source, kind, noise)
    if reference is None:
        return None, []
    tested = []
    wxyz = with_wxyz_header(text)
    if wxyz is not None:
        scale = frames_misfit(robot, wxyz, source, kind, noise)
        if scale is not None:
            tested.append(
                _hypothesis(
                    "quaternions written in w, x, y, z order (the columns qx, qy, qz, qw "
                    "read as w, x, y, z)",
                    scale,
                    reference,
                    "rename the columns qx, qy, qz, qw to qw, qx, qy, qz (the order is free)",
                )
            )
    frame = robot.camera_frame
    for name in same_joint_robots(robot):
        try:
            other = load_robot(name, frame)
        except PinocalError:
            other = load_robot(name)
        scale = frames_misfit(other, text, source, kind, noise)
        if scale is not None:
            tested.append(
                _hypothesis(
                    f"a robot of the same joint names but other lengths: {name}",
                    scale,
                    reference,
                    f"calibrate with --robot {name}",
                )
            )
    return reference, tested


def _hypothesis(cause: str, scale: float, reference: float, remedy: str) -> Hypothesis:
    explains = scale < reference / 5 and scale < EXPLAINS
    return Hypothesis(cause, scale, explains, remedy)


def diagnosis_text(reference: float | None, tested: list[Hypothesis], robot: Robot) -> str:
    """What was tested and what explains the data, in lines for the failure message."""
    if reference is None or not tested:
        return ""
    lines = [
        f"Tested on the data (the measured frame's mount and the fixed frame refitted, the "
        f"nominal lengths kept): with {robot.name} as given, the residual is {reference:.3g} "
        "times the noise;"
    ]
    for h in sorted(tested, key=lambda h: h.residual_scale):
        verdict = f"explains the data: {h.remedy}" if h.explains else "does not explain the data"
        lines.append(f"  - {h.cause}: {h.residual_scale:.3g} times the noise, {verdict}")
    if not any(h.explains for h in tested):
        lines.append("  neither explains it: see the likely causes above.")
    return "\n".join(lines)
