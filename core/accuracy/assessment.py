"""Check-point assessment: residuals, per-component statistics, NSSDA / ASPRS 95 % statements, NEES.

Residual = measured - truth, in the projected CRS: dE, dN, dU (m); 2D = hypot(dE, dN); 3D = norm.
Per component: mean, standard deviation (sample, n - 1), RMSE = sqrt(mean(d^2)), min, max.

Accuracy at 95 % (FGDC-STD-007.3-1998 NSSDA; ASPRS 2014 positional accuracy standards):
- horizontal: RMSE_r = sqrt(RMSE_E^2 + RMSE_N^2).
  * "equal components": Accuracy_r = 1.7308 RMSE_r (exact when RMSE_E = RMSE_N);
  * NSSDA allows 2.4477 x 0.5 (RMSE_E + RMSE_N) when 0.6 <= RMSE_min / RMSE_max < 1;
  * the general case, any ratio: the radius holding 95 % of a zero-mean normal with sigmas RMSE_E, RMSE_N,
    computed numerically (`circular_95_radius`). The statement says which one applies: NSSDA's formula when the
    ratio is at least 0.6, otherwise the general radius.
- vertical: Accuracy_z = 1.96 RMSE_z.
These assume errors without bias; a mean that differs from zero by more than two standard errors is reported as
a systematic offset (the paper's direct georeferencing case).

NEES (seed 002, eq. 5): z = d^T (Sigma_measured + Sigma_truth)^-1 d, chi-square with 3 dof (2 for the horizontal
part) if the stated covariances are honest. The mean of N values is tested against the two-sided 95 % interval
of chi2(3N) / N; the share of points with z <= chi2_3(0.95) = 7.815 should be near 95 %; a Kolmogorov-Smirnov
p-value against chi2(3) is given for N >= 5.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize
from scipy.stats import chi2, kstest, norm

from core.accuracy.checkpoints import CheckPoint
from core.errors import GeorigInputError
from core.numbers import signed

NSSDA_EQUAL_FACTOR = 1.7308        # 95 % circular, RMSE_E = RMSE_N, applied to RMSE_r
NSSDA_UNEQUAL_FACTOR = 2.4477      # applied to 0.5 (RMSE_E + RMSE_N)
NSSDA_RATIO_LIMIT = 0.6
VERTICAL_FACTOR = 1.96
BIAS_T = 2.0
COMPONENTS = ("E", "N", "U", "2D", "3D")


@dataclass
class PointResidual:
    point_id: str
    measured: np.ndarray
    truth: np.ndarray
    d: np.ndarray              # (3,) dE, dN, dU (m)
    cov: np.ndarray            # (3, 3) measured + truth covariance (NaN unknown)
    status: str = "OK"
    nees: float = math.nan     # 3 dof
    nees_h: float = math.nan   # horizontal, 2 dof

    @property
    def d2(self) -> float:
        return float(math.hypot(self.d[0], self.d[1]))

    @property
    def d3(self) -> float:
        return float(np.linalg.norm(self.d))


@dataclass
class ComponentStats:
    mean: float
    std: float
    rmse: float
    min: float
    max: float


@dataclass
class NeesSummary:
    n: int
    mean: float
    interval: tuple[float, float]    # two-sided 95 % for the mean of n chi2(3) values
    share_within_95: float           # share with z <= chi2_3(0.95)
    ks_pvalue: float
    mean_h: float
    verdict: str                     # "consistent" | "optimistic" | "pessimistic" | "no covariances"


@dataclass
class Assessment:
    residuals: list[PointResidual]
    stats: dict[str, ComponentStats]
    rmse_r: float
    ratio: float                     # min(RMSE_E, RMSE_N) / max(...)
    horizontal_95: float             # the figure the statement gives
    horizontal_95_method: str        # "NSSDA equal components (1.7308 x RMSE_r)" | ...
    horizontal_95_equal: float       # 1.7308 RMSE_r
    horizontal_95_nssda_unequal: float  # 2.4477 x 0.5 (RMSE_E + RMSE_N)
    horizontal_95_general: float     # numerical radius
    vertical_95: float               # 1.96 RMSE_z
    range_3d: tuple[float, float]
    nees: NeesSummary
    biases: list[str] = field(default_factory=list)
    unmatched_measured: list[str] = field(default_factory=list)
    unmatched_truth: list[str] = field(default_factory=list)
    not_measured: list[str] = field(default_factory=list)

    @property
    def n(self) -> int:
        return len(self.residuals)

    def statements(self) -> list[str]:
        """The accuracy statements, one sentence each, in metres."""
        h = (f"Tested {self.horizontal_95:.3f} m horizontal accuracy at 95 % confidence level "
             f"({self.horizontal_95_method}; RMSE_E {self.stats['E'].rmse:.3f} m, RMSE_N {self.stats['N'].rmse:.3f} m,"
             f" ratio {self.ratio:.2f}).")
        v = (f"Tested {self.vertical_95:.3f} m vertical accuracy at 95 % confidence level (1.96 x RMSE_z, "
             f"RMSE_z {self.stats['U'].rmse:.3f} m).")
        lines = [h, v]
        if self.biases:
            lines.append("Systematic offsets (NSSDA assumes none): " + "; ".join(self.biases) + ".")
        return lines


def circular_95_radius(sigma_e: float, sigma_n: float, probability: float = 0.95) -> float:
    """Radius R with P(dE^2 + dN^2 <= R^2) = probability for independent zero-mean normals."""
    a, b = sorted((float(sigma_e), float(sigma_n)), reverse=True)
    if a <= 0:
        return 0.0
    if b <= 1e-3 * a:  # the second axis changes R by a relative (b/a)^2 or less
        return a * norm.ppf(0.5 + probability / 2.0)

    # Polar form: P(R) = 1/(2 pi a b) * integral over phi of (1 - exp(-R^2 q / 2)) / q,
    # q = cos^2(phi)/a^2 + sin^2(phi)/b^2. The integrand is smooth and periodic: the trapezoid rule on an even
    # grid converges geometrically, at a rate set by b / a (the peaks near phi = +/-90 deg narrow as b / a falls).
    samples = int(max(2048, 200.0 * a / b))
    phi = np.linspace(0.0, 2.0 * math.pi, samples, endpoint=False)
    q = np.cos(phi) ** 2 / a ** 2 + np.sin(phi) ** 2 / b ** 2

    def cdf(R: float) -> float:
        return float(np.mean((1.0 - np.exp(-0.5 * R * R * q)) / q) / (a * b))

    return optimize.brentq(lambda R: cdf(R) - probability, 1e-9 * a, 10.0 * a, xtol=1e-12 * a)


def _stats(values: np.ndarray) -> ComponentStats:
    v = np.asarray(values, dtype=np.float64)
    std = float(np.std(v, ddof=1)) if len(v) > 1 else math.nan
    return ComponentStats(float(np.mean(v)), std, float(math.sqrt(np.mean(v ** 2))), float(v.min()),
                          float(v.max()))


def _nees(residuals: list[PointResidual]) -> NeesSummary:
    z = np.array([r.nees for r in residuals if math.isfinite(r.nees)])
    zh = np.array([r.nees_h for r in residuals if math.isfinite(r.nees_h)])
    if len(z) == 0:
        return NeesSummary(0, math.nan, (math.nan, math.nan), math.nan, math.nan, math.nan, "no covariances")
    n = len(z)
    interval = (float(chi2.ppf(0.025, 3 * n) / n), float(chi2.ppf(0.975, 3 * n) / n))
    mean = float(np.mean(z))
    verdict = "consistent" if interval[0] <= mean <= interval[1] else (
        "optimistic" if mean > interval[1] else "pessimistic")
    ks = float(kstest(z, chi2(3).cdf).pvalue) if n >= 5 else math.nan
    return NeesSummary(n, mean, interval, float(np.mean(z <= chi2.ppf(0.95, 3))), ks,
                       float(np.mean(zh)) if len(zh) else math.nan, verdict)


def assess_arrays(ids: list[str], measured: np.ndarray, truth: np.ndarray, covs: np.ndarray | None = None,
                  statuses: list[str] | None = None) -> Assessment:
    """The assessment of N measured points against N truths (rows matched); `covs` (N, 3, 3) or None.

    For use by any solver with check points (PnP or rig leave-one-out as well as `georig measure`).
    """
    measured = np.asarray(measured, dtype=np.float64).reshape(-1, 3)
    truth = np.asarray(truth, dtype=np.float64).reshape(-1, 3)
    if len(ids) == 0:
        raise GeorigInputError("no check points to assess")
    residuals = []
    for k, point_id in enumerate(ids):
        d = measured[k] - truth[k]
        cov = np.full((3, 3), np.nan) if covs is None else np.asarray(covs[k], dtype=np.float64)
        r = PointResidual(point_id, measured[k], truth[k], d, cov, statuses[k] if statuses else "OK")
        if np.all(np.isfinite(cov)):
            if np.linalg.matrix_rank(cov) == 3:
                r.nees = float(d @ np.linalg.solve(cov, d))
            if np.linalg.matrix_rank(cov[:2, :2]) == 2:  # a single ray on an exact plane: horizontal only
                r.nees_h = float(d[:2] @ np.linalg.solve(cov[:2, :2], d[:2]))
        residuals.append(r)
    D = np.array([r.d for r in residuals])
    stats = {"E": _stats(D[:, 0]), "N": _stats(D[:, 1]), "U": _stats(D[:, 2]),
             "2D": _stats(np.hypot(D[:, 0], D[:, 1])), "3D": _stats(np.linalg.norm(D, axis=1))}
    rmse_e, rmse_n = stats["E"].rmse, stats["N"].rmse
    rmse_r = math.hypot(rmse_e, rmse_n)
    ratio = min(rmse_e, rmse_n) / max(rmse_e, rmse_n) if max(rmse_e, rmse_n) > 0 else 1.0
    equal = NSSDA_EQUAL_FACTOR * rmse_r
    unequal = NSSDA_UNEQUAL_FACTOR * 0.5 * (rmse_e + rmse_n)
    general = circular_95_radius(rmse_e, rmse_n)
    if ratio >= NSSDA_RATIO_LIMIT:
        headline, method = equal, ("NSSDA, components close enough to equal (ratio >= 0.6): 1.7308 x RMSE_r")
    else:
        headline, method = general, ("components unequal (ratio < 0.6), NSSDA's 1.7308 does not apply: radius of "
                                     "the 95 % circle of N(0, diag(RMSE_E^2, RMSE_N^2))")
    biases = []
    n = len(residuals)
    for name, col in (("E", 0), ("N", 1), ("U", 2)):
        s = stats[name]
        if n >= 3 and s.std > 0 and abs(s.mean) > BIAS_T * s.std / math.sqrt(n):
            biases.append(f"mean d{name} {signed(s.mean, 3)} m (> {BIAS_T:g} standard errors)")
    return Assessment(residuals, stats, rmse_r, ratio, headline, method, equal, unequal, general,
                      VERTICAL_FACTOR * stats["U"].rmse, (stats["3D"].min, stats["3D"].max), _nees(residuals),
                      biases)


def assess(measured: list, truth: dict[str, CheckPoint]) -> Assessment:
    """Assess `core.measure.MeasuredPoint`s against check points, matched by id.

    Points without coordinates (FAILED) are listed in `not_measured`; ids on one side only are listed too.
    """
    ids, X, T, covs, statuses, not_measured, unmatched = [], [], [], [], [], [], []
    for point in measured:
        if point.point_id not in truth:
            unmatched.append(point.point_id)
            continue
        if not point.has_position:
            not_measured.append(point.point_id)
            continue
        check = truth[point.point_id]
        ids.append(point.point_id)
        X.append(point.X)
        T.append(check.X)
        covs.append(np.asarray(point.cov, float) + check.cov)
        statuses.append(point.status)
    if not ids:
        raise GeorigInputError("no measured point has a check point with the same id")
    result = assess_arrays(ids, np.array(X), np.array(T), np.array(covs), statuses)
    measured_ids = {p.point_id for p in measured}
    result.unmatched_measured = unmatched
    result.unmatched_truth = [pid for pid in truth if pid not in measured_ids]
    result.not_measured = not_measured
    return result
