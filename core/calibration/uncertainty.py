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
- `fold_check(fit, pixels, D)`: the views in FOLDS contiguous blocks; each block is left out in turn and the rest
  refined from the full solution (one Gauss-Newton step). For white corner noise the change of a nested refit
  has covariance C_part - C_full (C_part: the refit's own covariance at the full fit's corner noise), so the
  covariance predicts each fold's mean square projection change; the observed change over the predicted one
  (`FoldCheck.ratio`, about 1 for white noise) says how far the views disagree beyond what the residuals
  promise (corner errors shared within a view or between neighbouring frames: a bent board, blur, rolling
  shutter, a model that misses something). The prediction is the fold's own information, not its share of the
  views: a half of 10 views holds far less than half the information (its 1-sigma came out 1.3 x, up to 2.7 x,
  sqrt(2) x the full one's), where a four-fifths fold holds close to four fifths.
- `stated_sigma(covariance_rms, check, bias_px)`: the number the verdict and the user get: the covariance figure,
  times the fold ratio where the folds disagree significantly more than white noise explains (`FoldCheck.p_value`
  under FOLD_ALPHA: never scaled down, and not scaled up by the check's own sampling noise), and in quadrature
  the projection bias the specification test (specification.py) estimates for a model it could not reject.
  Why a test and not max(1, ratio): the ratio of five folds scatters widely under white noise, and max(1, .)
  of a ratio about 1 is biased upwards. On 43 rendered 20 s board videos (`bench/calibrate_video.py
  --honesty-seeds 43` prints these) the fold ratio has RMS 1.06 and correlation 0.13 with true / covariance;
  true / stated is 0.86 (90 % of resampled clip sets 0.71-0.97), 0.80 with max(1, ratio); the 15 fps and the
  I B B P clips (9 each) 1.20 and 1.07. The first 19 of the 43 gave 0.64: one clip's ratio is one draw of its
  focal-length mode (0.05 to 2), so a few clips do not judge the figure.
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

import numpy as np

from core.calibration.diagnostics import best_rotation, perturbed_camera
from core.calibration.fdist import f_survival
from core.calibration.rays import unit_rays
from core.calibration.refine import Fit, point_jacobians, rodrigues
from core.camera.model import CameraModel

FOLDS = 5
# The fold check inflates the stated figure only when its ratio is this unlikely under white corner noise.
FOLD_ALPHA = 0.05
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
    variance_px4: list[float]  # per fold, the variance of observed_px2 under white corner noise
    residual_dof: int  # the degrees of freedom of the corner noise estimate

    @property
    def ratio(self) -> float:
        """sqrt(sum observed / sum predicted): about 1 for white corner noise, above when errors are correlated."""
        return float(np.sqrt(sum(self.observed_px2) / sum(self.expected_px2)))

    @property
    def effective_dof(self) -> float:
        """Satterthwaite's degrees of freedom of sum(observed) (a sum of weighted chi-squares under white noise):
        2 E^2 / Var, the folds taken as independent."""
        total_variance = sum(self.variance_px4)
        return 2.0 * sum(self.expected_px2) ** 2 / total_variance if total_variance > 0 else float("inf")

    @property
    def p_value(self) -> float:
        """P(a ratio this large or larger | white corner noise): ratio^2 against F(effective_dof, residual_dof)
        (the prediction uses the residuals' estimate of the noise)."""
        return f_survival(self.ratio ** 2, self.effective_dof, max(self.residual_dof, 1))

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
    n_views = len(fit.rvecs)
    a, G = point_jacobians(fit, X)  # d pixel / d intrinsics (P, 2, n), d pixel / d camera-frame point (P, 2, 3)
    R, dR = rodrigues(np.hstack(fit.rvecs).T)  # (N, 3, 3), (N, 3 k, 3, 3): dR / d r_k
    t = np.hstack(fit.tvecs).T  # (N, 3)
    board = np.matmul(X[None, :, :] - t[:, None, :], R)  # R_i^T (X - t_i): the point in each board's frame
    # d camera-frame point / d pose of view i (the camera placed by the mean of the views' mappings): rotation
    # columns dR_k board, translation columns the identity, each over the number of views.
    dX_rotation = np.matmul(dR.reshape(n_views, 1, 9, 3), board[:, :, :, None]).reshape(n_views, -1, 3, 3)
    J_rotation = np.matmul(G[None], dX_rotation.transpose(0, 1, 3, 2)) / n_views  # (N, P, 2, 3)
    J_view = np.concatenate([J_rotation, np.broadcast_to(G[None] / n_views, J_rotation.shape)], axis=3)
    V_inv_W_T = np.matmul(fit.V_inv, fit.W.transpose(0, 2, 1))  # (N, 6, n)
    a = a - np.matmul(J_view, V_inv_W_T[:, None]).sum(axis=0)
    trace_Q = np.einsum("npuk,npuk->p", np.matmul(J_view, fit.V_inv[:, None]), J_view)
    variance = np.einsum("pun,nm,pum->p", a, cov, a) + fit.sigma2 * trace_Q
    out = np.sqrt(np.clip(variance, 0, None))
    out[~valid] = np.nan
    return out


def fold_check(fit: Fit, pixels: np.ndarray, D: np.ndarray, sequence: list[int] | None = None,
               folds: int | None = None) -> FoldCheck | None:
    """Leave-one-fold-out refits against the full calibration: per fold, the observed mean over `pixels` of
    |projection change|^2 (px^2, rotation absorbed: `D`, the pixels' Jacobian from `pixel_jacobian` on
    `fit.names`, times the intrinsics' change) and what the covariance predicts for it. Each refit is one
    Gauss-Newton step from the full solution with the fold's views left out (`Fit.without_views`: no new
    projections; the fold's change is a fraction of a 1-sigma, where the problem is linear). The folds are
    contiguous blocks of the views in `sequence` order (their position in the input; default as given), so that
    neighbouring frames of a video, which share their errors, leave together. `folds`: FOLDS, or one per view
    (leave one out) under 2 x FOLDS views, where the ratio of five folds scatters most. None with fewer than
    MIN_FOLD_VIEWS views, or when no fold's remaining views determine the intrinsics."""
    n = len(fit.rvecs)
    if n < MIN_FOLD_VIEWS or fit.S_views is None:
        return None
    cov_full = fit.covariance()
    if cov_full is None:
        return None
    order = np.argsort(np.arange(n) if sequence is None else np.asarray(sequence), kind="stable")
    observed, expected, variance, held_fraction = [], [], [], []
    folds = folds or (FOLDS if n >= 2 * FOLDS else n)
    valid = np.all(np.isfinite(D), axis=(0, 2))
    D = D[:, valid]
    M = np.einsum("jna,kna->jk", D, D) / D.shape[1]  # mean over the pixels of D^T D: observed = delta^T M delta
    for held in np.array_split(order, folds):
        step = fit.without_views(held)
        if step is None:
            continue
        delta, S_keep, _, obs_keep = step
        change = np.einsum("jna,j->na", D, delta)
        observed.append(float(np.mean(np.sum(change * change, axis=1))))
        held_fraction.append(1.0 - obs_keep / fit.n_obs)
        # For white corner noise of the full fit's sigma, Cov(part - full) = C_part - C_full (nested fits).
        delta_cov = np.linalg.inv(S_keep) * fit.sigma2 - cov_full
        MC = M @ delta_cov
        expected.append(float(np.trace(MC)))
        variance.append(float(2.0 * np.sum(MC * MC.T)))  # Var(d^T M d) = 2 tr((M C)^2) for d ~ N(0, C)
    if not expected or sum(expected) <= 0:
        return None
    return FoldCheck(observed, expected, held_fraction, variance, fit.dof)


def fold_scale(check: FoldCheck | None) -> float:
    """The factor the fold check puts on the covariance figure: its ratio where significant (above), else 1."""
    if check is None or check.ratio <= 1.0 or check.p_value >= FOLD_ALPHA:
        return 1.0
    return check.ratio


def stated_sigma(covariance_rms: float | None, check: FoldCheck | None, bias_px: float = 0.0) -> float | None:
    """The honest 1-sigma: the covariance figure, scaled up by the fold check's ratio when the views disagree
    significantly more than the residuals promise (`FoldCheck.p_value` < FOLD_ALPHA; never scaled down), with the
    model's estimated projection bias (`bias_px`, RMS px: solve.check_projection) added in quadrature."""
    if covariance_rms is None or not np.isfinite(covariance_rms):
        return None
    scaled = covariance_rms * fold_scale(check)
    return float(np.hypot(scaled, bias_px or 0.0))
