"""Is this calibration good enough? Coverage, health rules, projection differences, cross-validation, verdict.

- `coverage_grid(points, image_size, 3, 3)`: corners per zone of the paper's 3x3 grid; `heat_map` is the same on
  a finer grid (default 16 x 12 cells), corner counts per cell, rows top to bottom. How full each zone is, how
  far out the corners reach and where to hold the board next: coverage.py.
- `projection_difference(a, b, pixels)`: mrcal-style comparison of two camera models. The pixels are unprojected
  with `a`, turned by the rotation that best aligns `a`'s rays with `b`'s (two calibrations may legitimately
  differ by a small rotation, absorbed by the board poses), and projected with `b`; returns |difference| in px.
- `data_pixels(heat, image_size)`: a pixel grid restricted to the heat-map cells that hold data ("where the
  views put data"), for those comparisons.
- `health_checks(...)`: the paper's rules (|k1| > 1: extreme distortion; low RMSE with low coverage:
  overfitting; coverage < 50 %) plus: too few views, no 90-degree rotated views, no oblique views, large
  parameter uncertainty, large projection uncertainty (the stated, honest 1-sigma), correlated errors (stated
  1-sigma well above the covariance's), large cross-validation difference, corners not reaching the image
  corners, zones thinly filled (coverage.py). Each is `{"code", "severity", "message"}` with
  severity "error" | "warning" | "info".
- `perturbed_camera(camera, names, delta)`: a camera with some intrinsics moved (uncertainty.py propagates the
  covariance with it).
- `verdict(health)`: "poor" when any error, "fair" when any warning, else "good".
"""
from __future__ import annotations

import numpy as np

from core.calibration.rays import unit_rays
from core.calibration.refine import ALL_PARAMS
from core.camera.model import CameraModel

GOOD_RMSE_PX = 0.5
OVERFIT_RMSE_PX = 0.3
OVERFIT_COVERAGE_PERCENT = 67.0
MIN_COVERAGE_PERCENT = 50.0
MIN_VIEWS = 10
OBLIQUE_DEG = 20.0
# Leaving out a fifth of the views moves a calibration by about half its 1-sigma; two halves differed by 2 x it.
CROSS_VALIDATION_LIMIT_PX = 0.25
UNCERTAINTY_LIMIT_PX = 0.25
PARTIAL_COVERAGE_PERCENT = 80.0
GOOD_REACH = 0.75
NOT_WHITE_RATIO = 2.0  # stated 1-sigma (from the fold check) this many times the covariance's: correlated errors


def coverage_grid(points: np.ndarray, image_size: tuple[int, int], cols: int = 3, rows: int = 3) -> np.ndarray:
    """Corner counts (rows, cols) per cell of a grid over the image; `points` (N, 2) pixels."""
    w, h = image_size
    grid = np.zeros((rows, cols), dtype=np.int64)
    if len(points) == 0:
        return grid
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    c = np.clip((pts[:, 0] + 0.5) / w * cols, 0, cols - 1e-9).astype(int)
    r = np.clip((pts[:, 1] + 0.5) / h * rows, 0, rows - 1e-9).astype(int)
    np.add.at(grid, (r, c), 1)
    return grid


def heat_map(points: np.ndarray, image_size: tuple[int, int], cols: int = 16, rows: int = 12) -> np.ndarray:
    """Corner counts on a finer grid (rows, cols), for the coverage heat map."""
    return coverage_grid(points, image_size, cols, rows)


def data_pixels(heat: np.ndarray, image_size: tuple[int, int], per_cell: int = 3) -> np.ndarray:
    """Pixels (N, 2) on a regular grid, `per_cell` x `per_cell` in each heat-map cell that holds corners."""
    rows, cols = heat.shape
    w, h = image_size
    out = []
    offsets = (np.arange(per_cell) + 0.5) / per_cell
    for r, c in zip(*np.nonzero(heat)):
        xs = (c + offsets) / cols * w - 0.5
        ys = (r + offsets) / rows * h - 0.5
        gx, gy = np.meshgrid(xs, ys)
        out.append(np.column_stack([gx.ravel(), gy.ravel()]))
    return np.vstack(out) if out else np.zeros((0, 2))


def full_image_pixels(image_size: tuple[int, int], step: int = 20) -> np.ndarray:
    w, h = image_size
    gx, gy = np.meshgrid(np.arange(step / 2, w, step), np.arange(step / 2, h, step))
    return np.column_stack([gx.ravel(), gy.ravel()])


def best_rotation(rays_from: np.ndarray, rays_to: np.ndarray) -> np.ndarray:
    """The rotation R (3x3) minimising sum |R @ a - b|^2 over unit rays (Kabsch)."""
    H = rays_from.T @ rays_to
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.T @ U.T))
    return Vt.T @ np.diag([1.0, 1.0, d]) @ U.T


def projection_difference(a: CameraModel, b: CameraModel, pixels: np.ndarray, fit_rotation: bool = True,
                          refine: bool = True) -> np.ndarray:
    """|b(R a^-1(p)) - p| in px for each pixel p (N,), after the best small rotation R (mrcal style).

    NaN where `a` cannot unproject the pixel (outside its valid domain)."""
    pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    rays_a, valid_a = unit_rays(a, pixels)
    R = np.eye(3)
    if fit_rotation:
        rays_b, valid_b = unit_rays(b, pixels)
        ok = valid_a & valid_b
        R = best_rotation(rays_a[ok], rays_b[ok])
        if refine:
            # Kabsch on rays aligns directions; refine so the pixel differences themselves are least squares.
            R = _refine_rotation_in_pixels(a, b, pixels, rays_a, R)
    projected = b.project(rays_a @ R.T)
    diff = np.linalg.norm(projected - pixels, axis=1)
    diff[~valid_a] = np.nan
    return diff


def _refine_rotation_in_pixels(a, b, pixels, rays_a, R0, iterations: int = 5) -> np.ndarray:
    """Gauss-Newton on a small rotation vector so that sum |b(R rays_a) - p|^2 is minimal."""
    from scipy.spatial.transform import Rotation

    R = R0
    eps = 1e-6
    for _ in range(iterations):
        base = b.project(rays_a @ R.T) - pixels
        ok = np.all(np.isfinite(base), axis=1)
        J = np.zeros((2 * ok.sum(), 3))
        for k in range(3):
            dv = np.zeros(3)
            dv[k] = eps
            Rk = Rotation.from_rotvec(dv).as_matrix() @ R
            J[:, k] = ((b.project(rays_a[ok] @ Rk.T) - pixels[ok]) - base[ok]).ravel() / eps
        step, *_ = np.linalg.lstsq(J, -base[ok].ravel(), rcond=None)
        R = Rotation.from_rotvec(step).as_matrix() @ R
        if np.linalg.norm(step) < 1e-10:
            break
    return R


_DIST_INDEX = {model: {name: k - 4 for k, name in enumerate(names) if k >= 4} for model, names in ALL_PARAMS.items()}


def perturbed_camera(camera: CameraModel, names: list[str], delta: np.ndarray) -> CameraModel:
    """`camera` with its intrinsics named in `names` moved by `delta` ("f": fy, with fx keeping the aspect)."""
    K, dist = camera.K.copy(), camera.dist.copy()
    aspect = K[0, 0] / K[1, 1]
    for name, d in zip(names, delta):
        if name == "f":
            K[1, 1] += d
            K[0, 0] = aspect * K[1, 1]
        elif name in ("fx", "fy", "cx", "cy"):
            K[{"fx": (0, 0), "fy": (1, 1), "cx": (0, 2), "cy": (1, 2)}[name]] += d
        else:
            dist[_DIST_INDEX[camera.model][name]] += d
    return CameraModel(camera.model, camera.image_size, K, dist)


def board_roll_deg(corners: np.ndarray, board_size: tuple[int, int]) -> float:
    """In-image angle of the board's rows (degrees, folded to [0, 180))."""
    cols, _ = board_size
    row = corners[:cols]
    d = row[-1] - row[0]
    return float(np.degrees(np.arctan2(d[1], d[0])) % 180.0)


def board_tilt_deg(rvec: np.ndarray) -> float:
    """Angle between the board normal and the optical axis (degrees): 0 = board parallel to the sensor."""
    import cv2

    R, _ = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64))
    return float(np.degrees(np.arccos(min(1.0, abs(R[2, 2])))))


def _issue(code: str, severity: str, message: str) -> dict:
    return {"code": code, "severity": severity, "message": message}


def health_checks(model: str, dist: np.ndarray, rmse_px: float, coverage: float, n_views: int,
                  rolls_deg: list[float], tilts_deg: list[float], std: dict[str, float],
                  fixed: list[str], cross_validation_px: float | None,
                  image_size: tuple[int, int], uncertainty_px: float | None = None,
                  radius_reach: float | None = None, covariance_px: float | None = None) -> list[dict]:
    """The health list of the calibration JSON (see the module docstring). `coverage` is coverage.py's fill
    percentage, `uncertainty_px` the stated (honest) projection 1-sigma, `covariance_px` the covariance's own."""
    health: list[dict] = []
    if model == "pinhole" and abs(float(dist[0])) > 1.0:
        health.append(_issue("extreme_distortion", "error",
                             f"|k1| = {abs(dist[0]):.2f} > 1: the pinhole solve has likely failed; try --model "
                             "fisheye or more views"))
    if coverage < MIN_COVERAGE_PERCENT:
        health.append(_issue("low_coverage", "error",
                             f"the 9 zones are {coverage:.0f} % filled (< {MIN_COVERAGE_PERCENT:.0f} %): "
                             "add views near the edges and corners of the image"))
    elif coverage < OVERFIT_COVERAGE_PERCENT and rmse_px < OVERFIT_RMSE_PX:
        health.append(_issue("overfitting", "warning",
                             f"low RMSE ({rmse_px:.2f} px) with low coverage ({coverage:.0f} %): the model fits the "
                             "views it saw but may be wrong elsewhere"))
    elif coverage < PARTIAL_COVERAGE_PERCENT:
        health.append(_issue("partial_coverage", "warning",
                             f"the 9 zones are {coverage:.0f} % filled (corners relative to a well-covered zone); "
                             "add views in the emptiest zones"))
    if radius_reach is not None and radius_reach < GOOD_REACH:
        health.append(_issue("limited_reach", "warning",
                             f"the corners reach {100 * radius_reach:.0f} % of the way from the centre to the image "
                             "corners: the distortion beyond is extrapolated; add views with the board in the corners"))
    if rmse_px > GOOD_RMSE_PX:
        health.append(_issue("high_rmse", "warning",
                             f"RMSE {rmse_px:.2f} px > {GOOD_RMSE_PX} px: blur, a bent board or the wrong model"))
    if n_views < MIN_VIEWS:
        health.append(_issue("few_views", "warning", f"{n_views} views used; {MIN_VIEWS} or more are advised"))
    rolls = np.asarray(rolls_deg)
    near_90 = np.abs(rolls - 90.0) < 30.0  # rolls are folded to [0, 180)
    if rolls.size and (not np.any(near_90) or np.all(near_90)):
        health.append(_issue("no_rotated_views", "warning",
                             "no views with the board turned 90 degrees: add some, they decorrelate fx, fy and "
                             "the principal point"))
    if tilts_deg and max(tilts_deg) < OBLIQUE_DEG:
        health.append(_issue("no_oblique_views", "warning",
                             f"no oblique views (all boards within {OBLIQUE_DEG:.0f} degrees of the sensor plane): "
                             "tilt the board, the focal length depends on it"))
    for name in ("fx", "fy", "cx", "cy"):
        sigma = std.get(name, 0.0)
        if sigma > 0.01 * max(image_size):
            health.append(_issue("uncertain_parameter", "warning",
                                 f"{name} is uncertain: 1-sigma {sigma:.1f} px; add views"))
    if cross_validation_px is not None and cross_validation_px > CROSS_VALIDATION_LIMIT_PX:
        health.append(_issue("cross_validation", "warning",
                             f"leaving out a fifth of the views moves the projection by {cross_validation_px:.2f} px "
                             "(RMS where the views put data): the calibration is not stable; add views"))
    if uncertainty_px is not None and uncertainty_px > UNCERTAINTY_LIMIT_PX:
        health.append(_issue("uncertain_projection", "warning",
                             f"projections are uncertain by {uncertainty_px:.2f} px (1-sigma, RMS where the views "
                             "put data): add views, nearer and more tilted"))
    if (uncertainty_px is not None and covariance_px is not None
            and uncertainty_px > NOT_WHITE_RATIO * covariance_px):
        health.append(_issue("correlated_errors", "warning",
                             f"the residuals promise {covariance_px:.3f} px but calibrations leaving out parts of the "
                             f"views disagree as if it were {uncertainty_px:.3f} px: corner errors are correlated (a "
                             "bent board, blur, rolling shutter) or the model misses something; the stated 1-sigma "
                             "follows the views' disagreement"))
    if fixed:
        health.append(_issue("fixed_parameters", "info",
                             "held (the F test does not support freeing them in these views): " + ", ".join(fixed)))
    return health


def verdict(health: list[dict]) -> str:
    severities = {issue["severity"] for issue in health}
    if "error" in severities:
        return "poor"
    if "warning" in severities:
        return "fair"
    return "good"
