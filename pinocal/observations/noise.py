"""The sensor's noise model: what a pose measurement's error is assumed to be.

It lives with the observations (the fit weighs, tests and estimates with it); the simulation
draws from it (:mod:`pinocal.simulation.camera`, which re-exports it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class NoiseModel:
    """Zero-mean Gaussian noise on tMc as (x, y, z, roll, pitch, yaw).

    Defaults are the paper's camera: 2.4 mm and 0.3 deg at 3 sigma.
    """

    sigma_position: float = 0.8e-3  # [m]
    sigma_angle: float = np.deg2rad(0.1)  # [rad]

    def scaled(self, factor: float) -> NoiseModel:
        """The same noise times ``factor`` (0 gives noise-free data)."""
        return NoiseModel(self.sigma_position * factor, self.sigma_angle * factor)
