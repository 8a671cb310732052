"""A template of a point's neighbourhood in one frame, as another frame should see it; NCC search for it.

The neighbourhood is taken to be a plane through the point's world position `X` with normal `n` (a target on
the ground: up; a board on a post or a wall: facing the source camera). For every pixel of a square around the
predicted position in the destination frame, its ray meets the plane; that plane point, projected into the
source frame, is where the template samples the source image (the plane-induced homography, through both
lenses' distortion, exact rather than linearised). Positions are relative: the plane point seen at the
prediction maps onto the source mark, so a pose error shifts the template, not its centre. Where the source is minified, it is
blurred first (a Gaussian of the footprint) so that the template does not alias.

`search` correlates the template over a window (OpenCV `TM_CCOEFF_NORMED`, normalized cross-correlation), and
returns the best peak (sub-pixel by a parabola through its neighbours), its score and the best score of any
other peak in the window (a repeated pattern or a second candidate).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from core.camera import CameraModel


@dataclass(frozen=True)
class View:
    """A frame as the template code needs it: image (gray), camera, pose."""

    image: np.ndarray
    camera: CameraModel
    C_world: np.ndarray
    R_world_camera: np.ndarray


@dataclass(frozen=True)
class Match:
    uv: np.ndarray        # (2,) best peak, distorted pixels of the destination frame
    score: float          # NCC at the peak, -1..1
    second: float         # best NCC of another peak in the window (-1 if none)
    second_uv: np.ndarray


MAP_GRID = 5   # plane_map's exact samples per side of the square; bilinear in between


@lru_cache(maxsize=8)
def _grid_weights(half: int, n: int) -> np.ndarray:
    """(2 half + 1, n) weights of the bilinear interpolation from `n` evenly spaced nodes over [-half, half] (the
    first and last on the square's edges) to every pixel offset, along one axis."""
    size = 2 * half + 1
    x = np.arange(size) * (n - 1) / (size - 1)
    left = np.minimum(np.floor(x).astype(int), n - 2)
    weights = np.zeros((size, n))
    weights[np.arange(size), left] = 1.0 - (x - left)
    weights[np.arange(size), left + 1] = x - left
    weights.flags.writeable = False
    return weights


def plane_map(src: View, src_uv, dst: View, dst_uv, X, normal, half: int):
    """(map_u, map_v) float32 (2 half + 1)^2 source pixels of the destination square around `dst_uv`; NaN where
    the ray misses the plane. See the module docstring.

    The map is exact at `MAP_GRID` x `MAP_GRID` nodes (the centre one of them) and bilinear between them: over a
    template the plane-induced homography through both lenses is smooth enough for it (within 0.012 px of the
    map computed at every pixel on bench/mark_propagation.py's templates, tested on oblique ground views), at a
    third of the cost."""
    n = MAP_GRID
    nodes = np.linspace(-half, half, n)
    du, dv = np.meshgrid(nodes, nodes)
    pixels = np.column_stack([du.ravel() + dst_uv[0], dv.ravel() + dst_uv[1]])
    rays_world = dst.camera.rays(pixels) @ np.asarray(dst.R_world_camera).T
    n_world = np.asarray(normal, dtype=np.float64)
    denom = rays_world @ n_world
    with np.errstate(divide="ignore", invalid="ignore"):
        t = float((np.asarray(X) - dst.C_world) @ n_world) / denom
    Q = dst.C_world + t[:, None] * rays_world
    Q[~(t > 0)] = np.nan
    R_camera_world = np.asarray(src.R_world_camera).T
    projected = src.camera.project((Q - src.C_world) @ R_camera_world.T)
    centre = projected[len(projected) // 2]   # the plane point seen at `dst_uv` goes onto the source mark
    src_nodes = projected - centre + np.asarray(src_uv, float)
    W = _grid_weights(half, n)
    map_u = W @ src_nodes[:, 0].reshape(n, n) @ W.T
    map_v = W @ src_nodes[:, 1].reshape(n, n) @ W.T
    return map_u.astype(np.float32), map_v.astype(np.float32)


def warp_template(src: View, src_uv, dst: View, dst_uv, X, normal, half: int):
    """(template float32 or None, magnification) of the plane through X with `normal`; the magnification is the
    destination's size over the source's (square root of the area ratio)."""
    map_u, map_v = plane_map(src, src_uv, dst, dst_uv, X, normal, half)
    if not (np.all(np.isfinite(map_u)) and np.all(np.isfinite(map_v))):
        return None, math.nan
    c = half
    J = np.array([[map_u[c, c + 1] - map_u[c, c - 1], map_u[c + 1, c] - map_u[c - 1, c]],
                  [map_v[c, c + 1] - map_v[c, c - 1], map_v[c + 1, c] - map_v[c - 1, c]]]) / 2.0
    footprint = _largest_singular_value(J)  # source px per destination px (worst axis)
    area_scale = float(abs(J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]))
    h, w = src.image.shape[:2]
    u0, u1 = int(math.floor(map_u.min())) - 8, int(math.ceil(map_u.max())) + 9   # the maps are finite here
    v0, v1 = int(math.floor(map_v.min())) - 8, int(math.ceil(map_v.max())) + 9
    if u0 < 0 or v0 < 0 or u1 > w or v1 > h:
        return None, math.nan
    crop = np.asarray(src.image[v0:v1, u0:u1], dtype=np.float32)
    if footprint > 1.2:
        crop = cv2.GaussianBlur(crop, (0, 0), 0.5 * math.sqrt(footprint ** 2 - 1.0))
    template = cv2.remap(crop, map_u - u0, map_v - v0, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return template, 1.0 / math.sqrt(max(area_scale, 1e-18))


def _largest_singular_value(J: np.ndarray) -> float:
    """The larger singular value of a 2x2 matrix (closed form: the square root of the larger eigenvalue of J^T J)."""
    a, b, c, d = (float(x) for x in J.ravel())
    s = a * a + b * b + c * c + d * d
    det = a * d - b * c
    return math.sqrt(0.5 * (s + math.sqrt(max(s * s - 4.0 * det * det, 0.0))))


def _parabola(left: float, centre: float, right: float) -> float:
    denom = left - 2 * centre + right
    return 0.0 if denom >= 0 else float(np.clip(0.5 * (left - right) / denom, -0.5, 0.5))


def _scores(image: np.ndarray, template: np.ndarray, centre, radius: int):
    """(NCC of `template` at every centre within `radius` px of `centre`, the window's top-left corner (u0, v0)),
    the window clipped at the image edge; None if too little of it is on the image or the template is flat."""
    half = template.shape[0] // 2
    h, w = image.shape[:2]
    cu, cv_ = int(round(centre[0])), int(round(centre[1]))
    u0, v0 = max(cu - radius - half, 0), max(cv_ - radius - half, 0)
    u1, v1 = min(cu + radius + half + 1, w), min(cv_ + radius + half + 1, h)   # clipped at the image edge
    if u1 - u0 < 2 * half + 1 or v1 - v0 < 2 * half + 1:
        return None
    window = np.asarray(image[v0:v1, u0:u1], dtype=np.float32)
    if float(template.std()) < 1e-3:
        return None
    scores = cv2.matchTemplate(window, template.astype(np.float32), cv2.TM_CCOEFF_NORMED)
    return np.nan_to_num(scores, nan=-1.0), u0, v0


def best_ncc(image: np.ndarray, template: np.ndarray, centre, radius: int) -> float | None:
    """The best NCC of `template` within `radius` px of `centre` (what `search(...).score` gives), without the
    peak's position and the search for a second one; None if off the image."""
    found = _scores(image, template, centre, radius)
    return None if found is None else float(found[0].max())


def search(image: np.ndarray, template: np.ndarray, centre, radius: int, exclusion_px: float) -> Match | None:
    """Best NCC match of `template` whose centre lies within `radius` px of `centre`; None if off the image."""
    found = _scores(image, template, centre, radius)
    if found is None:
        return None
    scores, u0, v0 = found
    half = template.shape[0] // 2
    iy, ix = np.unravel_index(int(np.argmax(scores)), scores.shape)
    best = float(scores[iy, ix])
    dx = _parabola(scores[iy, ix - 1], best, scores[iy, ix + 1]) if 0 < ix < scores.shape[1] - 1 else 0.0
    dy = _parabola(scores[iy - 1, ix], best, scores[iy + 1, ix]) if 0 < iy < scores.shape[0] - 1 else 0.0
    uv = np.array([u0 + half + ix + dx, v0 + half + iy + dy])
    yy, xx = np.mgrid[0:scores.shape[0], 0:scores.shape[1]]
    others = np.hypot(xx - ix, yy - iy) > exclusion_px
    # a second peak: a local maximum outside the exclusion disc
    dilated = cv2.dilate(scores, np.ones((3, 3), np.uint8))
    peaks = others & (scores >= dilated - 1e-7)
    second, second_uv = -1.0, np.full(2, np.nan)
    if np.any(peaks):
        k = int(np.argmax(np.where(peaks, scores, -2.0)))
        sy, sx = np.unravel_index(k, scores.shape)
        second, second_uv = float(scores[sy, sx]), np.array([u0 + half + sx, v0 + half + sy], float)
    return Match(uv, best, second, second_uv)


def ecc_refine(image: np.ndarray, template: np.ndarray, uv, max_shift_px: float = 2.0):
    """Sub-pixel position of `template` near `uv` by ECC (OpenCV `findTransformECC`, translation only): free of
    the pixel-locking of a parabola through NCC scores. (uv, ok)."""
    half = template.shape[0] // 2
    pad = int(math.ceil(max_shift_px)) + 2
    size = 2 * (half + pad) + 1
    uv = np.asarray(uv, dtype=np.float64)
    h, w = image.shape[:2]
    if not (half + pad + 1 <= uv[0] < w - half - pad - 1 and half + pad + 1 <= uv[1] < h - half - pad - 1):
        return uv, False
    x0, y0 = int(uv[0]) - half - pad - 1, int(uv[1]) - half - pad - 1
    crop = np.asarray(image[y0:y0 + size + 3, x0:x0 + size + 3], np.float32)
    window = cv2.getRectSubPix(crop, (size, size), (float(uv[0] - x0), float(uv[1] - y0)))
    warp = np.array([[1.0, 0.0, float(pad)], [0.0, 1.0, float(pad)]], dtype=np.float32)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-4)
    try:
        _, warp = cv2.findTransformECC(template.astype(np.float32), window, warp, cv2.MOTION_TRANSLATION, criteria,
                                       None, 3)
    except cv2.error:
        return uv, False
    shift = np.array([warp[0, 2] - pad, warp[1, 2] - pad], dtype=np.float64)
    if not np.all(np.isfinite(shift)) or np.linalg.norm(shift) > max_shift_px:
        return uv, False
    return uv + shift, True
