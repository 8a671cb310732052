"""The F distribution's survival function, for the parameter-selection F test.

Written out rather than imported because `scipy.special` costs about 0.2 s of start-up, a tenth of a whole
`georig calibrate` of a board video (bench/calibrate_video.py). P(F' > F) for F' ~ F(d1, d2) is the regularised
incomplete beta function I_x(d2/2, d1/2) at x = d2 / (d2 + d1 F), evaluated by its continued fraction (modified
Lentz), with the symmetry I_x(a, b) = 1 - I_{1-x}(b, a) where the fraction would converge slowly (Numerical
Recipes, 3rd ed., 6.4). tests/calibration/test_fdist.py checks it against scipy.special.fdtrc.
"""
from __future__ import annotations

import math

_TINY = 1e-300
_EPS = 1e-15
_MAX_TERMS = 10_000


def _beta_fraction(a: float, b: float, x: float) -> float:
    """The continued fraction of I_x(a, b) (without its prefactor)."""
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > _TINY else _TINY)
    h = d
    for m in range(1, _MAX_TERMS):
        m2 = 2 * m
        for numerator in (m * (b - m) * x / ((qam + m2) * (a + m2)),
                          -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))):
            d = 1.0 + numerator * d
            d = 1.0 / (d if abs(d) > _TINY else _TINY)
            c = 1.0 + numerator / c
            c = c if abs(c) > _TINY else _TINY
            h *= d * c
        if abs(d * c - 1.0) < _EPS:
            return h
    return h


def regularized_beta(a: float, b: float, x: float) -> float:
    """I_x(a, b) for a, b > 0 and 0 <= x <= 1."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    log_front = (math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x))
    if x < (a + 1.0) / (a + b + 2.0):
        return math.exp(log_front) * _beta_fraction(a, b, x) / a
    return 1.0 - math.exp(log_front) * _beta_fraction(b, a, 1.0 - x) / b


def f_survival(F: float, d1: float, d2: float) -> float:
    """P(F' > F) for F' ~ F(d1, d2) (scipy.special.fdtrc(d1, d2, F))."""
    if F <= 0.0:
        return 1.0
    return regularized_beta(d2 / 2.0, d1 / 2.0, d2 / (d2 + d1 * F))
