"""Where to put the labels of points drawn on an image so that they neither overlap nor leave the image.

Greedy placement, points in the order given (put the important ones first): each label tries the spots
around its point (right, left, right-above, right-below, left-above, left-below, then further up and down) and takes the
first that overlaps no label placed before and stays inside the image; when none is free it takes the one that
overlaps least, moved inside the image. Units are those of `bounds` (image pixels); rectangles are
(x, y, width, height) with y down.
"""
from __future__ import annotations

GAP = 4.0


def _overlap(a, b) -> float:
    dx = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    dy = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    return dx * dy if dx > 0 and dy > 0 else 0.0


def _inside(rect, bounds) -> bool:
    return rect[0] >= 0 and rect[1] >= 0 and rect[0] + rect[2] <= bounds[0] and rect[1] + rect[3] <= bounds[1]


def _clamp(rect, bounds):
    x = min(max(rect[0], 0.0), max(0.0, bounds[0] - rect[2]))
    y = min(max(rect[1], 0.0), max(0.0, bounds[1] - rect[3]))
    return (x, y, rect[2], rect[3])


def place_labels(points, sizes, bounds, clearance: float = 10.0, rings: int = 4) -> list[tuple[float, float]]:
    """Top-left corners of the labels of `points` [(x, y)] with `sizes` [(w, h)] inside `bounds` (w, h);
    `clearance` is the radius of each point's marker, which no label covers."""
    placed: list[tuple[float, float, float, float]] = [
        (x - clearance, y - clearance, 2 * clearance, 2 * clearance) for x, y in points]
    corners = []
    for (x, y), (w, h) in zip(points, sizes):
        candidates = [(x + clearance, y - h / 2), (x - clearance - w, y - h / 2)]   # beside the point
        for ring in range(rings):
            lift = ring * (h + GAP)
            candidates += [(x + clearance, y - h - GAP - lift), (x + clearance, y + GAP + lift),
                           (x - clearance - w, y - h - GAP - lift), (x - clearance - w, y + GAP + lift)]
        best, best_cost = None, None
        for cx, cy in candidates:
            rect = (cx, cy, w, h)
            cost = sum(_overlap(rect, other) for other in placed)
            if cost == 0.0 and _inside(rect, bounds):
                best = rect
                break
            rect = _clamp(rect, bounds)
            cost = sum(_overlap(rect, other) for other in placed) + 1e-6
            if best_cost is None or cost < best_cost:
                best, best_cost = rect, cost
        placed.append(best)
        corners.append((best[0], best[1]))
    return corners
