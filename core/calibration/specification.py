"""Is the chosen model biased where it matters? A Hausman-style test on the projection over the data area.

The F test (solve.select_groups) asks whether a richer model fits the corners better than chance explains. A
model can fit the corners to the noise and still project wrongly: the board poses absorb part of a shape the
distortion terms cannot follow (the focal length trades with the board distance). This test asks the question
on the quantity that matters, the projection of the points at infinity over the pixels where the views put data:

- the restricted fit (efficient if it is right) and a richer fit (right either way) differ by d (N, 2) px per
  pixel, the small rotation between the two absorbed (Kabsch on the rays, as uncertainty.pixel_jacobian);
- if the restricted model is right, Cov(d) = A_rich V_rich A_rich^T - A_restricted V_restricted A_restricted^T
  (A: the pixel Jacobians, V: each fit's intrinsics covariance at the richer fit's corner noise; Hausman 1978),
  of rank q = the number of extra parameters;
- the statistic H = sum over the q leading eigen-directions of Cov(d) of (u . d)^2 / lambda; H / q against
  F(q, dof of the richer fit) (the corner noise is estimated) gives the p-value.

`excess_px2`: the mean square of d over the data area beyond what Cov(d) predicts for it (an unbiased estimate
of the restricted model's squared projection bias, its RMS over the pixels; 0 when below). `material`: the test
rejects the restricted model (p < alpha) AND its estimated squared bias exceeds the variance the richer model
adds (`expected_px2`), i.e. the richer model's expected projection error is the lower: a significant but small
bias (the statistic also weighs directions in which the projection hardly moves) is better folded into the
stated 1-sigma than paid for with a noisier model.
Units: px.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.calibration.diagnostics import best_rotation
from core.calibration.fdist import f_survival
from core.calibration.rays import unit_rays
from core.calibration.refine import Fit
from core.calibration.uncertainty import pixel_jacobian
from core.camera.model import CameraModel


@dataclass
class SpecificationTest:
    """The restricted against the richer fit, over `n_pixels` pixels of the data area."""

    statistic: float    # H, chi-square like with `dof` degrees of freedom under "the restricted model is right"
    dof: int
    p_value: float
    observed_px2: float  # mean |d|^2 over the pixels
    expected_px2: float  # mean trace of Cov(d) per pixel: what observed_px2 is on average when the model is right
    restricted_px2: float  # the restricted fit's own projection variance, mean over the pixels (its 1-sigma^2)
    n_pixels: int

    @property
    def excess_px2(self) -> float:
        return max(self.observed_px2 - self.expected_px2, 0.0)

    def material(self, alpha: float) -> bool:
        return self.p_value < alpha and self.excess_px2 > self.expected_px2


def projection_change(a: CameraModel, b: CameraModel, pixels: np.ndarray) -> np.ndarray:
    """b(R a^-1(p)) - p (N, 2) px, R the Kabsch rotation between the two cameras' rays (NaN where either
    cannot unproject)."""
    rays_a, valid_a = unit_rays(a, pixels)
    rays_b, valid_b = unit_rays(b, pixels)
    ok = valid_a & valid_b
    out = b.project(rays_a @ best_rotation(rays_a[ok], rays_b[ok]).T) - pixels
    out[~ok] = np.nan
    return out


def projection_specification_test(restricted: Fit, rich: Fit, image_size: tuple[int, int],
                                  pixels: np.ndarray) -> SpecificationTest | None:
    """The Hausman-style test of `restricted` against `rich` (nested: rich frees more intrinsics) over `pixels`
    (N, 2). None when either covariance is undetermined or no pixel projects."""
    V_rich, V_restricted = rich.covariance(), restricted.covariance()
    q = len(rich.names) - len(restricted.names)
    if V_rich is None or V_restricted is None or q <= 0 or restricted.sigma2 <= 0:
        return None
    V_restricted = V_restricted * (rich.sigma2 / restricted.sigma2)  # one corner-noise estimate for both
    cam_rich = CameraModel(rich.model, image_size, rich.K, rich.dist)
    cam_restricted = CameraModel(restricted.model, image_size, restricted.K, restricted.dist)
    pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    d = projection_change(cam_restricted, cam_rich, pixels)
    A_rich = pixel_jacobian(cam_rich, rich.names, V_rich, pixels)
    A_restricted = pixel_jacobian(cam_restricted, restricted.names, V_restricted, pixels)
    ok = np.all(np.isfinite(d), axis=1) & np.all(np.isfinite(A_rich), axis=(0, 2)) & \
        np.all(np.isfinite(A_restricted), axis=(0, 2))
    if not np.any(ok):
        return None
    d = d[ok].ravel()
    A_rich = A_rich[:, ok].reshape(len(rich.names), -1)
    A_restricted = A_restricted[:, ok].reshape(len(restricted.names), -1)
    # Cov(d) = B^T M B with B the two Jacobians stacked and M = diag(V_rich, -V_restricted): its eigen-pairs from
    # the small (n_rich + n_restricted) square matrix R M R^T of the QR factors B^T = Q R, not from the 2N x 2N.
    Q, R = np.linalg.qr(np.vstack([A_rich, A_restricted]).T)
    n_rich = len(rich.names)
    M = np.zeros((len(R), len(R)))
    M[:n_rich, :n_rich], M[n_rich:, n_rich:] = V_rich, -V_restricted
    values, small_vectors = np.linalg.eigh(R @ M @ R.T)
    lead = np.argsort(values)[::-1][:q]
    lead = lead[values[lead] > 1e-9 * max(values[lead[0]], 1e-300)]
    if lead.size == 0:
        return None
    projected = small_vectors[:, lead].T @ (Q.T @ d)
    statistic = float(np.sum(projected ** 2 / values[lead]))
    dof = int(lead.size)
    n = int(ok.sum())
    restricted_px2 = float(np.einsum("jp,jk,kp->", A_restricted, V_restricted, A_restricted) / n)
    return SpecificationTest(statistic, dof, f_survival(statistic / dof, dof, max(rich.dof, 1)),
                             float(d @ d / n), float(np.trace(R @ M @ R.T) / n), restricted_px2, n)
