"""Held-out sessions, file by file: each one's errors and the band the calibration predicts.

A ``--validate`` file is held out: the model was chosen without it (by leave-one-configuration-
out errors or ``--cv`` folds of the training data, :func:`pinocal.workflows.crossval.choose`), and
it is judged with every fixed frame carried over from the fit
(:func:`pinocal.workflows.pipeline.held_out_errors`). A ``--select-on`` file drove the choice: its
figure is labelled ``used_for_choice`` and is optimistic.

The predicted band of a session's position RMS (orientation likewise) is what the fit's own
uncertainty and the noise give for its configurations: the parameter covariance carried to the
measured frame (:func:`pinocal.fit.uncertainty.predicted_pose_rms`, the identified parameters only)
plus the sensor noise per axis, averaged over the repetitions,
``E = p_param² + 3 σ² mean(1/R)``, and the 95 % range of an RMS of ``n`` such 3-D errors,
``sqrt(E χ²_{3n}(q) / 3n)`` for q = 0.025, 0.975. A figure far above the band says the session
differs from the training data (a bumped mount, another day's temperature), not the noise. The
fixed frame's own uncertainty is left out (it is small beside the parameters' with more than a
few configurations). Pixel sessions get no band.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pinocal.observations.measurements import Measurements, PointMeasurements
from pinocal.simulation.camera import NoiseModel
from pinocal.workflows.pipeline import Calibration, held_out_errors

Data = Measurements | PointMeasurements
#: Probability of the predicted band.
BAND = 0.95


def session_records(
    cal: Calibration, sessions: Sequence[tuple[str, Data]], used_for_choice: Sequence[str] = ()
) -> list[dict]:
    """One record per session (label, data): its held-out errors (nominal, calibrated, and
    relative for target-in-camera), its predicted band, and whether it was used for the choice
    (calibration.json's ``validation_files``)."""
    out = []
    for label, data in sessions:
        errors = held_out_errors(cal.problem, cal.result.x, data)
        out.append(
            {
                "file": label,
                "n_configurations": len(data),
                "used_for_choice": label in used_for_choice,
                **errors,
                "predicted": predicted_band(cal, data),
            }
        )
    return out


def predicted_band(cal: Calibration, data: Data) -> dict | None:
    """The RMS position [mm] (and orientation [mrad]) error the calibration predicts on
    ``data``, and its :data:`BAND` range (module docstring); None for pixels."""
    from scipy.stats import chi2

    from pinocal.fit.uncertainty import predicted_pose_rms

    problem = cal.problem
    if problem.kind.length_unit == "px" or not len(data):
        return None
    noise = cal.noise.noise if cal.noise is not None else NoiseModel()
    position, orientation = predicted_pose_rms(
        problem, cal.result.x, cal.uncertainty.covariance, data.qs
    )
    inverse_reps = float(np.mean(1.0 / np.maximum(np.asarray(data.repetitions, float), 1.0)))
    n = len(data.xyz) if isinstance(data, PointMeasurements) else len(data)
    dof = 3 * n
    low, high = (float(chi2.ppf(q, dof) / dof) for q in ((1 - BAND) / 2, (1 + BAND) / 2))

    def band(parameters: float, sigma: float) -> tuple[float, list[float]]:
        expected = parameters**2 + 3 * sigma**2 * inverse_reps
        return 1e3 * np.sqrt(expected), [
            1e3 * np.sqrt(expected * low),
            1e3 * np.sqrt(expected * high),
        ]

    out: dict = {"probability": BAND}
    out["position_rms_mm"], out["position_band_mm"] = band(position, noise.sigma_position)
    if isinstance(data, Measurements):
        out["orientation_rms_mrad"], out["orientation_band_mrad"] = band(
            orientation, noise.sigma_angle
        )
    return out


def not_used_for_choice(candidate: object, cal: Calibration) -> dict | None:
    """The chosen model's leave-one-configuration-out score of the training data: a figure
    the ``--select-on`` sessions did not choose (None for a relative formulation, whose rows
    are not one block per configuration)."""
    from pinocal.workflows.crossval import Candidate, loo_row

    if cal.problem.formulation != "plate" or not isinstance(candidate, Candidate):
        return None
    row = loo_row(candidate, cal.problem, cal.result.x)
    if row is None:
        return None
    return {
        "protocol": "loo",
        "label": row.candidate.label,
        "score_mm": row.score_mm,
        "score_se_mm": float(row.score_se_mm) if np.isfinite(row.score_se_mm) else None,
        "position_rms_mm": row.position_rms_mm,
        "orientation_rms_mrad": row.orientation_rms_mrad,
    }
