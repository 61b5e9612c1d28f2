"""Using a calibrated joint compliance at run time: predict poses, compensate commands.

A URDF cannot carry compliance, so ``pinocal calibrate`` writes it beside the corrected URDF, as
the ``compliance`` block of ``calibration.json``::

    "compliance": {
      "joints": {
        "shoulder_lift_joint": {"value": 1.2e-05, "standard_error": 3.1e-08,
                                "unit": "rad/(N m)", "estimated": true},
        "shoulder_pan_joint": {"value": 0.0, "standard_error": null,
                               "unit": "rad/(N m)", "estimated": false},
        ...
      },
      "gravity": [0.0, 0.0, -9.81],
      "payload": {"mass": 2.0, "com": [0.0, 0.0, 0.08], "frame": "tool0"},
      "definition": "q' = q + c * tau_g(q), tau_g the torque gravity exerts ..."
    }

- ``joints``: one entry per joint of the calibrated chain: ``value`` the compliance c_j
  [rad/(N m)] (``m/N`` for a prismatic joint), ``standard_error`` (null when not estimated),
  ``unit``, ``estimated`` (false: not identifiable from the data, held at ``value``). A joint of
  the robot that is not listed is rigid (c = 0).
- ``gravity``: the gravity vector in the robot's base [m/s^2] used for τ_g.
- ``payload``: null, or the point mass carried by the measured frame: ``mass`` [kg], ``com`` its
  centre of mass [m] in the frame ``frame`` (null: the robot's measured frame).

The arm under gravity reaches ``q' = q + c ⊙ τ_g(q)`` for joint readings q
(:mod:`pinocal.model.error_models.compliance`). The torques are those of the robot given here
(:func:`gravity_model`): give the robot that was calibrated (the nominal URDF and measured frame,
as given to ``pinocal calibrate``), whose τ_g the fit used; the corrected URDF gives the same to
second order (its geometry differs by mm, its inertias are the same).

When it matters: deflections are c·τ_g, e.g. 1e-5 rad/(N m) under 100 N m is 1 mrad, 1 mm at 1 m
reach; they change with the configuration and the payload, so no geometric correction absorbs
them. Use :func:`predict_poses` where the arm is *measured* (where is the tool at these readings?)
and :func:`compensate` where it is *commanded* (which command reaches this target?). With ROS,
compensate the joint trajectory's points before sending them to the controller (``pinocal
compensate`` on a CSV of the planned joint values, or :func:`compensate` in the node that sends the
goal), and keep reporting the encoder readings unchanged: the joint encoders measure q, not q'.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from pinocal.exceptions import InvalidInput, InvalidName, NotConverged
from pinocal.io import read_text_file
from pinocal.joint_table import format_joint_table, read_joint_table, within_limits
from pinocal.model.error_models.compliance import (
    SUFFIX,
    CompliantErrorModel,
    Payload,
    check_gravity,
    compliance_units,
    deflected,
    gravity_model,
    gravity_torques,
)
from pinocal.model.kinematics import PoseStack
from pinocal.model.robot import (
    Robot,
    angles_from_configuration,
    camera_pose,
    configuration_from_angles,
)

log = logging.getLogger(__name__)

DEFINITION = (
    "q' = q + c * tau_g(q), tau_g the torque gravity exerts on each joint (minus Pinocchio's "
    "generalized gravity) from the nominal URDF's inertias and the payload; c > 0 gives way to it"
)
#: The fixed-point iteration of :func:`compensate` stops at this joint-value change [rad or m].
TOLERANCE = 1e-12


@dataclass(frozen=True)
class Compliance:
    """Calibrated joint compliances, and what their torques depend on.

    Attributes:
        values: Compliance of each joint {name: c} [rad/(N m) or m/N].
        standard_errors: {name: standard error} of the estimated ones.
        gravity: Gravity vector in the base [m/s^2], shape (3,).
        payload: The payload on the measured frame, if any.
    """

    values: Mapping[str, float]
    standard_errors: Mapping[str, float]
    gravity: tuple[float, ...] = (0.0, 0.0, -9.81)
    payload: Payload | None = None

    def vector(self, robot: Robot) -> np.ndarray:
        """The compliance of each of the robot's joints, in configuration order, shape (nv,).

        Raises:
            InvalidName: A joint of the compliance that the robot does not have (the message
                lists the robot's joints).
        """
        for name in self.values:
            if name not in robot.joint_names:
                raise InvalidName("joint", name, robot.joint_names)
        c = np.zeros(robot.model.nv)
        for j, jmodel in enumerate(robot.model.joints[1:]):
            c[jmodel.idx_v] = self.values.get(robot.joint_names[j], 0.0)
        return c


def compliance_of(
    model: CompliantErrorModel,
    p: npt.ArrayLike,
    standard_errors: Mapping[str, float] | None = None,
) -> Compliance:
    """The compliance part of a compliant model's parameters p (e.g. a fit's).

    Args:
        model: The compliant error model.
        p: Its parameters (geometric, then compliance).
        standard_errors: {parameter name: standard error} (e.g. calibration.json's); the
            compliance ones are kept, without the ``.compliance`` suffix.
    """
    values = model.as_dict(p)
    errors = standard_errors or {}
    payload = model.payload
    if payload is not None and payload.frame is None:  # named, so that no --frame moves it
        payload = Payload(payload.mass, payload.com, model.robot.camera_frame)
    return Compliance(
        {joint: values[joint + SUFFIX] for joint in model.joints},
        {j: float(errors[j + SUFFIX]) for j in model.joints if j + SUFFIX in errors},
        tuple(float(v) for v in model.gravity),
        payload,
    )


def compliance_record(compliance: Compliance, robot: Robot) -> dict[str, Any]:
    """The ``compliance`` block of calibration.json (see the module docstring)."""
    units = dict(zip(robot.joint_names, compliance_units(robot), strict=True))
    payload = compliance.payload
    return {
        "joints": {
            name: {
                "value": float(value),
                "standard_error": compliance.standard_errors.get(name),
                "unit": units.get(name, "rad/(N m)"),
                "estimated": name in compliance.standard_errors,
            }
            for name, value in compliance.values.items()
        },
        "gravity": [float(v) for v in compliance.gravity],
        "payload": None
        if payload is None
        else {"mass": payload.mass, "com": list(payload.com), "frame": payload.frame},
        "definition": DEFINITION,
    }


def read_compliance_record(record: Any, source: str = "calibration.json") -> Compliance:
    """A :class:`Compliance` from its block (see the module docstring).

    Raises:
        InvalidInput: A missing or malformed entry (the message names it).
    """
    if not isinstance(record, dict) or not isinstance(record.get("joints"), dict):
        raise InvalidInput(f"{source}: the compliance block needs 'joints': {{name: {{value}}}}")
    values, errors = {}, {}
    for name, entry in record["joints"].items():
        value = entry.get("value") if isinstance(entry, dict) else None
        if not isinstance(value, (int, float)) or not np.isfinite(value):
            raise InvalidInput(f"{source}: compliance of {name!r} needs a finite 'value'")
        values[str(name)] = float(value)
        error = entry.get("standard_error")
        if isinstance(error, (int, float)):
            errors[str(name)] = float(error)
    try:
        gravity = check_gravity(record.get("gravity"))
        payload = record.get("payload")
        if payload is not None:
            if not isinstance(payload, dict) or "mass" not in payload:
                raise InvalidInput("payload needs 'mass' [kg] and 'com' [m]")
            payload = Payload(
                float(payload["mass"]), tuple(payload.get("com", (0, 0, 0))), payload.get("frame")
            )
    except (InvalidInput, TypeError, ValueError) as exc:
        raise InvalidInput(f"{source}: compliance block: {exc}") from exc
    return Compliance(values, errors, tuple(float(v) for v in gravity), payload)


def load_compliance(path: str | Path) -> Compliance:
    """The compliance of a calibration.json (its ``compliance`` block), or of a file holding the
    block alone.

    Raises:
        InvalidInput: Unreadable JSON, or no compliance block (the calibration had none).
    """
    text = read_text_file(path, "calibration file")
    try:
        record = json.loads(text)
    except ValueError as exc:
        raise InvalidInput(f"{path}: not a JSON file ({exc})") from exc
    if isinstance(record, dict) and "joints" not in record:
        if record.get("compliance") is None:
            raise InvalidInput(
                f"{path}: no compliance block: the calibration did not model joint compliance"
            )
        record = record["compliance"]
    return read_compliance_record(record, str(path))


def torques(robot: Robot, compliance: Compliance, qs: npt.ArrayLike) -> np.ndarray:
    """τ_g of the robot (payload and gravity of the compliance) at qs (N, nq), shape (N, nv)."""
    return gravity_torques(gravity_model(robot, compliance.payload, compliance.gravity), qs)


def deflect(robot: Robot, compliance: Compliance, qs: npt.ArrayLike) -> np.ndarray:
    """The configurations the arm reaches at joint readings qs, ``q + c ⊙ τ_g(q)``, (N, nq)."""
    qs = np.atleast_2d(np.asarray(qs, dtype=float))
    dvs = compliance.vector(robot) * torques(robot, compliance, qs)
    return deflected(robot.model, qs, dvs)


def predict_poses(
    robot: Robot, compliance: Compliance, qs: npt.ArrayLike, torques_of: Robot | None = None
) -> PoseStack:
    """The measured frame's pose oMt [m] at joint readings qs (N, nq), with the arm deflected.

    Args:
        robot: The calibrated geometry (e.g. the corrected URDF, its measured frame).
        compliance: The calibrated compliance.
        qs: Joint readings, shape (N, nq).
        torques_of: The robot whose τ_g the calibration used (the nominal one); None: ``robot``
            (the same to second order).
    """
    seen = deflect(torques_of or robot, compliance, qs)
    data = robot.model.createData()
    return PoseStack(np.array([camera_pose(robot, data, q).homogeneous for q in seen]))


def compensate(
    robot: Robot,
    compliance: Compliance,
    q_targets: npt.ArrayLike,
    tol: float = TOLERANCE,
    max_iterations: int = 100,
) -> np.ndarray:
    """Commands that make the deflected arm reach ``q_targets``, shape (N, nq).

    Solves ``q_cmd ⊕ c ⊙ τ_g(q_cmd) = q_target`` by the fixed point ``q_cmd ← q_target ⊖ c ⊙
    τ_g(q_cmd)`` from ``q_cmd = q_target``; it contracts by ``|c · ∂τ_g/∂q|`` (~1e-3 for
    mrad-level deflections), so a few iterations reach ``tol``.

    Args:
        robot: The robot whose τ_g the calibration used (see the module docstring).
        compliance: The calibrated compliance.
        q_targets: Configurations to reach, shape (N, nq) (e.g. of the corrected URDF's IK).
        tol: Largest change of a joint value at the last iteration [rad or m].
        max_iterations: Give up after so many.

    Raises:
        NotConverged: No convergence (a compliance so large that the deflection is not a small
            correction).
    """
    targets = np.atleast_2d(np.asarray(q_targets, dtype=float))
    c = compliance.vector(robot)  # first: a robot without these joints is the likelier mistake
    model = gravity_model(robot, compliance.payload, compliance.gravity)
    commands = targets.copy()
    for _ in range(max_iterations):
        new = deflected(robot.model, targets, -c * gravity_torques(model, commands))
        step = float(np.abs(new - commands).max(initial=0.0))
        commands = new
        if step <= tol:
            return commands
    raise NotConverged(
        f"compensation did not converge in {max_iterations} iterations (last change {step:.3g}); "
        "the compliance is too large for a fixed-point correction"
    )


def compensate_table(
    text: str, robot: Robot, compliance: Compliance, source: str = "<text>"
) -> tuple[str, np.ndarray]:
    """``pinocal compensate``'s file: the CSV text with its joint columns compensated.

    The CSV has a header and one row per configuration; the robot's joint columns [rad or m] are
    required, any other column (``pose``, a time stamp...) is copied unchanged, in place.

    Returns:
        The output CSV text, and the corrections ``command - target`` (K, nv) [rad or m].

    Raises:
        InvalidInput: Not a CSV file, a missing joint column (the message lists the required
            ones), a value that is not a finite number or outside the URDF limits.
    """
    table = read_joint_table(text, robot, source)
    targets = table.values
    commands = compensate(robot, compliance, configuration_from_angles(robot, targets))
    values = angles_from_configuration(robot, commands)
    _warn_beyond_limits(robot, values)
    return format_joint_table(table, values), values - targets


def _warn_beyond_limits(robot: Robot, values: np.ndarray) -> None:
    beyond = ~within_limits(robot, values)
    if beyond.any():
        k, j = (int(v) for v in np.argwhere(beyond)[0])
        log.warning(
            "%d compensated command(s) beyond the URDF limits (first: row %d, %s = %.6g)",
            int(beyond.any(axis=1).sum()),
            k + 1,
            robot.joint_names[j],
            values[k, j],
        )
