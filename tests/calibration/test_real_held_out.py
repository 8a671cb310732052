"""Real images (OpenCV's left01..14 and right01..14, tests/data): the stated projection 1-sigma of the whole set
against held-out data, without any truth: two disjoint halves of the views, each calibrated alone, differ by
about 2 x the whole set's 1-sigma (each half: sqrt(2) x it, their difference another sqrt(2)). Halves of 7 views
hold somewhat less than half the information, so RMS(difference) / 2 is, if anything, an upper estimate.
Measured: left 0.122 px stated (covariance 0.122, fold ratio 0.69) against 0.125 from the halves; right 0.373
px stated (covariance 0.136: its residuals are not white) against 0.367. The previous rule (max of covariance
and mean of half splits) stated 0.176 and 0.224 px."""
from __future__ import annotations

import numpy as np
import pytest

from core.calibration import calibrate
from core.calibration.diagnostics import data_pixels, projection_difference
from core.calibration.pipeline import solve_views


@pytest.mark.parametrize("folder", ["opencv_left", "opencv_right"])
def test_stated_sigma_matches_the_disagreement_of_disjoint_halves(real_data, folder):
    full = calibrate([real_data / folder], (9, 6), 0.025)
    labels = [d.label for d in full.detections if d.found]
    rng = np.random.default_rng(0)
    squares = []
    for _ in range(4):
        order = list(rng.permutation(labels))
        first, second = set(order[: len(order) // 2]), set(order[len(order) // 2:])
        a = solve_views(full.detections, (9, 6), 0.025, "pinhole", excluded=second, cross_validate=False)
        b = solve_views(full.detections, (9, 6), 0.025, "pinhole", excluded=first, cross_validate=False)
        both = (a.heat > 0) & (b.heat > 0)
        squares.append(np.nanmean(projection_difference(a.camera, b.camera, data_pixels(both, full.image_size)) ** 2))
    from_halves = np.sqrt(np.mean(squares)) / 2.0
    assert 0.67 < from_halves / full.uncertainty_px < 1.5
