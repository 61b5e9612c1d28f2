"""The chi-square distribution's survival function, without scipy.special's ~0.25 s import.

``P(chi2_dof > x) = Q(dof / 2, x / 2)``, the regularised upper incomplete gamma function, by its
power series (``x < a + 1``, as ``1 - P``) or its continued fraction (modified Lentz), as in
Numerical Recipes' ``gammq`` and cephes' ``igamc`` (which scipy's ``chdtrc`` calls): equal to
``scipy.special.chdtrc`` to ~1e-9 relative, and 1e-12 absolute, up to 10^6 degrees of freedom
(tested), the rounding of ``a log x - lgamma(a)`` at large ``a``.
"""

from __future__ import annotations

import math

from pinocal.exceptions import InvalidInput

#: Relative size of the last term (or change) at which a sum stops.
EPS = 1e-16
#: Iterations at most (the terms fall off after ~sqrt(a) of them).
MAX_TERMS = 100_000


def survival(dof: float, x: float) -> float:
    """``P(chi2_dof > x)`` for dof > 0 degrees of freedom and x [chi-square units]."""
    if not dof > 0:
        raise InvalidInput(f"degrees of freedom must be > 0, got {dof}")
    if math.isnan(x):
        return math.nan
    if x <= 0:
        return 1.0
    if math.isinf(x):
        return 0.0
    a, z = 0.5 * dof, 0.5 * x
    if z < a + 1:
        return 1.0 - _lower_series(a, z)
    return _upper_fraction(a, z)


def _prefactor(a: float, z: float) -> float:
    """``z^a e^-z / Gamma(a)``."""
    return math.exp(a * math.log(z) - z - math.lgamma(a))


def _lower_series(a: float, z: float) -> float:
    """``P(a, z) = z^a e^-z / Gamma(a + 1) * sum_n z^n / ((a + 1) ... (a + n))``."""
    term = total = 1.0 / a
    n = a
    for _ in range(MAX_TERMS):
        n += 1.0
        term *= z / n
        total += term
        if abs(term) < abs(total) * EPS:
            break
    return total * _prefactor(a, z)


def _upper_fraction(a: float, z: float) -> float:
    """``Q(a, z)`` by its continued fraction (modified Lentz)."""
    tiny = 1e-300
    b = z + 1.0 - a
    c = 1.0 / tiny
    d = 1.0 / b
    h = d
    for i in range(1, MAX_TERMS):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        d = tiny if abs(d) < tiny else d
        c = b + an / c
        c = tiny if abs(c) < tiny else c
        d = 1.0 / d
        step = d * c
        h *= step
        if abs(step - 1.0) < EPS:
            break
    return _prefactor(a, z) * h
