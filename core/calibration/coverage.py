"""Coverage that means what it says: how full each image zone is, how far out the corners reach, where to go next.

- `cell_fill(counts)`: per cell of a corner-count grid, min(1, count / well-covered count), the well-covered count
  being the median over the cells (the cells holding data when more than half are empty), so a zone with 4 of
  1,300 corners reads 0.03, not "covered".
- `coverage_percent(points, image_size)`: 100 x the mean fill of the 9 zones of the paper's 3x3 grid.
- `radius_reach(points, image_size)`: the 99th percentile of the corners' distance from the image centre, as a
  fraction of the half diagonal (1.0: the corners reach the image corners, where distortion is largest).
- `view_bars(features)`: ROS camera_calibration's progress bars: the spread of the views' board centre x, y, size
  and skew against the spread a complete set has (fractions 0..1).
- `next_views(zone_fill, reach, bars)`: plain hints telling the user where to hold the board next.
"""
from __future__ import annotations

import numpy as np

from core.calibration.diagnostics import GOOD_REACH, coverage_grid
from core.calibration.select import FEATURE_NAMES

# ROS camera_calibration's ideal spreads of x, y, size and skew (its `param_ranges`).
BAR_RANGES = {"x": 0.7, "y": 0.7, "size": 0.4, "skew": 0.5}
WELL_FILLED = 0.5       # a zone below this fill is named in the hints
_ZONE_NAMES = (("top-left", "top", "top-right"), ("left", "centre", "right"),
               ("bottom-left", "bottom", "bottom-right"))


def cell_fill(counts: np.ndarray) -> np.ndarray:
    """Fill 0..1 per cell: corners relative to what a well-covered cell holds (see the module docstring)."""
    counts = np.asarray(counts, dtype=np.float64)
    if not np.any(counts > 0):
        return np.zeros_like(counts)
    reference = float(np.median(counts))
    if reference <= 0:
        reference = float(np.median(counts[counts > 0]))
    return np.minimum(1.0, counts / reference)


def coverage_percent(points: np.ndarray, image_size: tuple[int, int]) -> float:
    """100 x the mean fill of the 3x3 zones (`cell_fill`)."""
    return float(100.0 * np.mean(cell_fill(coverage_grid(points, image_size, 3, 3))))


def radius_reach(points: np.ndarray, image_size: tuple[int, int]) -> float:
    """How far out the corners reach: 99th percentile radius from the image centre / half diagonal."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) == 0:
        return 0.0
    w, h = image_size
    centre = np.array([(w - 1) / 2.0, (h - 1) / 2.0])
    radius = np.linalg.norm(pts - centre, axis=1) / (0.5 * np.hypot(w, h))
    return float(min(1.0, np.percentile(radius, 99)))


def view_bars(features: np.ndarray) -> dict[str, float]:
    """Spread of the views' x, y, size and skew (rows of `select.view_features`) against ROS's ideal, 0..1."""
    features = np.asarray(features, dtype=np.float64).reshape(-1, len(FEATURE_NAMES))
    bars = {}
    for name, ideal in BAR_RANGES.items():
        column = features[:, FEATURE_NAMES.index(name)]
        spread = float(np.ptp(column)) if len(column) else 0.0
        bars[name] = float(min(1.0, spread / ideal))
    return bars


def next_views(zone_fill: np.ndarray, reach: float, bars: dict[str, float]) -> list[str]:
    """Where to hold the board next, emptiest zones first; empty when the set is complete."""
    hints = []
    order = np.argsort(np.asarray(zone_fill).ravel(), kind="stable")
    for index in order:
        r, c = divmod(int(index), 3)
        fill = float(np.asarray(zone_fill)[r, c])
        if fill >= WELL_FILLED:
            break
        hints.append(f"hold the board in the {_ZONE_NAMES[r][c]} of the image ({100 * fill:.0f} % filled)")
    if reach < GOOD_REACH:
        hints.append(f"bring corners nearer the image corners (they reach {100 * reach:.0f} % of the way)")
    if bars.get("size", 1.0) < 1.0:
        hints.append("vary the distance: hold the board closer to the camera and farther away")
    if bars.get("skew", 1.0) < 1.0:
        hints.append("tilt the board more (about 30-45 degrees) left-right and up-down")
    return hints
