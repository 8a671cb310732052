"""core.georef.splines against scipy.interpolate: the same natural cubic spline, a GCV smoothing spline as good."""
import numpy as np
from scipy.interpolate import CubicSpline, make_smoothing_spline

from core.georef.splines import NaturalCubicSpline, smoothing_spline


def _track(seed: int = 1):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.15, 0.25, 150))
    y = np.column_stack([30 * np.sin(t / 3), 20 * np.cos(t / 5), 0.1 * t])
    velocity = np.column_stack([10 * np.cos(t / 3), -4 * np.sin(t / 5), np.full_like(t, 0.1)])
    return rng, t, y, velocity


def test_natural_cubic_spline_is_scipys():
    _, t, y, _ = _track()
    query = np.linspace(t[0], t[-1], 777)
    ours, scipys = NaturalCubicSpline(t, y), CubicSpline(t, y, axis=0, bc_type="natural")
    assert np.abs(ours(query) - scipys(query)).max() < 1e-9
    assert np.abs(ours(query, nu=1) - scipys(query, 1)).max() < 1e-9


def test_gcv_smoothing_spline_velocity_is_as_good_as_scipys():
    rng, t, y, velocity = _track()
    inside = slice(10, -10)  # away from the ends, where every smoother is worse
    for noise_m in (0.005, 0.05):
        noisy = y + rng.normal(0.0, noise_m, y.shape)
        weights = rng.uniform(0.5, 2.0, len(t))
        ours = smoothing_spline(t, noisy, weights).derivative()(t)
        scipys = np.column_stack([make_smoothing_spline(t, noisy[:, k], w=weights).derivative()(t)
                                  for k in range(3)])
        error_ours = np.sqrt(np.mean((ours - velocity)[inside] ** 2))
        error_scipy = np.sqrt(np.mean((scipys - velocity)[inside] ** 2))
        assert error_ours < 1.2 * error_scipy + 1e-4, (noise_m, error_ours, error_scipy)
        assert np.abs(ours - scipys)[inside].max() < 0.2 * noise_m / 0.2 + 0.01  # the same fit, give or take lam
    exact = smoothing_spline(t, y).derivative()(t)
    assert np.abs(exact - velocity)[inside].max() < 1e-3  # exact data: GCV interpolates
