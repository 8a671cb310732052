"""An uncertainty that holds: the projection 1-sigma from the covariance, checked by repeated half splits.

- `projection_sigma(camera, names, cov, pixels)`: per pixel, the RMS length (px) of the projection change when
  the intrinsics vary with covariance `cov` (poses eliminated, corner noise estimated from the residuals), the
  small rotation between two calibrations absorbed as in `diagnostics.projection_difference` (so the figure is
  that of points far away, "at infinity", compared mrcal style). Linear propagation: the change of each pixel
  per unit of each parameter, rotation refitted, by finite differences; sigma^2 = trace(D C D^T).
- `projection_sigma_at_distance(fit, camera, pixels, distance_m)`: mrcal's figure for points at a chosen
  distance: the point fixed in the boards' frames, the camera placed by the mean of the views' poses, intrinsics
  and poses varying jointly (their full covariance from the fit's normal blocks). The calibration result gives
  it at the median board distance (`uncertainty["at_board_distance"]`).
- `split_sigmas(fit, obj, img, pixels, splits)`: repeated random halves of the views, each refined from the full
  solution; two independent halves differ by about 2 x the full set's 1-sigma (each half holds half the data:
  sqrt(2) x the sigma, and their difference another sqrt(2)), so each split gives RMS(difference) / 2 as an
  estimate of the full calibration's 1-sigma over `pixels`, independent of the residual model (correlated
  corner errors, a bent board or a wrong model show up here and not in the covariance).
- `stated_sigma(covariance_rms, split_estimates)`: the number the verdict and the user get: the larger of the
  covariance figure and the split mean (the covariance alone is optimistic when the residuals are not white).
Units: px.
"""
from __future__ import annotations

import cv2
import numpy as np

from core.calibration.diagnostics import best_rotation, perturbed_camera, projection_difference
from core.calibration.rays import unit_rays
from core.calibration.refine import Fit, point_jacobians, refine
from core.camera.model import CameraModel

SPLITS = 6
MIN_SPLIT_VIEWS = 10  # fewer views: halves of 4 views do not behave like half the data; no split estimate


def projection_sigma(camera: CameraModel, names: list[str], cov: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    """1-sigma (px, RMS length of the 2-D change) of each pixel's projection, (N,); NaN where it cannot be
    unprojected."""
    pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    rays, valid = unit_rays(camera, pixels)
    sigma = np.sqrt(np.clip(np.diag(cov), 0, None))
    D = np.zeros((len(names), len(pixels), 2))
    for j, name in enumerate(names):
        step = sigma[j] * 1e-2 if sigma[j] > 0 else 1e-9
        moved = perturbed_camera(camera, [name], np.array([step]))
        rays_moved, valid_moved = unit_rays(moved, pixels)
        ok = valid & valid_moved
        R = best_rotation(rays[ok], rays_moved[ok])
        D[j] = (moved.project(rays @ R.T) - pixels) / step
    variance = np.einsum("jna,jk,kna->n", D, cov, D)
    out = np.sqrt(np.clip(variance, 0, None))
    out[~valid] = np.nan
    return out


def projection_sigma_at_distance(fit: Fit, camera: CameraModel, pixels: np.ndarray, distance_m: float) -> np.ndarray:
    """1-sigma (px, RMS length) of the projection of the points `distance_m` metres out along each pixel's ray,
    with the camera placed by the board poses (mrcal's definition: the point is fixed in each board's frame and
    the camera frame is the mean of the views' mappings), the intrinsics and all poses varying jointly with the
    fit's covariance. Linear propagation: with J_I the pixel's Jacobian on the intrinsics and J_i on view i's
    pose, Var = sigma^2 [a M a^T + sum_i J_i V_i^-1 J_i^T], a = J_I - sum_i J_i V_i^-1 W_i^T, M = S^-1."""
    cov = fit.covariance()
    pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    rays, valid = unit_rays(camera, pixels)
    X = rays * float(distance_m)
    n_px, n_views = len(X), len(fit.rvecs)
    a, G = point_jacobians(fit, X)  # d pixel / d intrinsics, d pixel / d camera-frame point
    Q = np.zeros((n_px, 2, 2))
    for r, t, V_inv, W in zip(fit.rvecs, fit.tvecs, fit.V_inv, fit.W):
        R, dR = cv2.Rodrigues(r)
        board = (X - t.reshape(1, 3)) @ R  # R^T (X - t): the point in this board's frame
        dX = np.concatenate([np.einsum("kab,pb->pak", dR.reshape(3, 3, 3), board),
                             np.broadcast_to(np.eye(3), (n_px, 3, 3))], axis=2) / n_views
        J_view = np.einsum("pua,pak->puk", G, dX)
        a = a - np.einsum("puk,kn->pun", J_view, V_inv @ W.T)
        Q += np.einsum("puk,kl,pvl->puv", J_view, V_inv, J_view)
    variance = np.einsum("pun,nm,pum->p", a, cov, a) + fit.sigma2 * np.einsum("puu->p", Q)
    out = np.sqrt(np.clip(variance, 0, None))
    out[~valid] = np.nan
    return out


def split_sigmas(fit: Fit, obj: list[np.ndarray], img: list[np.ndarray], image_size: tuple[int, int],
                 pixels: np.ndarray, splits: int = SPLITS, seed: int = 0) -> list[float]:
    """Per random half split, RMS over `pixels` of the projection difference of the two halves / 2 (px)."""
    n = len(obj)
    if n < MIN_SPLIT_VIEWS:
        return []
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(splits):
        order = rng.permutation(n)
        cameras = []
        for half in (order[: n // 2], order[n // 2:]):
            part = refine(fit.model, [obj[k] for k in half], [img[k] for k in half], fit.K, fit.dist,
                          [fit.rvecs[k] for k in half], [fit.tvecs[k] for k in half], fit.names, iterations=3)
            cameras.append(CameraModel(fit.model, image_size, part.K, part.dist))
        diff = projection_difference(cameras[0], cameras[1], pixels, refine=False)
        out.append(float(np.sqrt(np.nanmean(diff ** 2)) / 2.0))
    return out


def stated_sigma(covariance_rms: float | None, split_estimates: list[float]) -> float | None:
    """The honest 1-sigma: the larger of the covariance figure and the mean of the split estimates."""
    candidates = [v for v in [covariance_rms, float(np.mean(split_estimates)) if split_estimates else None]
                  if v is not None and np.isfinite(v)]
    return max(candidates) if candidates else None
