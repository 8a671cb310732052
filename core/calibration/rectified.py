"""Corners located again in the plane tangent to each corner's ray, once a first calibration is known.

Why: a corner refinement finds the point where the image gradients of the board's straight edges meet. Through a
distorting lens those edges are curved within the refinement window, and the point found is pulled outwards
(away from the image centre, more with the radius). That bias is shared by every view, so no number of views
averages it out: the solve absorbs it into the distortion and it stays in the projection as a floor. Measured on
rendered stills against the true corners (0.7 px blur, 1.5 grey levels of noise, the detector's windows; 3 pose
sets of 40 views, `python bench/calibration_accuracy.py --corners 3`):

| lens | cornerSubPix: RMS, radial bias | here: RMS, radial bias |
|---|---|---|
| fisheye, 270 px focal length, small boards | 0.030 px, +0.021 px | 0.014 px, -0.002 px |
| pinhole k1 = -0.28, 640 px | 0.024 px, +0.006 px | 0.012 px, 0.000 px |

How (Foerstner's corner operator in warped coordinates): for the pixels p of the corner's window, with image
gradients g (Sobel), the corner q is the point every gradient is orthogonal to, sum w g g^T (p - q) = 0, solved
in closed form. Here p and g are first carried into the tangent plane of the corner's ray (the first
calibration's lens model): a perspective view keeps the board's edges straight. The map from image to tangent
plane is a cubic polynomial per corner, fitted to the lens model's exact projection of a 7 x 7 grid over the
window (its misfit over the window: 1e-6 px at a fisheye's centre, 0.002 px at its image corner); gradients
transform by its inverse transposed Jacobian. Weights: a Gaussian
of the window's half-width about the current estimate, three passes. The pixels are those of the frame itself
(no resampling). Datta, Kim and Kanade ("Accurate camera calibration using iterative refinement of control
points", 2009) refine in one fronto-parallel image per view instead; the tangent plane needs no board pose.

Patches: the frame's pixels around each corner (`CornerPatches`, kept with every view at detection,
`detect.check_view`) are all this needs. The pipeline relocates still images
always, video views where the bias matters against the calibration's 1-sigma (`relocation.video_check`:
a fisheye board video, not the pinhole bench clips, whose compressed frames' noise swamps it). Cost: 6.7-7.4 ms
a view of 54 corners (`bench/calibration_accuracy.py --corners 2` prints it).
Pixel coordinates: OpenCV's (origin at the centre of the top-left pixel).
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from core.calibration.rays import unit_rays
from core.camera.model import CameraModel

# Crop beyond the largest window (px): the Sobel kernel's pixel, and the corner's move from where it was detected.
PATCH_MARGIN_PX = 3
PASSES = 3
# A corner that would move farther than this from the detector's keeps the detector's position (the two agree to
# a few hundredths of a pixel; farther means the window holds something else).
MAX_MOVE_PX = 1.0
_GRID = 7  # the tangent-plane grid per side that the polynomial map is fitted to


@dataclass
class CornerPatches:
    """Crops of one frame around its corners: `images` (M, C, C) uint8, `origins` (M, 2) int, the crops'
    top-left pixels (x, y) in the frame, `half_windows` (M,) the refinement half-windows (px)."""

    images: np.ndarray
    origins: np.ndarray
    half_windows: np.ndarray

    def subset(self, index: np.ndarray) -> "CornerPatches":
        """The crops of the corners `index`."""
        return CornerPatches(self.images[index], self.origins[index], self.half_windows[index])

    def trimmed(self, half_window: int) -> "CornerPatches":
        """The crops cut down to what `half_window` (at most every corner's) needs, with that half-window: crops
        of different frames then share a size and go through `tangent_plane_corners` together."""
        cut = (self.images.shape[1] - 1) // 2 - (int(half_window) + PATCH_MARGIN_PX)
        side = self.images.shape[1] - 2 * cut
        return CornerPatches(self.images[:, cut:cut + side, cut:cut + side], self.origins + cut,
                             np.full(len(self.images), int(half_window)))

    @staticmethod
    def joined(parts: list["CornerPatches"]) -> "CornerPatches":
        """Crops of one size from several frames as one set."""
        return CornerPatches(np.concatenate([p.images for p in parts]), np.concatenate([p.origins for p in parts]),
                             np.concatenate([p.half_windows for p in parts]))


def crop_patches(gray: np.ndarray, corners: np.ndarray, half_windows: np.ndarray) -> CornerPatches:
    """Square crops (half-side max half-window + PATCH_MARGIN_PX) of `gray` about each corner (M, 2); where a crop
    reaches past the frame's border its edge pixels are repeated."""
    half_windows = np.broadcast_to(np.asarray(half_windows, dtype=int), (len(corners),)).copy()
    radius = int(half_windows.max()) + PATCH_MARGIN_PX
    side = 2 * radius + 1
    centre = np.rint(np.asarray(corners, dtype=np.float64)).astype(int)
    origins = centre - radius
    h, w = gray.shape[:2]
    if (np.all(origins >= 0) and np.all(origins[:, 0] + side <= w) and np.all(origins[:, 1] + side <= h)):
        # every crop inside the frame: one gather from the frame's windows (a tenth of the cost of the indices below)
        images = sliding_window_view(gray, (side, side))[origins[:, 1], origins[:, 0]]
    else:
        steps = np.arange(side)
        rows = np.clip(origins[:, 1, None] + steps[None, :], 0, h - 1)
        cols = np.clip(origins[:, 0, None] + steps[None, :], 0, w - 1)
        images = gray[rows[:, :, None], cols[:, None, :]]
    return CornerPatches(images, origins, half_windows)


def _tangent_frames(camera: CameraModel, corners: np.ndarray):
    """Per corner: its unit ray z, tangent axes x (the camera's x axis made orthogonal to z) and y = z cross x, and
    the image's scale there (px per unit length in the tangent plane at distance 1), and which rays exist."""
    z, valid = unit_rays(camera, corners)
    x = np.array([1.0, 0.0, 0.0]) - z[:, :1] * z
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    eps = 1e-4
    p0 = camera.project(z)
    scale = 0.5 * (np.linalg.norm(camera.project(z + eps * x) - p0, axis=1)
                   + np.linalg.norm(camera.project(z + eps * y) - p0, axis=1)) / eps
    return z, x, y, scale, valid & np.isfinite(scale) & (scale > 0)


def _cubic_terms(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The 10 monomials of a bivariate cubic at u, v: (..., 10)."""
    return np.stack([np.ones_like(u), u, v, u * u, u * v, v * v, u ** 3, u * u * v, u * v * v, v ** 3], axis=-1)


@lru_cache(maxsize=64)
def _window(h: int):
    """A half-window h's pixel offsets du, dv (K,) from its middle pixel, and the cubic's monomials there with
    their u and v derivatives (K, 10) each, u, v the offsets over h + 2 (the reach the map is fitted over):
    shared by every corner of that window size (read-only)."""
    steps = np.arange(-h, h + 1)
    du, dv = (a.ravel() for a in np.meshgrid(steps, steps))
    u, v = du / (h + 2.0), dv / (h + 2.0)
    zero, one = np.zeros_like(u), np.ones_like(u)
    d_u = np.stack([zero, one, zero, 2 * u, v, zero, 3 * u * u, 2 * u * v, v * v, zero], axis=-1)
    d_v = np.stack([zero, zero, one, zero, u, 2 * v, zero, u * u, 2 * u * v, 3 * v * v], axis=-1)
    out = (du, dv, _cubic_terms(u, v), d_u, d_v)
    for array in out:
        array.setflags(write=False)
    return out


def tangent_plane_corners(patches: CornerPatches, corners: np.ndarray, camera: CameraModel) -> np.ndarray:
    """The corners (M, 2) px located again in their tangent planes (module docstring), from `corners` (the
    detector's, in the frame the patches were cropped from). A corner whose ray does not exist under `camera`,
    whose window leaves its crop, has no corner (a singular gradient matrix) or that would move more than
    MAX_MOVE_PX keeps its position."""
    corners = np.asarray(corners, dtype=np.float64)
    out = corners.copy()
    z, x, y, scale, valid = _tangent_frames(camera, corners)
    crop = patches.images.shape[1]
    stacked = patches.images.reshape(-1, crop).astype(np.float32)  # one Sobel call for every crop
    grad_x = cv2.Sobel(stacked, cv2.CV_32F, 1, 0, ksize=3).reshape(-1, crop, crop) / 8.0
    grad_y = cv2.Sobel(stacked, cv2.CV_32F, 0, 1, ksize=3).reshape(-1, crop, crop) / 8.0
    half = patches.half_windows
    for h in np.unique(half[valid]):
        index = np.flatnonzero(valid & (half == h))
        out[index] = _locate(index, int(h), corners, patches, grad_x, grad_y, camera, z, x, y, scale)
    return out


# `tangent_plane_corners_of_views` locates this many views' corners per job, the jobs on every core: numpy
# releases the GIL on a batch's arrays, not on one view's. 1,395 views of the bench's 60 s board video on 2 cores
# (`bench/calibrate_video.py --relocation-speed --seconds 60`): one view at a time 12.0 s, one thread per view
# 14.4 s, 16 views a job 4.8 s, the same corners (scratch runs on 557 views: 4 views a job 2.9 s, 16 2.6 s).
VIEWS_PER_JOB = 16


def tangent_plane_corners_of_views(patches: list[CornerPatches], corners: list[np.ndarray], camera: CameraModel,
                                   workers: int | None = None) -> list[np.ndarray]:
    """`tangent_plane_corners` for many views at once (the same corners): views[i]'s corners (M_i, 2) from its
    `patches[i]`, VIEWS_PER_JOB views a job on `workers` threads (default: every core). Within a job the corners
    are grouped by half-window, each crop cut to its own window (`CornerPatches.trimmed`: the same pixels and
    gradients)."""
    corners = [np.asarray(c, dtype=np.float64).reshape(-1, 2) for c in corners]
    jobs = [range(start, min(start + VIEWS_PER_JOB, len(corners))) for start in range(0, len(corners), VIEWS_PER_JOB)]

    def job(views: range) -> list[np.ndarray]:
        out = [corners[v].copy() for v in views]
        for h in np.unique(np.concatenate([patches[v].half_windows for v in views])):
            groups = [(k, np.flatnonzero(patches[v].half_windows == h)) for k, v in enumerate(views)]
            groups = [(k, index) for k, index in groups if index.size]
            joined = CornerPatches.joined([patches[views[k]].subset(index).trimmed(int(h)) for k, index in groups])
            located = tangent_plane_corners(joined, np.vstack([corners[views[k]][index] for k, index in groups]),
                                            camera)
            offset = 0
            for k, index in groups:
                out[k][index] = located[offset:offset + index.size]
                offset += index.size
        return out

    with ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1) as pool:
        return [corner for done in pool.map(job, jobs) for corner in done]


def _locate(index, h, corners, patches, grad_x, grad_y, camera, z, x, y, scale) -> np.ndarray:
    """`tangent_plane_corners` for the corners `index`, which share the half-window `h`."""
    c, zi, xi, yi, si = corners[index], z[index], x[index], y[index], scale[index]
    # The map image offset -> tangent-plane offset (both px), a cubic in offsets over `reach`, fitted to the lens
    # model's projection of a grid of tangent-plane offsets.
    reach = h + 2.0
    grid = np.linspace(-reach, reach, _GRID)
    tangent = np.stack(np.meshgrid(grid, grid), axis=-1).reshape(-1, 2)
    directions = zi[:, None, :] + (tangent[None, :, :1] * xi[:, None, :] + tangent[None, :, 1:] * yi[:, None, :]) \
        / si[:, None, None]
    centre = np.rint(c).astype(int)  # the window's middle pixel: the map is fitted about it, so that every corner
    #                                  of the group evaluates it at the same integer offsets
    image = camera.project(directions.reshape(-1, 3)).reshape(len(index), -1, 2) - centre[:, None, :]
    # A window reaching past what the model projects (a fisheye's rays near 90 degrees): that corner stays.
    mapped = np.all(np.isfinite(image), axis=(1, 2))
    image[~mapped] = tangent  # a placeholder (identity) so that every corner's system is solvable
    fit_terms = _cubic_terms(image[..., 0] / reach, image[..., 1] / reach)  # (m, grid points, 10)
    fit_terms_T = fit_terms.transpose(0, 2, 1)
    normal = np.matmul(fit_terms_T, fit_terms)
    conditioned = np.linalg.cond(normal) < 1e12
    normal[~conditioned] = np.eye(10)
    mapped &= conditioned
    coef = np.linalg.solve(normal, np.matmul(fit_terms_T, tangent / reach))  # (m, 10, 2)
    # The window: the frame's pixels within h of the rounded corner.
    du, dv, terms, d_u, d_v = _window(h)
    local = patches.origins[index]
    rows = centre[:, 1, None] + dv[None, :] - local[:, 1, None]
    cols = centre[:, 0, None] + du[None, :] - local[:, 0, None]
    crop = grad_x.shape[1]
    inside = np.all((rows >= 1) & (rows <= crop - 2) & (cols >= 1) & (cols <= crop - 2), axis=1)  # Sobel's support
    rows, cols = np.clip(rows, 0, crop - 1), np.clip(cols, 0, crop - 1)
    which = index[:, None]
    g_x = grad_x[which, rows, cols].astype(np.float64)
    g_y = grad_y[which, rows, cols].astype(np.float64)
    position = np.matmul(terms, coef) * reach  # tangent-plane px, (m, K, 2)
    J_u, J_v = np.matmul(d_u, coef), np.matmul(d_v, coef)  # d tangent / d image u and v, (m, K, 2)
    # g_tangent = J^-T g_image, J = [[J_u0, J_v0], [J_u1, J_v1]] (d tangent_i / d image_j), inverted in closed form
    det = J_u[..., 0] * J_v[..., 1] - J_v[..., 0] * J_u[..., 1]
    t_x = (J_v[..., 1] * g_x - J_u[..., 1] * g_y) / det
    t_y = (-J_v[..., 0] * g_x + J_u[..., 0] * g_y) / det
    along = t_x * position[..., 0] + t_y * position[..., 1]  # g . p
    # Per pixel, what the weighted sums need: g g^T's three entries and g (g . p), (m, K, 5)
    products = np.stack([t_x * t_x, t_x * t_y, t_y * t_y, t_x * along, t_y * along], axis=-1)
    estimate = np.zeros((len(index), 2))  # tangent-plane px from the detected corner
    solvable = np.ones(len(index), bool)
    for _ in range(PASSES):
        distance2 = (position[..., 0] - estimate[:, :1]) ** 2 + (position[..., 1] - estimate[:, 1:]) ** 2
        weight = np.exp(distance2 * (-1.0 / (h * h)))
        xx, xy, yy, bx, by = np.matmul(weight[:, None, :], products)[:, 0, :].T  # sum w g g^T, sum w g (g . p)
        determinant = xx * yy - xy * xy
        solvable = determinant > 1e-12 * (xx + yy) ** 2
        safe = np.where(solvable, determinant, 1.0)
        estimate = np.where(solvable[:, None], np.column_stack([yy * bx - xy * by, xx * by - xy * bx])
                            / safe[:, None], 0.0)
    back = camera.project(zi + (estimate[:, :1] * xi + estimate[:, 1:] * yi) / si[:, None])
    ok = mapped & inside & solvable & np.all(np.isfinite(back), axis=1) & (np.linalg.norm(back - c, axis=1)
                                                                           < MAX_MOVE_PX)
    return np.where(ok[:, None], back, c)
