"""Natural cubic splines and the cubic smoothing spline, its smoothing set by stated sigmas or by GCV, in NumPy.

Written here rather than taken from `scipy.interpolate` (`CubicSpline(bc_type="natural")`,
`make_smoothing_spline`) because importing scipy.interpolate costs about half a second, more than the rest of a
`georig export`'s start-up; these are the textbook algorithms (Green & Silverman, "Nonparametric Regression and
Generalized Linear Models", ch. 2-3; Reinsch 1967), and tests compare them with scipy's.

- `NaturalCubicSpline(t, y)`: the interpolating cubic with zero second derivative at both ends; `(t_query, nu)`
  evaluates it (nu = 0) or its first derivative (nu = 1). Outside [t0, tn] the end pieces are extended.
- `smoothing_spline(t, y, w, sigma)`: the natural cubic spline g minimising sum w_i (y_i - g(t_i))^2 +
  lam * int g''^2. The fit uses the Demmler-Reinsch basis: one symmetric eigendecomposition of the weighted
  penalty per (times, weights), after which each lam costs O(n); several columns share it. lam:

  * without stated sigmas (`sigma` None or any unknown): generalised cross-validation, GCV = n RSS_w /
    (n - tr A)^2 (A the hat matrix), as scipy's `make_smoothing_spline` does, `w` relative weights;
  * with stated 1-sigmas: w = 1/sigma^2 and the discrepancy principle, RSS_w(lam) = n - tr A(lam) (the
    weighted residual sum matches its expectation), with two guards measured on analytic drives
    (bench/heading_models.py) because stated sigmas are not always honest. GCV's own noise estimate,
    s^2 = RSS_w / (n - tr A) at its lam (in units of the stated variance), is the check: data noisier than
    stated (s > 1; PPK sigmas are often optimistic) keep GCV's lam, which is the discrepancy root for the
    data's own variance, so the stated sigma acts as a floor on the noise; stated sigmas more than
    `PESSIMISTIC_RATIO` times the data's noise (s < 1/2: a constant "accuracy" figure, exact synthetic epochs)
    also keep GCV's lam, since smoothing to the stated level would only add bias. The pure discrepancy
    principle, without the guards, turned a 0.32 deg worst heading error into 1.6 deg with sigmas 3x
    optimistic, and was worse than GCV on straights and in pitch even with exactly honest ones.

  `SmoothingSpline.rules` says which rule set each column's lam ("gcv", "discrepancy", "gcv: noisier than
  stated", "gcv: stated sigmas pessimistic").
"""
from __future__ import annotations

import numpy as np


def _solve_tridiagonal(diag: np.ndarray, off: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve the symmetric tridiagonal system (diagonal `diag` (m,), off-diagonal `off` (m-1,)) for the (m, k)
    right-hand sides, all columns at once (the Thomas algorithm)."""
    m = diag.shape[0]
    c = np.zeros(m)
    d = np.zeros_like(rhs)
    c[0] = off[0] / diag[0] if m > 1 else 0.0
    d[0] = rhs[0] / diag[0]
    for i in range(1, m):
        denominator = diag[i] - off[i - 1] * c[i - 1]
        if i < m - 1:
            c[i] = off[i] / denominator
        d[i] = (rhs[i] - off[i - 1] * d[i - 1]) / denominator
    for i in range(m - 2, -1, -1):
        d[i] -= c[i] * d[i + 1]
    return d


def _second_derivatives(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(n, k) second derivatives of the natural cubic spline through (t, y): zero at the ends, the tridiagonal
    system of the interior ones solved by the Thomas algorithm."""
    n = t.shape[0]
    M = np.zeros_like(y)
    if n < 3:
        return M
    h = np.diff(t)
    slope = np.diff(y, axis=0) / h[:, None]
    M[1:-1] = _solve_tridiagonal(2.0 * (h[:-1] + h[1:]), h[1:-1], 6.0 * (slope[1:] - slope[:-1]))
    return M


class NaturalCubicSpline:
    """The natural cubic spline through (t, y); `y` is (n,) or (n, k). Needs n >= 2 strictly increasing t."""

    def __init__(self, t, y):
        self.t = np.asarray(t, dtype=np.float64)
        values = np.asarray(y, dtype=np.float64)
        self._vector = values.ndim == 1
        self.y = values.reshape(self.t.shape[0], -1)
        self.M = _second_derivatives(self.t, self.y)

    def __call__(self, t_query, nu: int = 0) -> np.ndarray:
        x = np.asarray(t_query, dtype=np.float64)
        i = np.clip(np.searchsorted(self.t, x, side="right") - 1, 0, self.t.shape[0] - 2)
        h = (self.t[i + 1] - self.t[i])[:, None]
        a, b = (self.t[i + 1] - x)[:, None], (x - self.t[i])[:, None]
        M0, M1, y0, y1 = self.M[i], self.M[i + 1], self.y[i], self.y[i + 1]
        c0, c1 = y0 / h - M0 * h / 6.0, y1 / h - M1 * h / 6.0
        if nu == 0:
            out = M0 * a ** 3 / (6.0 * h) + M1 * b ** 3 / (6.0 * h) + c0 * a + c1 * b
        elif nu == 1:
            out = -M0 * a ** 2 / (2.0 * h) + M1 * b ** 2 / (2.0 * h) - c0 + c1
        else:
            raise ValueError("nu must be 0 or 1")
        return out[:, 0] if self._vector else out

    def derivative(self) -> "_Derivative":
        return _Derivative(self)


class _Derivative:
    def __init__(self, spline: NaturalCubicSpline):
        self.spline = spline

    def __call__(self, t_query) -> np.ndarray:
        return self.spline(t_query, nu=1)


def _penalty(t: np.ndarray) -> np.ndarray:
    """K (n x n) with g' K g = int g''^2 for the natural cubic spline through g: K = Q R^-1 Q', Q (n, n-2) the
    second divided differences, R (n-2, n-2) tridiagonal (solved by the Thomas algorithm, O(n^2) for all of Q')."""
    n = t.shape[0]
    h = np.diff(t)
    q = np.stack([1.0 / h[:-1], -1.0 / h[:-1] - 1.0 / h[1:], 1.0 / h[1:]])  # Q[j + r, j] = q[r, j]
    Qt = np.zeros((n - 2, n))
    j = np.arange(n - 2)
    for r in range(3):
        Qt[j, j + r] = q[r]
    X = _solve_tridiagonal((h[:-1] + h[1:]) / 3.0, h[1:-1] / 6.0, Qt)  # R^-1 Q', (n-2, n)
    K = np.zeros((n, n))
    for r in range(3):
        K[r:n - 2 + r] += q[r][:, None] * X
    return K


# GCV is minimised over log10(lam * s_max) on this grid, then refined by golden-section search.
_LOG_GRID = np.linspace(-8.0, 8.0, 97)


def _gcv_lambda(s: np.ndarray, z: np.ndarray, n: int) -> float:
    """The lam minimising GCV(lam) = n RSS_w / (n - tr A)^2 in the Demmler-Reinsch basis (eigenvalues `s` of
    the weighted penalty, coordinates `z` of the weighted data)."""
    scale = max(float(s.max()), 1e-300)

    def gcv(log_lam):
        lam = 10.0 ** np.atleast_1d(log_lam)[:, None] / scale
        shrink = 1.0 / (1.0 + lam * s[None, :])
        rss = np.sum(((1.0 - shrink) * z[None, :]) ** 2, axis=1)
        return n * rss / np.maximum(n - shrink.sum(axis=1), 1e-12) ** 2

    values = gcv(_LOG_GRID)
    k = int(np.argmin(values))
    lo, hi = _LOG_GRID[max(k - 1, 0)], _LOG_GRID[min(k + 1, len(_LOG_GRID) - 1)]
    ratio = (np.sqrt(5.0) - 1.0) / 2.0
    for _ in range(30):
        a, b = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
        if gcv(a)[0] <= gcv(b)[0]:
            hi = b
        else:
            lo = a
    return 10.0 ** (0.5 * (lo + hi)) / scale


# Stated sigmas more than this many times the noise the data show (GCV's estimate) are not used to set lam.
PESSIMISTIC_RATIO = 2.0
RULE_GCV = "gcv"
RULE_DISCREPANCY = "discrepancy"
RULE_NOISIER = "gcv: noisier than stated"
RULE_PESSIMISTIC = "gcv: stated sigmas pessimistic"


def _discrepancy_lambda(s: np.ndarray, z: np.ndarray) -> float:
    """The lam at which RSS_w(lam) = n - tr A(lam), for weights 1/sigma^2 of stated sigmas (so that the noise in
    `z` is N(0, 1) in the Demmler-Reinsch basis). RSS_w - (n - tr A) = sum_j u_j (u_j z_j^2 - 1) with
    u_j = lam s_j / (1 + lam s_j): zero at lam = 0, positive for large lam when the data hold more than noise.
    The root taken is the largest (the last sign change on the grid, refined by bisection): a few large noise
    coordinates can make the sum positive at tiny lam, a spurious root that would interpolate the noise. Never
    positive (data no rougher than their noise): the largest lam on the grid (nearly the least-squares line)."""
    scale = max(float(s.max()), 1e-300)

    def excess(log_lam):
        lam = 10.0 ** np.atleast_1d(log_lam)[:, None] / scale
        rough = lam * s[None, :] / (1.0 + lam * s[None, :])
        return np.sum(rough * (rough * z[None, :] ** 2 - 1.0), axis=1)

    values = excess(_LOG_GRID)
    below = np.flatnonzero(values <= 0)
    if below.size == 0:
        return 10.0 ** _LOG_GRID[0] / scale
    k = int(below[-1])
    if k == len(_LOG_GRID) - 1:
        return 10.0 ** _LOG_GRID[-1] / scale
    lo, hi = _LOG_GRID[k], _LOG_GRID[k + 1]
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if excess(mid)[0] > 0:
            hi = mid
        else:
            lo = mid
    return 10.0 ** (0.5 * (lo + hi)) / scale


def _stated_sigma_lambda(s: np.ndarray, z: np.ndarray, n: int) -> tuple[float, str]:
    """lam and its rule for data weighted by stated sigmas (the module docstring's guards)."""
    lam = _gcv_lambda(s, z, n)
    shrink = 1.0 / (1.0 + lam * s)
    noise_variance = np.sum(((1.0 - shrink) * z) ** 2) / max(n - shrink.sum(), 1e-12)
    if noise_variance >= 1.0:
        return lam, RULE_NOISIER
    if noise_variance < PESSIMISTIC_RATIO ** -2:
        return lam, RULE_PESSIMISTIC
    return _discrepancy_lambda(s, z), RULE_DISCREPANCY


class SmoothingSpline(NaturalCubicSpline):
    """A `NaturalCubicSpline` through the smoothed values, with the lam of each column and the rule that set it."""

    def __init__(self, t, y, lam: list[float], rules: list[str]):
        super().__init__(t, y)
        self.lam, self.rules = lam, rules


def smoothing_spline(t, y, w=None, sigma=None) -> NaturalCubicSpline:
    """The cubic smoothing spline of (t, y). `y` (n,) or (n, k): the columns share the weights and are fitted
    independently. Fewer than 5 points: the interpolating spline (a plain `NaturalCubicSpline`).

    `sigma` (n,): the stated 1-sigma of every point, in the units of `y`: weights 1/sigma^2, lam by the
    discrepancy principle with the module docstring's guards. None, or any sigma unknown or not positive:
    relative weights `w` (None: equal), lam by GCV."""
    t = np.asarray(t, dtype=np.float64)
    values = np.asarray(y, dtype=np.float64)
    columns = values.reshape(t.shape[0], -1)
    n = t.shape[0]
    if n < 5:
        return NaturalCubicSpline(t, values)
    stated = sigma is not None and bool(np.all(np.isfinite(sigma) & (np.asarray(sigma) > 0)))
    if stated:
        weights = 1.0 / np.asarray(sigma, dtype=np.float64) ** 2
    else:
        weights = np.ones(n) if w is None else np.asarray(w, dtype=np.float64)
    root = np.sqrt(weights)
    s, U = np.linalg.eigh(_penalty(t) / np.outer(root, root))
    s = np.clip(s, 0.0, None)
    fitted = np.empty_like(columns)
    lams, rules = [], []
    for k in range(columns.shape[1]):
        z = U.T @ (root * columns[:, k])
        lam, rule = _stated_sigma_lambda(s, z, n) if stated else (_gcv_lambda(s, z, n), RULE_GCV)
        fitted[:, k] = (U @ (z / (1.0 + lam * s))) / root
        lams.append(lam)
        rules.append(rule)
    return SmoothingSpline(t, fitted.reshape(values.shape), lams, rules)
