"""Real images: OpenCV's right01..14 (9x6, 25 mm; Apache-2.0 / BSD-3-Clause, see tests/data/README.md).

The issue's case: the covariance alone promised 0.11 px where calibrations from parts of the views disagree far
more (mrcal's own uncertainty on these corners: 0.19 px), and the verdict said GOOD on the optimistic number."""
from __future__ import annotations

import numpy as np
import pytest

from core.calibration import calibrate


@pytest.fixture(scope="module")
def right(real_data):
    return calibrate([real_data / "opencv_right"], (9, 6), 0.025)


def test_stated_sigma_follows_the_repeated_splits(right):
    u = right.uncertainty
    assert len(u["split_px"]) == 6 and u["split_spread_px"] > 0
    assert u["stated_px"] == pytest.approx(max(u["covariance_px"], np.mean(u["split_px"])))
    assert u["stated_px"] > 1.3 * u["covariance_px"]  # the residuals are not white: the halves say more
    assert 0.15 < right.uncertainty_px < 0.4


def test_the_verdict_is_not_good_on_these_views(right):
    assert right.verdict != "good"
    codes = {h["code"] for h in right.health}
    assert "limited_reach" in codes
    assert right.coverage["next_views"]
