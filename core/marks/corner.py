"""Sub-pixel X-corner refinement: the saddle point of the smoothed image, with the fit's own 1-sigma.

A checker target's centre is point-symmetric: after an isotropic Gaussian blur the intensity has a saddle there
(gradient zero, Hessian determinant negative), under any affine or mild perspective distortion. We fit
`f = a x^2 + b xy + c y^2 + d x + e y + g` (weighted least squares, Gaussian weights) to the blurred image around
the current estimate, move to the fitted saddle `-H^-1 [d, e]`, resample there and repeat until the step is below
`TOL_PX`. Centred on the true corner the odd terms vanish by symmetry, so the fixed point is unbiased.

The 1-sigma (px) is propagated from the fit's residual variance through the saddle's Jacobian: it grows with
noise, blur and a weak or foreshortened corner. `SIGMA_FLOOR_PX` is added in quadrature: what the fit does not
see (interpolation, JPEG, the asymmetry of the background), set from the rendered drive of core.synthetic.targets
(bench/mark_propagation.py, another seed than the tests').
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

TOL_PX = 0.005
MAX_ITERATIONS = 20
MAX_TRAVEL_PX = 4.0      # a saddle farther than this from the starting point is not the one asked for
SIGMA_FLOOR_PX = 0.1
MIN_CONTRAST_DN = 6.0    # the saddle's curvature times the window radius squared: below this, no corner


@dataclass(frozen=True)
class CornerFit:
    uv: np.ndarray      # (2,) distorted pixel
    sigma_px: float     # 1-sigma of each coordinate
    ok: bool
    reason: str = ""


@lru_cache(maxsize=8)
def _design(radius: int):
    """(A, sqrt of the Gaussian weights, weighted A, (A_w' A_w)^-1) of the quadric fit in a (2 radius + 1)^2
    window: the same for every fit of that radius, so computed once."""
    r = np.arange(-radius, radius + 1, dtype=np.float64)
    x, y = np.meshgrid(r, r)
    x, y = x.ravel(), y.ravel()
    A = np.column_stack([x * x, x * y, y * y, x, y, np.ones_like(x)])
    sw = np.sqrt(np.exp(-(x * x + y * y) / (2.0 * (0.6 * radius) ** 2)))
    Aw = A * sw[:, None]
    for array in (A, sw, Aw):
        array.flags.writeable = False
    normal_inv = np.linalg.inv(Aw.T @ Aw)
    normal_inv.flags.writeable = False
    return A, sw, Aw, normal_inv


def _saddle(p: np.ndarray) -> np.ndarray:
    """The stationary point -H^-1 [d, e] of the quadric, H = [[2a, b], [b, 2c]] (2x2 inverse written out)."""
    a, b, c, d, e = p[:5]
    det = 4.0 * a * c - b * b
    return np.array([-(2.0 * c * d - b * e) / det, -(2.0 * a * e - b * d) / det])


def refine_corner(image: np.ndarray, uv0, radius: int = 4, blur_sigma_px: float | None = None) -> CornerFit:
    """Refine an X-corner near `uv0` in a gray image (uint8 or float). `radius` (px) of the fitting window: about a
    third of the target's smallest image dimension. Fails (ok False, with a reason) if there is no saddle."""
    radius = int(max(2, radius))
    blur = float(blur_sigma_px if blur_sigma_px is not None else max(1.0, 0.4 * radius))
    uv = np.asarray(uv0, dtype=np.float64).reshape(2).copy()
    start = uv.copy()
    h, w = image.shape[:2]
    A, sw, Aw, normal_inv = _design(radius)
    size = 2 * radius + 1
    # blur once, around the start, wide enough for every window the iterations may visit
    reach = int(math.ceil(MAX_TRAVEL_PX + radius + 3 * blur)) + 2
    if not (reach <= uv[0] < w - reach and reach <= uv[1] < h - reach):
        return CornerFit(uv, math.nan, False, "too close to the image edge")
    x0, y0 = int(round(uv[0])) - reach, int(round(uv[1])) - reach
    smooth = cv2.GaussianBlur(np.asarray(image[y0:y0 + 2 * reach + 1, x0:x0 + 2 * reach + 1], np.float32), (0, 0),
                              blur)
    for _ in range(MAX_ITERATIONS):
        window = cv2.getRectSubPix(smooth, (size, size), (float(uv[0] - x0), float(uv[1] - y0)))
        z = window.astype(np.float64).ravel()
        p = normal_inv @ (Aw.T @ (z * sw))
        a, b, c = p[:3]
        det = 4 * a * c - b * b
        if det >= 0:
            return CornerFit(uv, math.nan, False, "no saddle point (not an X-corner)")
        curvature = math.sqrt(-det) * radius * radius
        if curvature < MIN_CONTRAST_DN:
            return CornerFit(uv, math.nan, False, f"weak corner (contrast {curvature:.0f} DN)")
        step = _saddle(p)
        if not np.all(np.isfinite(step)):
            return CornerFit(uv, math.nan, False, "no saddle point (not an X-corner)")
        length = float(np.linalg.norm(step))
        if length > 0.5 * radius:  # far from the window's centre the fit is rough: move part way and refit
            step = step * (0.5 * radius / length)
        uv = uv + step
        if np.linalg.norm(uv - start) > MAX_TRAVEL_PX:
            return CornerFit(uv, math.nan, False, "the saddle lies outside the window")
        if length < TOL_PX:
            break
    else:
        return CornerFit(uv, math.nan, False, "the saddle fit did not converge")
    residual = (z - A @ p) * sw
    dof = max(len(z) - 6, 1)
    s2 = float(residual @ residual) / dof
    cov_p = s2 * normal_inv
    J = np.zeros((2, 6))
    for j in range(5):
        dp = np.zeros(6)
        dp[j] = 1e-6 * max(1.0, abs(p[j]))
        J[:, j] = (_saddle(p + dp) - _saddle(p - dp)) / (2 * dp[j])
    cov_uv = J @ cov_p @ J.T
    sigma = math.sqrt(max(float(np.trace(cov_uv)) / 2.0, 0.0))
    return CornerFit(uv, math.hypot(sigma, SIGMA_FLOOR_PX), True)

