"""Coverage, health rules, the mrcal-style projection difference, diversity selection, and video input."""
from __future__ import annotations

import numpy as np
import pytest

from calibration_truth import BOARD, PINHOLE_TRUTH, SQUARE_M
from core.calibration import calibrate, coverage, diagnostics as diag
from core.calibration.select import select_diverse, view_features, zone_of
from core.camera.model import CameraModel
from core.synthetic.checkerboard import render_calibration_video


def test_coverage_weighs_each_zone_against_a_well_covered_one():
    size = (900, 600)
    assert coverage.coverage_percent(np.array([[450.0, 300.0]]), size) == pytest.approx(100 / 9)
    corners = np.array([[10.0, 10.0], [890.0, 590.0], [450.0, 300.0], [460.0, 310.0]])
    assert coverage.coverage_percent(corners, size) == pytest.approx(300 / 9)
    # The issue's case: every zone holds corners, but the top-left one 4 where the others hold 160: not covered.
    rng = np.random.default_rng(0)
    zones = [(c, r) for r in range(3) for c in range(3)]
    points = np.vstack([rng.uniform([c * 300, r * 200], [c * 300 + 299, r * 200 + 199], (4 if (c, r) == (0, 0)
                                                                                         else 160, 2))
                        for c, r in zones])
    fill = coverage.cell_fill(diag.coverage_grid(points, size, 3, 3))
    assert fill[0, 0] == pytest.approx(4 / 160) and np.all(fill.ravel()[1:] == 1.0)
    assert coverage.coverage_percent(points, size) == pytest.approx(100 * (8 + 4 / 160) / 9)
    hints = coverage.next_views(fill, coverage.radius_reach(points, size), {"x": 1.0, "y": 1.0, "size": 0.3,
                                                                            "skew": 1.0})
    assert hints[0].startswith("hold the board in the top-left") and any("distance" in h for h in hints)
    assert coverage.radius_reach(np.array([[450.0, 300.0], [0.0, 0.0]]), size) == pytest.approx(1.0, abs=0.02)
    assert coverage.radius_reach(np.array([[450.0, 300.0], [450.0, 400.0]]), size) == pytest.approx(
        100 / np.hypot(450, 300), abs=0.01)
    heat = diag.heat_map(corners, size, cols=9, rows=6)
    assert heat.shape == (6, 9) and heat.sum() == 4 and heat[0, 0] == 1 and heat[5, 8] == 1 and heat[3, 4] == 2


def _health(**overrides):
    args = dict(model="pinhole", dist=np.array([-0.2, 0.05, 0, 0, 0]), rmse_px=0.2, coverage=100.0, n_views=20,
                rolls_deg=[0.0, 5.0, 88.0], tilts_deg=[5.0, 35.0], std={"fx": 0.5}, fixed=[],
                cross_validation_px=0.1, image_size=(640, 480))
    args.update(overrides)
    return {issue["code"]: issue["severity"] for issue in diag.health_checks(**args)}


def test_paper_health_rules_and_verdict():
    assert _health() == {}
    assert _health(dist=np.array([-1.3, 0, 0, 0, 0]))["extreme_distortion"] == "error"
    assert _health(coverage=44.0)["low_coverage"] == "error"
    assert _health(coverage=55.0, rmse_px=0.1)["overfitting"] == "warning"
    assert "no_rotated_views" in _health(rolls_deg=[0.0, 3.0, 178.0])
    assert "no_oblique_views" in _health(tilts_deg=[3.0, 12.0])
    assert "cross_validation" in _health(cross_validation_px=2.5)
    assert "few_views" in _health(n_views=6)
    assert "limited_reach" in _health(radius_reach=0.6) and "limited_reach" not in _health(radius_reach=0.8)
    assert "partial_coverage" in _health(coverage=70.0)
    assert "correlated_errors" in _health(uncertainty_px=0.2, covariance_px=0.05)
    assert "uncertain_projection" in _health(uncertainty_px=0.4)
    assert diag.verdict([]) == "good"
    assert diag.verdict([{"severity": "warning"}]) == "fair"
    assert diag.verdict([{"severity": "warning"}, {"severity": "error"}]) == "poor"


def test_projection_difference_ignores_a_small_rotation_but_not_a_focal_change():
    a = PINHOLE_TRUTH
    pixels = diag.full_image_pixels(a.image_size, step=40)
    base = CameraModel("pinhole", a.image_size, a.K, np.zeros(5))
    assert np.nanmax(diag.projection_difference(a, a, pixels)) < 1e-6
    # A principal point shift of 1 px is mostly a rotation of the camera: the fit absorbs most of it (what is left
    # is the perspective change towards the edges of this 64-degree field).
    K = a.K.copy()
    K[0, 2] += 1.0
    shifted = CameraModel("pinhole", a.image_size, K, np.zeros(5))
    assert np.nanmedian(diag.projection_difference(base, shifted, pixels)) < 0.2
    assert np.nanmax(diag.projection_difference(base, shifted, pixels, fit_rotation=False)) == pytest.approx(1.0)
    K = a.K.copy()
    K[0, 0] *= 1.01
    K[1, 1] *= 1.01
    longer = CameraModel("pinhole", a.image_size, K, np.zeros(5))
    assert np.nanmax(diag.projection_difference(base, longer, pixels)) > 3.0


def test_diverse_selection_spreads_over_zones_and_keeps_the_rotated_view():
    size = (640, 480)
    rng = np.random.default_rng(0)
    grid = np.stack(np.meshgrid(np.arange(9) * 12.0, np.arange(6) * 12.0), axis=-1).reshape(-1, 2)
    views = []
    for _ in range(60):  # a crowd of near-identical views in the centre
        views.append(grid + np.array([270.0, 200.0]) + rng.normal(0, 2, 2))
    for x, y in [(20, 20), (520, 20), (20, 390), (520, 390)]:
        views.append(grid + np.array([x, y]))
    rotated = grid[:, ::-1] * np.array([-1, 1]) + np.array([350.0, 150.0])
    views.append(rotated)
    features = np.array([view_features(v, BOARD, size) for v in views])
    zones = np.array([zone_of(v.mean(axis=0), size) for v in views])
    chosen = select_diverse(features, 8, zones=zones)
    assert len(chosen) == 8
    assert {60, 61, 62, 63, 64} <= set(chosen.tolist())
    assert np.count_nonzero(chosen < 60) == 3


@pytest.mark.slow
def test_video_source_calibrates_from_sampled_frames(tmp_path):
    camera = CameraModel("pinhole", (640, 480), np.array([[520.0, 0, 322.0], [0, 521.0, 241.0], [0, 0, 1]]),
                         [-0.28, 0.08, 0.0, 0.0, 0.0])
    truth = render_calibration_video(tmp_path / "board.mp4", camera, BOARD, SQUARE_M, duration_s=8.0, fps=10.0,
                                     seed=3)
    assert truth.fully_visible.mean() > 0.6
    result = calibrate([truth.path], BOARD, SQUARE_M, sample_fps=5.0)
    frame_indices = [d.frame_index for d in result.detections]
    assert len(frame_indices) == 40 and frame_indices == sorted(frame_indices)
    used = [d for d, v in zip(result.detections, result.views) if v.status == "used"]
    assert len(used) >= 15 and all(d.label.startswith("board.mp4#") for d in used)
    errors = [np.linalg.norm(d.corners - truth.corners_px[d.frame_index], axis=1).mean() for d in used]
    assert np.median(errors) < 0.2  # frames are matched to the right truth by PTS
    # the board is followed through the clip (a search where the track starts or is lost: at 10 fps this board
    # moves about a square per frame, and half the views need one), and every tracked view is on the true corners
    tracked = [e for d, e in zip(used, errors) if d.tracked]
    assert len(tracked) >= 0.4 * len(used) and max(tracked) < 0.3
    diff = diag.projection_difference(result.camera, camera, diag.data_pixels(result.heat, camera.image_size))
    assert np.nanmax(diff) < 0.3 and result.rmse_px < 0.2
    # fx / fy = 1.0019 in this lens: the F test frees it; the stated 1-sigma is not optimistic. (It is pessimistic
    # on rendered boards: their corner errors move the solution less than white noise of the same size would;
    # test_selection_uncertainty.py checks the 0.5x-2x agreement with white corner noise over repeated draws.)
    assert "aspect ratio (fx = fy)" not in result.fixed and np.nanpercentile(diff, 95) < 0.2
    assert result.camera.fx / result.camera.fy == pytest.approx(520.0 / 521.0, abs=5e-4)
    assert 0.1 < np.sqrt(np.nanmean(diff ** 2)) / result.uncertainty_px < 2.0 and result.uncertainty_px < 0.15
    # this lens's detector bias is small against the noise: the video's views are not located again (relocation.py)
    check = result.relocation["video_check"]
    assert not check["relocated"] and abs(check["video_bias_px"]) < check["limit_px"]
    assert result.relocation["views"] == 0 and not any(d.relocated for d in result.detections)


def test_long_videos_are_sampled_more_sparsely():
    from core.calibration.sources import video_candidates

    times = np.arange(18000) / 30.0  # 10 minutes at 30 fps
    keep = video_candidates(times, 5.0, max_candidates=300)
    assert 290 <= len(keep) <= 300 and keep[0] == 0 and keep[-1] > 17000
    short = np.arange(600) / 30.0
    assert len(video_candidates(short, 5.0)) == 100
    assert video_candidates(times, None) is None  # "every frame" is the user's explicit choice: no cap


def test_by_default_every_frame_of_a_30_fps_clip_is_a_candidate():
    """The naive loop's accuracy comes from every frame's board: at 10 candidates a second Georig landed further
    from the truth than it on 24 of 43 rendered clips (`bench/calibrate_video.py --versus-naive-seeds 43
    --sample-fps 10`). So a 30 fps clip gives every frame (a 29.97 fps one all but one in ~33 s), a 60 fps clip
    every other one."""
    from core.calibration.defaults import DEFAULT_VIDEO_SAMPLE_FPS
    from core.calibration.sources import video_candidates

    assert len(video_candidates(np.arange(600) / 30.0, DEFAULT_VIDEO_SAMPLE_FPS)) == 600
    assert len(video_candidates(np.arange(600) * 1001 / 30000.0, DEFAULT_VIDEO_SAMPLE_FPS)) >= 599
    assert len(video_candidates(np.arange(1200) / 60.0, DEFAULT_VIDEO_SAMPLE_FPS)) == 600
