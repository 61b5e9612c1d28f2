"""Simulated joint compliance: a true compliance of a chosen size, for ``simulate``.

``--compliance-scale K`` means: each joint's RMS deflection over the joint range is about K mrad
(drawn uniformly in [0.5 K, 1.5 K]), i.e. ``c_j = u_j · K · 1e-3 / rms_q τ_g,j(q)``. A joint that
carries no gravity torque (a vertical first axis) gets the median compliance of the others: it
has no effect, and the identifiability analysis names it.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from pinocal.model.error_models.base import ErrorModel
from pinocal.model.error_models.compliance import CompliantErrorModel, Payload
from pinocal.simulation.camera import random_configuration

#: Configurations over which the RMS gravity torque of each joint is taken.
SAMPLES = 200


def typical_compliance(
    model: CompliantErrorModel, rng: np.random.Generator, scale: float = 1.0
) -> np.ndarray:
    """Compliances of RMS deflection ~``scale`` mrad per joint, shape (n_joints,).

    Args:
        model: The compliant model (its payload and gravity give the torques).
        rng: Draws the configurations and the factors u_j.
        scale: K [mrad], >= 0.
    """
    robot = model.robot
    qs = np.array([random_configuration(robot, rng) for _ in range(SAMPLES)])
    v = [jmodel.idx_v for jmodel in robot.model.joints[1:]]
    rms = np.sqrt(np.mean(model.gravity_torques(qs)[:, v] ** 2, axis=0))
    loaded = rms > 1e-9 * max(float(rms.max()), 1e-300)
    c = np.zeros(len(v))
    c[loaded] = rng.uniform(0.5, 1.5, int(loaded.sum())) * scale * 1e-3 / rms[loaded]
    c[~loaded] = np.median(c[loaded]) if loaded.any() else 0.0
    return c


def inject_compliance(
    geometric: ErrorModel,
    p_geometric: npt.ArrayLike,
    rng: np.random.Generator,
    scale: float = 1.0,
    payload: Payload | None = None,
    gravity: npt.ArrayLike | None = None,
) -> tuple[CompliantErrorModel, np.ndarray]:
    """The compliant model over ``geometric`` and its true parameters (geometric, compliance).

    Args:
        geometric: The geometric error model of the truth.
        p_geometric: Its true parameters.
        rng: See :func:`typical_compliance`.
        scale: RMS deflection per joint [mrad] (:func:`typical_compliance`).
        payload: On the measured frame, if any.
        gravity: In the base [m/s^2]; None for (0, 0, -9.81).
    """
    model = CompliantErrorModel(geometric, payload, gravity)
    p = np.concatenate([geometric.check(p_geometric), typical_compliance(model, rng, scale)])
    return model, p
