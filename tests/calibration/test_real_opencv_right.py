"""Real images: OpenCV's right01..14 (9x6, 25 mm; Apache-2.0 / BSD-3-Clause, see tests/data/README.md).

The issue's case: the covariance alone promised 0.11 px where calibrations from parts of the views disagree far
more (mrcal's own uncertainty on these corners: 0.19 px), and the verdict said GOOD on the optimistic number."""
from __future__ import annotations

import math

import pytest

from core.calibration import calibrate


@pytest.fixture(scope="module")
def right(real_data):
    return calibrate([real_data / "opencv_right"], (9, 6), 0.025)


def test_stated_sigma_follows_the_fold_check(right):
    u = right.uncertainty
    assert len(u["split_px"]) == 5 and u["split_spread_px"] > 0
    bias = u["projection_test"].get("bias_px", 0.0)  # the model bias the projection test estimates, in quadrature
    assert u["fold_ratio"] > 1.5  # the residuals are not white: leaving views out moves the calibration more
    assert u["fold_p_value"] < 1e-3 and u["fold_scale"] == u["fold_ratio"]  # far beyond white noise's scatter
    assert u["stated_px"] == pytest.approx(math.hypot(u["covariance_px"] * u["fold_ratio"], bias))
    assert 0.25 < right.uncertainty_px < 0.5


def test_the_verdict_is_not_good_on_these_views(right):
    assert right.verdict != "good"
    codes = {h["code"] for h in right.health}
    assert "limited_reach" in codes
    assert right.coverage["next_views"]
