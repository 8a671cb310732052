"""The stated projection 1-sigma against the true error on RENDERED images (session fixtures `rendered_draws`, `rendered_lens_draws`),
at 10, 20 and 40 views, and the issue's "done when" on rendered images: non-square pixels (fx / fy = 1.0014) and
a significant k3 land within 0.2 px (95th percentile) of the truth with an honest stated 1-sigma.

One calibration's true error over the data area is a single draw dominated by a few modes (its ratio to the
stated 1-sigma scatters from about 0.2 to 2.5), and on rendered images the corner error is mostly a fixed
function of the pose: honesty is judged over independent pose sets, as RMS(true) / RMS(stated)."""
from __future__ import annotations

import numpy as np
import pytest

from calibration_truth import BOARD, FISHEYE_TRUTH, RENDERED_LENSES, SQUARE_M
from core.calibration.detect import detect_board
from core.calibration.diagnostics import data_pixels, projection_difference
from core.calibration.pipeline import solve_views
from core.calibration.uncertainty import FOLD_ALPHA
from core.synthetic.checkerboard import render_views


def _calibrate(detections, lens):
    truth = RENDERED_LENSES[lens]
    result = solve_views(detections, BOARD, SQUARE_M, "pinhole")
    error = projection_difference(result.camera, truth, data_pixels(result.heat, truth.image_size))
    return result, error


@pytest.mark.parametrize("n_views", [10, 20, 40])
def test_stated_sigma_matches_the_true_error_on_rendered_images(rendered_draws, n_views):
    true_sq, stated_sq = [], []
    for detections in rendered_draws:
        result, error = _calibrate(detections[:n_views], "pinhole")
        true_sq.append(np.nanmean(error ** 2))
        stated_sq.append(result.uncertainty_px ** 2)
        u = result.uncertainty
        assert len(u["split_px"]) == (5 if n_views >= 10 else n_views) and u["fold_ratio"] > 0
        bias = u["projection_test"].get("bias_px", 0.0)
        assert u["fold_scale"] == (u["fold_ratio"] if u["fold_p_value"] < FOLD_ALPHA else 1.0) >= 1.0
        assert u["stated_px"] == pytest.approx(np.hypot(u["covariance_px"] * u["fold_scale"], bias))
    ratio = np.sqrt(np.mean(true_sq) / np.mean(stated_sq))
    assert 0.5 < ratio < 2.0


@pytest.mark.slow
@pytest.mark.parametrize("lens", ["non-square", "k3"])
def test_done_when_on_rendered_images(rendered_lens_draws, lens):
    """Every draw within 0.2 px (p95) of the truth, the parameter the lens needs freed, an honest 1-sigma."""
    true_sq, stated_sq = [], []
    for detections in rendered_lens_draws[lens]:
        result, error = _calibrate(detections, lens)
        assert np.nanpercentile(error, 95) < 0.2
        report = {p["name"]: p for p in result.parameters}
        if lens == "non-square":
            assert report["fy"]["free"] and result.camera.fx / result.camera.fy == pytest.approx(640.87 / 640, abs=5e-4)
        else:
            assert report["k3"]["free"] and result.camera.dist[4] == pytest.approx(-0.06, abs=0.03)
        true_sq.append(np.nanmean(error ** 2))
        stated_sq.append(result.uncertainty_px ** 2)
    assert 0.5 < np.sqrt(np.mean(true_sq) / np.mean(stated_sq)) < 2.0


@pytest.mark.slow
def test_fisheye_small_boards_state_an_honest_1_sigma():
    """The fisheye with small boards, whose detector bias (shared by every view) kept its error at about 0.05 px
    whatever the view count, twice the stated figure at 40 views: with the corners located again in the lens's
    tangent planes (rectified.py) the error falls with the views and the stated 1-sigma holds (measured over 20
    pose sets: 0.0165 px true, true / stated 0.81 at 20 views)."""
    true_sq, stated_sq = [], []
    for draw in range(6):
        views = render_views(FISHEYE_TRUTH, BOARD, SQUARE_M, 20, seed=100 + draw, noise_sigma=1.5, blur_sigma=0.7,
                             size_range=(0.2, 0.32), max_tilt_deg=35.0)
        detections = [detect_board(image, BOARD, label=f"v{k:02d}")
                      for k, image in enumerate(views.images)]
        result = solve_views(detections, BOARD, SQUARE_M, "fisheye")
        error = projection_difference(result.camera, FISHEYE_TRUTH, data_pixels(result.heat, FISHEYE_TRUTH.image_size))
        assert np.nanpercentile(error, 95) < 0.1
        true_sq.append(np.nanmean(error ** 2))
        stated_sq.append(result.uncertainty_px ** 2)
    assert np.sqrt(np.mean(true_sq)) < 0.03
    assert 0.5 < np.sqrt(np.mean(true_sq) / np.mean(stated_sq)) < 2.0


def test_the_map_is_the_stated_figure_per_region(rendered_draws):
    """The per-region map is the covariance map scaled to the stated figure: its RMS over the data area is the
    stated 1-sigma, and the sparse edge cells are less certain than the centre."""
    result, _ = _calibrate(rendered_draws[0][:20], "pinhole")
    grid = result.uncertainty_map
    assert np.sqrt(np.nanmean(grid[result.heat > 0] ** 2)) == pytest.approx(result.uncertainty_px, rel=0.02)
    assert np.all(np.isnan(grid[result.heat == 0]))
    assert np.nanmax(grid) > 1.5 * np.nanmin(grid)
