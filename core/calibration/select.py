"""Diversity selection: the most varied subset of detected views, so a 2,000-frame video solves in seconds.

Each view becomes a feature vector (`view_features`), in the spirit of ROS camera_calibration's X / Y / size /
skew, extended with what the paper asks for:
- x, y: board centre as a fraction of the image width / height (the 9 zones follow from these);
- size: sqrt(board quad area / image area);
- skew: ROS's measure, 2 |pi/2 - angle at the first outer corner|, clipped to 1;
- roll: the board's x axis direction in the image, as (cos 2a, sin 2a), so 0 and 90 degree rotations differ
  while a 180 degree turn (the same board) does not;
- tilt_x, tilt_y: log ratio of opposite outer edges (perspective foreshortening: oblique views).
`select_diverse` runs greedy farthest-point sampling (k-centre) on the weighted features, starting from the
sharpest of the largest views; every zone that holds any view is represented before the cap applies.
"""
from __future__ import annotations

import numpy as np

FEATURE_NAMES = ("x", "y", "size", "skew", "roll_c", "roll_s", "tilt_x", "tilt_y")
FEATURE_WEIGHTS = np.array([1.0, 1.0, 1.5, 0.7, 0.35, 0.35, 1.0, 1.0])


def outer_corners(corners: np.ndarray, board_size: tuple[int, int]) -> np.ndarray:
    """The four outer inner-corners (..., 4, 2) of views' corners (..., M, 2): first, end of first row, last,
    start of last row."""
    cols, rows = board_size
    grid = np.asarray(corners).reshape(corners.shape[:-2] + (rows, cols, 2))
    return np.stack([grid[..., 0, 0, :], grid[..., 0, -1, :], grid[..., -1, -1, :], grid[..., -1, 0, :]], axis=-2)


def view_features(corners: np.ndarray, board_size: tuple[int, int], image_size: tuple[int, int]) -> np.ndarray:
    """The feature vectors of FEATURE_NAMES (..., 8) of views' corners (..., M, 2): one view (M, 2) or many at
    once (N, M, 2)."""
    w, h = image_size
    corners = np.asarray(corners, dtype=np.float64)
    quad = outer_corners(corners, board_size)
    centre = corners.mean(axis=-2)
    x, y = quad[..., 0], quad[..., 1]
    area = 0.5 * np.abs(np.sum(x * np.roll(y, 1, axis=-1), axis=-1) - np.sum(y * np.roll(x, 1, axis=-1), axis=-1))
    size = np.sqrt(area / (w * h))
    a, b, d = quad[..., 1, :] - quad[..., 0, :], quad[..., 2, :] - quad[..., 1, :], quad[..., 3, :] - quad[..., 0, :]
    top, bottom = np.linalg.norm(a, axis=-1), np.linalg.norm(quad[..., 2, :] - quad[..., 3, :], axis=-1)
    left, right = np.linalg.norm(d, axis=-1), np.linalg.norm(b, axis=-1)
    angle = np.arccos(np.clip(np.sum(a * d, axis=-1) / (top * left + 1e-12), -1, 1))
    skew = np.minimum(1.0, 2.0 * np.abs(np.pi / 2 - angle))
    roll = np.arctan2(a[..., 1], a[..., 0])
    tilt_x = np.log((top + 1e-9) / (bottom + 1e-9))
    tilt_y = np.log((left + 1e-9) / (right + 1e-9))
    return np.stack([centre[..., 0] / w, centre[..., 1] / h, size, skew, np.cos(2 * roll), np.sin(2 * roll),
                     tilt_x * 3.0, tilt_y * 3.0], axis=-1)


def zone_of(point: np.ndarray, image_size: tuple[int, int], grid: int = 3) -> int:
    """Index 0..grid*grid-1 (row-major) of the zone holding a pixel."""
    w, h = image_size
    col = min(grid - 1, max(0, int(point[0] / w * grid)))
    row = min(grid - 1, max(0, int(point[1] / h * grid)))
    return row * grid + col


def select_diverse(features: np.ndarray, max_views: int, quality: np.ndarray | None = None,
                   zones: np.ndarray | None = None) -> np.ndarray:
    """Indices (sorted) of at most `max_views` rows of `features` chosen by weighted farthest-point sampling.

    `quality` (lower is better, e.g. edge width) breaks near ties; `zones` (zone index per view) makes sure
    each occupied zone contributes its first pick before the rest is spread by distance.
    """
    n = len(features)
    if n <= max_views:
        return np.arange(n)
    f = features * FEATURE_WEIGHTS
    penalty = np.zeros(n)
    if quality is not None and np.any(np.isfinite(quality)):
        spread = np.nanmax(quality) - np.nanmin(quality)
        penalty = np.nan_to_num(0.02 * (quality - np.nanmin(quality)) / (spread + 1e-9))
    first = int(np.argmax(f[:, 2] - penalty))
    chosen = [first]
    nearest = np.linalg.norm(f - f[first], axis=1)
    if zones is not None:
        for zone in np.unique(zones):
            if len(chosen) >= max_views:
                break
            if np.any(zones[chosen] == zone):
                continue
            members = np.flatnonzero(zones == zone)
            pick = int(members[np.argmax(nearest[members] - penalty[members])])
            chosen.append(pick)
            nearest = np.minimum(nearest, np.linalg.norm(f - f[pick], axis=1))
    while len(chosen) < max_views:
        score = nearest - penalty
        score[chosen] = -np.inf
        pick = int(np.argmax(score))
        chosen.append(pick)
        nearest = np.minimum(nearest, np.linalg.norm(f - f[pick], axis=1))
    return np.sort(np.array(chosen))
