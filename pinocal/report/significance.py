"""Per-parameter account of a fit: estimate, standard error, significance, physical plausibility.

Significance is ``|estimate| / standard error``: below about 2 the data do not distinguish the
parameter error from zero. An estimate beyond a physical tolerance (:data:`TOLERANCES`: 20 mm or
5 deg) is more likely a wrong frame, a wrong joint sign or a data problem than a real geometric
error, and is flagged; except the measured frame's mount (``*_mount.*``): a marker body or a tool
may be mounted anyhow, and its mount is an unknown that may be anything.
"""

from __future__ import annotations

import numpy as np

#: Largest plausible geometric error per unit: 20 mm, 5 deg.
TOLERANCES = {"m": 0.020, "rad": float(np.deg2rad(5.0))}


def parameter_table(
    names: list[str], units: dict[str, str], estimates: dict[str, float], errors: dict[str, float]
) -> list[dict]:
    """One row per parameter in ``names``: estimate and standard error [m or rad], significance,
    and a warning if the estimate is beyond :data:`TOLERANCES`."""
    rows = []
    for name in names:
        value, se, unit = estimates[name], errors.get(name), units[name]
        significance = abs(value) / se if se else None
        beyond = unit in TOLERANCES and abs(value) > TOLERANCES[unit] and "_mount." not in name
        warning = None  # a joint compliance has no fixed bound (the fit's guard judges it)
        if beyond:
            shown = f"{1e3 * value:.1f} mm" if unit == "m" else f"{np.rad2deg(value):.2f} deg"
            limit = "20 mm" if unit == "m" else "5 deg"
            warning = f"{name} = {shown} is beyond {limit}: check the frame, joint signs and data"
        rows.append(
            {
                "name": name,
                "unit": unit,
                "estimate": float(value),
                "standard_error": None if se is None else float(se),
                "significance": None if significance is None else float(significance),
                "warning": warning,
            }
        )
    return rows


def warnings(table: list[dict]) -> list[str]:
    """The warnings of a :func:`parameter_table`."""
    return [row["warning"] for row in table if row["warning"]]
