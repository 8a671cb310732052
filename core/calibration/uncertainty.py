"""An uncertainty that holds: the projection 1-sigma from the covariance, checked by leave-one-fold-out refits.

- `projection_sigma(camera, names, cov, pixels)`: per pixel, the RMS length (px) of the projection change when
  the intrinsics vary with covariance `cov` (poses eliminated, corner noise estimated from the residuals), the
  small rotation between two calibrations absorbed as in `diagnostics.projection_difference` (so the figure is
  that of points far away, "at infinity", compared mrcal style). Linear propagation: D, the change of each
  pixel per unit of each parameter, rotation refitted, by central differences (`pixel_jacobian`);
  sigma^2 = trace(D C D^T).
- `projection_sigma_at_distance(fit, camera, pixels, distance_m)`: mrcal's figure for points at a chosen
  distance: the point fixed in the boards' frames, the camera placed by the mean of the views' poses, intrinsics
  and poses varying jointly (their full covariance from the fit's normal blocks). The calibration result gives
  it at the median board distance (`uncertainty["at_board_distance"]`).
- `fold_check(fit, obj, img, image_size, pixels, D)`: the views in FOLDS contiguous blocks; each block is left
  out in turn and the rest refined from the full solution. For white corner noise the change of a nested refit
  has covariance C_part - C_full (C_part: the refit's own covariance at the full fit's corner noise), so the
  covariance predicts each fold's mean square projection change; the observed change over the predicted one
  (`FoldCheck.ratio`, about 1 for white noise) says how far the views disagree beyond what the residuals
  promise (corner errors shared within a view or between neighbouring frames: a bent board, blur, rolling
  shutter, a model that misses something). The prediction is the fold's own information, not its share of the
  views: a half of 10 views holds far less than half the information (its 1-sigma came out 1.3 x, up to 2.7 x,
  sqrt(2) x the full one's), where a four-fifths fold holds close to four fifths.
- `stated_sigma(covariance_rms, check, bias_px)`: the number the verdict and the user get: the covariance figure
  times max(1, ratio) (never scaled down: a ratio below 1 is the check's own sampling noise), and in quadrature
  the projection bias the specification test (specification.py) estimates for a model it could not reject.
Why not the mean of repeated half splits (the previous rule, max(covariance, halves)): the halves were honest on
average but halves of few views are no longer "half the data" (above), and each split is a single draw.
Note on judging a stated 1-sigma: one calibration's true error over the data area is a single draw dominated by
a few modes, so its ratio to the stated 1-sigma scatters from 0.2 to 2.5 between draws; on rendered images the
corner error is 90 % a fixed function of the pose (re-rendering the same poses with new noise changes 0.008 of
its 0.024 px), so only new poses are new draws. Honesty is judged over draws (tests/calibration/).
Units: px.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from core.calibration.diagnostics import best_rotation, perturbed_camera, projection_difference
from core.calibration.rays import unit_rays
from core.calibration.refine import Fit, point_jacobians, refine
from core.camera.model import CameraModel

FOLDS = 5
FOLD_ITERATIONS = 3  # from the full solution a fold's refit converges in 3 steps (to ~1 % of its change)
MIN_FOLD_VIEWS = 6   # fewer views: leaving a fold out leaves too little to refit; no fold check
# Finite-difference step of the pixel Jacobian, in 1-sigmas of each parameter: small enough to stay linear where
# the parameters are strongly correlated (the rational model's k1..k6 have 1-sigmas of order 10 that cancel;
# at 1e-2 the propagated figure came out 1,000 times too large), large against float64 rounding.
JACOBIAN_STEP = 1e-5


@dataclass
class FoldCheck:
    """Per fold (`fold_check`): the observed and the predicted mean square projection change (px^2) when the
    fold is left out."""

    observed_px2: list[float]
    expected_px2: list[float]
    held_fraction: list[float]  # the share of the corners each fold holds out

    @property
    def ratio(self) -> float:
        """sqrt(sum observed / sum predicted): about 1 for white corner noise, above when errors are correlated."""
        return float(np.sqrt(sum(self.observed_px2) / sum(self.expected_px2)))

    def fold_ratios(self) -> list[float]:
        return [float(np.sqrt(o / e)) if e > 0 else float("nan") for o, e in zip(self.observed_px2,
                                                                                  self.expected_px2)]


def pixel_jacobian(camera: CameraModel, names: list[str], cov: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    """D (n, N, 2): the change of each pixel's projection per unit of each intrinsic in `names`, the rotation
    between the two cameras refitted (rays at infinity); central differences of JACOBIAN_STEP x each 1-sigma
    (`cov`). NaN where a pixel cannot be unprojected."""
    pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    rays, valid = unit_rays(camera, pixels)
    sigma = np.sqrt(np.clip(np.diag(cov), 0, None))
    D = np.zeros((len(names), len(pixels), 2))
    for j, name in enumerate(names):
        step = sigma[j] * JACOBIAN_STEP if sigma[j] > 0 else 1e-9
        projected = []
        for signed in (step, -step):
            moved = perturbed_camera(camera, [name], np.array([signed]))
            rays_moved, valid_moved = unit_rays(moved, pixels)
            ok = valid & valid_moved
            projected.append(moved.project(rays @ best_rotation(rays[ok], rays_moved[ok]).T))
        D[j] = (projected[0] - projected[1]) / (2 * step)
    D[:, ~valid] = np.nan
    return D


def projection_sigma(camera: CameraModel, names: list[str], cov: np.ndarray, pixels: np.ndarray,
                     D: np.ndarray | None = None) -> np.ndarray:
    """1-sigma (px, RMS length of the 2-D change) of each pixel's projection, (N,); NaN where it cannot be
    unprojected. `D`: `pixel_jacobian`'s, when already computed."""
    D = pixel_jacobian(camera, names, cov, pixels) if D is None else D
    variance = np.einsum("jna,jk,kna->n", D, cov, D)
    return np.sqrt(np.clip(variance, 0, None))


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


def fold_check(fit: Fit, obj: list[np.ndarray], img: list[np.ndarray], image_size: tuple[int, int],
               pixels: np.ndarray, D: np.ndarray, sequence: list[int] | None = None,
               folds: int | None = None) -> FoldCheck | None:
    """Leave-one-fold-out refits against the full calibration: per fold, the observed mean over `pixels` of
    |projection change|^2 (px^2, rotation absorbed) and what the covariance predicts for it (`D`: the pixels'
    Jacobian from `pixel_jacobian`, on `fit.names`). The folds are contiguous blocks of the views in `sequence`
    order (their position in the input; default as given), so that neighbouring frames of a video, which share
    their errors, leave together. `folds`: FOLDS, or one per view (leave one out) under 2 x FOLDS views, where
    the ratio of five folds scatters most. None with fewer than MIN_FOLD_VIEWS views."""
    n = len(obj)
    if n < MIN_FOLD_VIEWS:
        return None
    cov_full = fit.covariance()
    if cov_full is None:
        return None
    full = CameraModel(fit.model, image_size, fit.K, fit.dist)
    order = np.argsort(np.arange(n) if sequence is None else np.asarray(sequence), kind="stable")
    observed, expected, held_fraction = [], [], []
    total = sum(len(o) for o in obj)
    folds = folds or (FOLDS if n >= 2 * FOLDS else n)
    for held in np.array_split(order, folds):
        keep = np.sort(np.setdiff1d(order, held))
        part = refine(fit.model, [obj[k] for k in keep], [img[k] for k in keep], fit.K, fit.dist,
                      [fit.rvecs[k] for k in keep], [fit.tvecs[k] for k in keep], fit.names,
                      iterations=FOLD_ITERATIONS)
        held_fraction.append(sum(len(obj[k]) for k in held) / total)
        moved = CameraModel(fit.model, image_size, part.K, part.dist)
        observed.append(float(np.nanmean(projection_difference(full, moved, pixels, refine=False) ** 2)))
        cov_part = part.covariance()
        if cov_part is not None and part.sigma2 > 0:
            # For white corner noise of the full fit's sigma, Cov(part - full) = C_part - C_full (nested fits).
            delta = cov_part * (fit.sigma2 / part.sigma2) - cov_full
            expected.append(float(np.nanmean(np.einsum("jna,jk,kna->n", D, delta, D))))
        else:  # the kept views alone do not determine every parameter: the count-based figure, f / (1 - f)
            f = held_fraction[-1]
            expected.append(float(np.nanmean(np.einsum("jna,jk,kna->n", D, cov_full, D))) * f / (1 - f))
    return FoldCheck(observed, expected, held_fraction) if expected and sum(expected) > 0 else None


def stated_sigma(covariance_rms: float | None, check: FoldCheck | None, bias_px: float = 0.0) -> float | None:
    """The honest 1-sigma: the covariance figure, scaled up by the fold check's ratio when the views disagree
    more than the residuals promise (never scaled down: below 1 the ratio is sampling noise of the check), with
    the model's estimated projection bias (`bias_px`, RMS px: solve.check_projection) added in quadrature."""
    if covariance_rms is None or not np.isfinite(covariance_rms):
        return None
    scaled = covariance_rms * max(1.0, check.ratio) if check is not None else covariance_rms
    return float(np.hypot(scaled, bias_px or 0.0))
