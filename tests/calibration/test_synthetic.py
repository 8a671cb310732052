"""Calibration against rendered views with known truth (pinhole k1 = -0.28; a fisheye that fools 11x11 windows)."""
from __future__ import annotations

import numpy as np
import pytest

from calibration_truth import BOARD, FISHEYE_TRUTH, PINHOLE_TRUTH, SQUARE_M
from core.calibration import calibrate
from core.calibration.board import board_object_points
from core.calibration.detect import DetectorSettings, detect_board
from core.calibration.diagnostics import data_pixels, projection_difference
from core.calibration.solve import solve


def _corner_errors(detection, truth):
    """Per-corner error (px); a 180-degree symmetric board may come back in reverse order."""
    forward = np.linalg.norm(detection.corners - truth, axis=1)
    reverse = np.linalg.norm(detection.corners[::-1] - truth, axis=1)
    return forward if forward.mean() < reverse.mean() else reverse


def test_rendered_corners_are_where_the_truth_says(pinhole_views):
    _, views = pinhole_views
    errors = [_corner_errors(detect_board(img, BOARD), truth) for img, truth in zip(views.images[:8],
                                                                                     views.corners_px[:8])]
    errors = np.concatenate(errors)
    assert np.sqrt(np.mean(errors ** 2)) < 0.08
    assert errors.max() < 0.25


def test_pinhole_recovers_truth_where_views_put_data(pinhole_views):
    folder, _ = pinhole_views
    result = calibrate([folder], BOARD, SQUARE_M, model="pinhole")
    diff = projection_difference(result.camera, PINHOLE_TRUTH, data_pixels(result.heat, PINHOLE_TRUTH.image_size))
    assert np.nanmax(diff) < 0.25
    assert result.rmse_px <= 0.2
    assert result.camera.fx == pytest.approx(640.0, abs=1.5)
    assert result.camera.dist[0] == pytest.approx(-0.28, abs=0.01)
    assert result.n_used == 24
    assert result.coverage_percent > 85.0 and result.coverage["radius_reach"] > 0.75
    assert result.verdict in ("good", "fair")
    assert result.cross_validation_px is not None and result.cross_validation_px < 0.1
    assert "k3" in result.fixed  # the truth has k3 = 0: not significant
    assert set(result.std) >= {"fx", "fy", "cx", "cy", "k1"} and 0 < result.std["fx"] < 2.0


def test_fixed_11x11_window_mis_snaps_on_the_fisheye_set(fisheye_views):
    """The failure the adaptive window exists for: the classic window lands on neighbouring corners."""
    _, views = fisheye_views
    classic = DetectorSettings(fixed_half_window=11)
    errors_classic = np.concatenate([_corner_errors(detect_board(img, BOARD, classic), truth)
                                     for img, truth in zip(views.images, views.corners_px)])
    errors_adaptive = np.concatenate([_corner_errors(detect_board(img, BOARD), truth)
                                      for img, truth in zip(views.images, views.corners_px)])
    assert np.count_nonzero(errors_classic > 0.5) >= 10
    assert errors_adaptive.max() < 0.3
    detections = [detect_board(img, BOARD, classic) for img in views.images]
    naive = solve("fisheye", [board_object_points(BOARD, SQUARE_M)] * len(detections),
                  [d.corners for d in detections], FISHEYE_TRUTH.image_size, robust=False)
    assert naive.rmse_px > 0.5


def test_fisheye_recovers_truth(fisheye_views):
    folder, _ = fisheye_views
    result = calibrate([folder], BOARD, SQUARE_M, model="fisheye")
    diff = projection_difference(result.camera, FISHEYE_TRUTH, data_pixels(result.heat, FISHEYE_TRUTH.image_size))
    assert np.nanmax(diff) < 0.4
    assert result.rmse_px <= 0.3
    assert result.model == "fisheye"
    assert result.camera.fx == pytest.approx(270.0, abs=1.0)
    report = {p["name"]: p for p in result.parameters}
    assert "F test p = " in report["k4"]["reason"]  # k4 = -0.0008 in the truth: tested, free or held with its p
    assert report["k1"]["free"] and report["k1"]["std"] > 0 and len(result.camera.dist) == 4


def test_auto_picks_fisheye_for_the_fisheye_lens(fisheye_views):
    folder, _ = fisheye_views
    result = calibrate([folder], BOARD, SQUARE_M, model="auto", cross_validate=False)
    assert result.model == "fisheye"
    assert "fisheye" in result.model_reason


def test_excluding_a_view_resolves_without_detection(pinhole_views):
    folder, _ = pinhole_views
    result = calibrate([folder], BOARD, SQUARE_M, cross_validate=False)
    label = result.views[0].label
    again = result.resolve(excluded={label})
    assert again.views[0].status == "excluded"
    assert again.n_used == result.n_used - 1
    # the same detections (their corners located again with the new solve's lens: rectified.py), not new ones
    assert [d.label for d in again.detections] == [d.label for d in result.detections]
    assert all(a.patches is b.patches for a, b in zip(again.detections, result.detections))
    restored = again.resolve(excluded=set())
    assert restored.n_used == result.n_used
    assert np.allclose(restored.camera.K, result.camera.K)


def test_saved_calibration_re_solves_from_its_stored_corners(pinhole_views, tmp_path):
    from core.calibration.formats import write_calibration_json
    from core.calibration.pipeline import result_from_document
    from core.fileio import read_json

    folder, _ = pinhole_views
    result = calibrate([folder], BOARD, SQUARE_M, cross_validate=False)
    excluded = result.resolve(excluded={result.views[2].label})
    path = write_calibration_json(tmp_path / "calib.json", excluded.to_document())
    reopened = result_from_document(read_json(path, "georig-calibration", 1))
    assert reopened.views[2].status == "excluded"
    assert np.allclose(reopened.camera.K, excluded.camera.K, atol=1e-3)
    assert reopened.n_used == excluded.n_used


def test_projection_uncertainty_predicts_the_error_and_the_folds(pinhole_views):
    folder, _ = pinhole_views
    result = calibrate([folder], BOARD, SQUARE_M)
    diff = projection_difference(result.camera, PINHOLE_TRUTH, data_pixels(result.heat, PINHOLE_TRUTH.image_size))
    # The truth lies within a few sigma of the estimate, and the sigma is not wildly pessimistic.
    assert np.nanmedian(diff) < 3.0 * result.uncertainty_px
    assert result.uncertainty_px < 0.1
    # Leaving out a fifth of the views moves the calibration as the covariance predicts (white-like corner
    # errors): the fold check's ratio is near 1, and the change itself about half the 1-sigma.
    assert 0.5 < result.uncertainty["fold_ratio"] < 2.0
    assert 0.2 * result.uncertainty_px < result.cross_validation_px < result.uncertainty_px
    grid = result.uncertainty_map
    assert grid.shape == result.heat.shape
    assert np.all(np.isnan(grid[result.heat == 0])) and np.all(grid[result.heat > 0] > 0)
