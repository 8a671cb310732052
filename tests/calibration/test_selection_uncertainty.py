"""Parameter selection by F tests and a stated projection 1-sigma that holds, on corner sets with known truth.

The corners are the true projections of a board in diverse poses (the renderer's pose generator) plus Gaussian
noise of a known sigma: fast, and the truth is exact. Rendered images and the board video are covered by
test_synthetic.py and bench/calibrate_video.py."""
from __future__ import annotations

import numpy as np
import pytest

from calibration_truth import BOARD, NON_SQUARE_TRUTH, PINHOLE_TRUTH, SQUARE_M, WITH_K3_TRUTH
from corner_sets import corner_detections as _detections, pose_renderer
from core.calibration.detect import Detection
from core.calibration.diagnostics import data_pixels, projection_difference
from core.calibration.pipeline import solve_views
from core.calibration.uncertainty import FOLD_ALPHA
from core.camera.model import CameraModel
from core.synthetic.checkerboard import diverse_poses

NON_SQUARE, WITH_K3 = NON_SQUARE_TRUTH, WITH_K3_TRUTH


def _error_to_truth(result, truth):
    return projection_difference(result.camera, truth, data_pixels(result.heat, truth.image_size))


@pytest.fixture(scope="module")
def non_square():
    return solve_views(_detections(NON_SQUARE, 40, 3, 0.05, 4), BOARD, SQUARE_M, "pinhole")


@pytest.fixture(scope="module")
def with_k3():
    return solve_views(_detections(WITH_K3, 40, 5, 0.05, 6), BOARD, SQUARE_M, "pinhole")


def test_non_square_pixels_are_freed_and_land_within_0_2_px(non_square):
    assert "aspect ratio (fx = fy)" not in non_square.fixed
    assert non_square.camera.fx / non_square.camera.fy == pytest.approx(640.87 / 640.0, abs=3e-4)
    assert np.nanpercentile(_error_to_truth(non_square, NON_SQUARE), 95) < 0.2
    fy = next(p for p in non_square.parameters if p["name"] == "fy")
    assert fy["free"] and "F test p = " in fy["reason"] and fy["std"] > 0


def test_significant_k3_is_freed_and_lands_within_0_2_px(with_k3):
    assert "k3" not in with_k3.fixed
    assert with_k3.camera.dist[4] == pytest.approx(-0.06, abs=0.02)
    assert np.nanpercentile(_error_to_truth(with_k3, WITH_K3), 95) < 0.2


def test_terms_the_truth_lacks_are_held_with_their_reason():
    result = solve_views(_detections(PINHOLE_TRUTH, 30, 7, 0.05, 8), BOARD, SQUARE_M, "pinhole",
                         cross_validate=False)
    assert {"k3", "k4, k5, k6 (rational)", "s1..s4 (thin prism)"} <= set(result.fixed)
    report = {p["name"]: p for p in result.parameters}
    assert not report["k3"]["free"] and "no more than chance" in report["k3"]["reason"]
    assert report["k3"]["value"] == 0.0 and report["k3"]["std"] == 0.0
    assert report["k4"]["reason"] == "held: needs k3 free first"
    assert report["k1"]["free"] and report["k1"]["std"] > 0
    document = result.to_document()
    assert [p["name"] for p in document["parameters"]][:5] == ["fx", "fy", "cx", "cy", "k1"]


def test_noise_free_corners_give_the_truth_and_a_zero_uncertainty():
    """Exact corners (a synthetic export, a careless test) leave no residual: the solve lands on the truth and
    states a zero 1-sigma rather than dividing by it."""
    result = solve_views(_detections(PINHOLE_TRUTH, 12, 9, 0.0, 0), BOARD, SQUARE_M, "pinhole")
    assert np.nanmax(_error_to_truth(result, PINHOLE_TRUTH)) < 1e-4
    assert result.uncertainty_px < 1e-4
    assert np.nanmax(result.uncertainty_map) < 1e-4


@pytest.mark.parametrize("n_views", [10, 20, 40])
def test_stated_sigma_matches_the_true_error(n_views):
    """Over repeated noise draws on the same poses, the RMS of the true error over the data area (one calibration's
    error is a single draw, dominated by a few modes, so it is compared over draws) lies within 0.5x-2x of the
    RMS of the stated 1-sigma."""
    true_sq, stated_sq = [], []
    for draw in range(6):
        result = solve_views(_detections(PINHOLE_TRUTH, n_views, 1, 0.1, 100 + draw), BOARD, SQUARE_M, "pinhole")
        error = _error_to_truth(result, PINHOLE_TRUTH)
        true_sq.append(np.nanmean(error ** 2))
        stated_sq.append(result.uncertainty_px ** 2)
        assert len(result.uncertainty["split_px"]) == 5 and result.uncertainty["split_spread_px"] >= 0
    ratio = np.sqrt(np.mean(true_sq) / np.mean(stated_sq))
    assert 0.5 < ratio < 2.0


def test_the_map_is_per_region_and_scaled_to_the_stated_figure(non_square):
    grid = non_square.uncertainty_map
    assert grid.shape == non_square.heat.shape
    assert np.all(np.isnan(grid[non_square.heat == 0])) and np.all(grid[non_square.heat > 0] > 0)
    # Sparse cells near the edges are less certain than the centre.
    assert np.nanmax(grid) > 1.5 * np.nanmin(grid)
    stated = non_square.uncertainty["stated_px"]
    assert stated >= non_square.uncertainty["covariance_px"]


@pytest.mark.parametrize("distance", [0.5, 100.0])
def test_sigma_at_a_distance_matches_repeated_calibrations(distance):
    """mrcal's definition (the point fixed in the boards' frames, the camera placed by the mean of the views'
    poses): the linear propagation against the spread of 30 calibrations from fresh corner noise."""
    import cv2

    from core.calibration.refine import refine
    from core.calibration.uncertainty import projection_sigma_at_distance

    truth, n_views, noise = PINHOLE_TRUTH, 15, 0.1
    renderer = pose_renderer(truth)
    poses = diverse_poses(renderer, n_views, np.random.default_rng(9), size_range=(0.3, 0.55))
    clean = [renderer.corners_px(R, t) for R, t in poses]
    rvecs = [cv2.Rodrigues(R)[0] for R, _ in poses]
    tvecs = [np.asarray(t, dtype=float).reshape(3, 1) for _, t in poses]
    names = ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"]
    obj = [renderer.object_points] * n_views
    pixels = np.array([[400.0, 300.0], [100.0, 80.0], [700.0, 500.0], [650.0, 120.0], [200.0, 450.0]])
    K_true, camera = truth.K, truth
    from core.calibration.rays import unit_rays

    X = unit_rays(camera, pixels)[0] * distance
    boards = [(X - t.reshape(1, 3)) @ cv2.Rodrigues(r)[0] for r, t in zip(rvecs, tvecs)]
    rng = np.random.default_rng(10)
    errors, predicted = [], None
    for _ in range(30):
        noisy = [c + rng.normal(0, noise, c.shape) for c in clean]
        fit = refine("pinhole", obj, noisy, K_true, truth.dist, rvecs, tvecs, names)
        mapped = np.mean([b @ cv2.Rodrigues(r)[0].T + t.reshape(1, 3)
                          for b, r, t in zip(boards, fit.rvecs, fit.tvecs)], axis=0)
        moved = CameraModel("pinhole", truth.image_size, fit.K, fit.dist[:5]).project(mapped)
        errors.append(np.sum((moved - pixels) ** 2, axis=1))
        if predicted is None:
            predicted = projection_sigma_at_distance(fit, camera, pixels, distance)
    observed = np.sqrt(np.mean(errors, axis=0))
    assert np.all(observed / predicted > 0.7) and np.all(observed / predicted < 1.4)
    assert np.sqrt(np.mean(observed ** 2)) / np.sqrt(np.mean(predicted ** 2)) == pytest.approx(1.0, abs=0.2)


def test_a_calibration_file_without_the_new_blocks_still_loads_and_re_solves(non_square, tmp_path):
    """Files written before the per-parameter report, the uncertainty and coverage blocks (same version 1)."""
    from core.calibration.formats import write_calibration_json
    from core.calibration.pipeline import result_from_document
    from core.fileio import read_json

    document = non_square.to_document()
    for key in ("parameters", "projection_uncertainty", "coverage"):
        document.pop(key)
    document["dist"] = document["dist"][:5]
    path = write_calibration_json(tmp_path / "old.json", document)
    camera = CameraModel.load(path)
    assert np.allclose(camera.K, non_square.camera.K)
    again = result_from_document(read_json(path, "georig-calibration", 1))
    assert np.allclose(again.camera.K, non_square.camera.K, atol=1e-3) and again.parameters
    # and the new file reads back through the schema, with its 12-coefficient-capable distortion list
    new_path = write_calibration_json(tmp_path / "new.json", again.to_document())
    assert read_json(new_path, "georig-calibration", 1)["parameters"][1]["name"] == "fy"


def _bent_board_detections(n_views: int, seed: int, sag_m: float = 0.0003, noise_px: float = 0.05):
    """Corners of a board that flexes differently in every view (a centre sag ~ N(0, sag_m), paraboloid), seen
    by PINHOLE_TRUTH, plus white noise; the solver assumes a flat board, so each view's errors are shared by its
    corners: correlated errors the residuals' covariance does not know about."""
    renderer = pose_renderer(PINHOLE_TRUTH)
    poses = diverse_poses(renderer, n_views, np.random.default_rng(seed), size_range=(0.3, 0.55))
    rng = np.random.default_rng(seed + 1)
    flat = renderer.object_points
    r2 = np.sum((flat[:, :2] - flat[:, :2].mean(axis=0)) ** 2, axis=1)
    detections = []
    for k, (R, t) in enumerate(poses):
        bent = flat.copy()
        bent[:, 2] = rng.normal(0.0, sag_m) * (1.0 - r2 / r2.max())
        corners = PINHOLE_TRUTH.project(bent @ R.T + t) + rng.normal(0.0, noise_px, (len(flat), 2))
        detections.append(Detection(label=f"v{k:02d}", source="synthetic", frame_index=None, t_video_s=None,
                                    image_size=PINHOLE_TRUTH.image_size, reason="", edge_width_px=2.0,
                                    corners=corners))
    return detections


def test_correlated_errors_are_caught_by_the_fold_check():
    """A bent board: the covariance alone is optimistic (3.9x here); the fold check sees the views disagree and
    the stated 1-sigma holds over draws (true / stated 1.34 here)."""
    true_sq, stated_sq, covariance_sq, ratios, p_values = [], [], [], [], []
    for draw in range(8):
        result = solve_views(_bent_board_detections(20, 200 + draw), BOARD, SQUARE_M, "pinhole")
        true_sq.append(np.nanmean(_error_to_truth(result, PINHOLE_TRUTH) ** 2))
        stated_sq.append(result.uncertainty_px ** 2)
        covariance_sq.append(result.uncertainty["covariance_px"] ** 2)
        ratios.append(result.uncertainty["fold_ratio"])
        p_values.append(result.uncertainty["fold_p_value"])
    assert np.mean(ratios) > 1.8  # single draws scatter (0.95 to 5.2 here)
    assert np.mean(np.array(p_values) < FOLD_ALPHA) >= 0.5  # and most are significant
    assert np.sqrt(np.mean(true_sq) / np.mean(covariance_sq)) > 1.5
    assert 0.5 < np.sqrt(np.mean(true_sq) / np.mean(stated_sq)) < 2.0


def test_the_fold_check_rarely_inflates_white_noise():
    """Under white corner noise the fold ratio scatters about 1 (five folds: 0.5 to 2.1 here); its p-value is
    about uniform, so the stated figure is scaled up in about FOLD_ALPHA of calibrations, not in every one whose
    ratio happens to exceed 1 (max(1, ratio) inflated the figure by 10-15 % on average for nothing)."""
    p_values, ratios = [], []
    for draw in range(30):
        result = solve_views(_detections(PINHOLE_TRUTH, 12, 60 + draw, 0.1, 700 + draw), BOARD, SQUARE_M,
                             "pinhole")
        p_values.append(result.uncertainty["fold_p_value"])
        ratios.append(result.uncertainty["fold_ratio"])
    p_values, ratios = np.array(p_values), np.array(ratios)
    assert np.mean(ratios > 1.0) > 0.25  # max(1, ratio) would have scaled all of these
    assert np.mean(p_values < FOLD_ALPHA) <= 0.15
    assert 0.25 < np.mean(p_values < 0.5) < 0.75  # about uniform


def test_a_long_recording_is_solved_on_all_its_views_and_lands_nearer():
    """A minute of board video gives ~600 views: the final solve takes them all (a cap of 200 diverse views left a
    60 s bench clip 0.087 px from the truth at the 95th percentile, where the naive loop's 1702 views land
    0.044 px), lands nearer the truth and states a smaller 1-sigma that still holds."""
    detections = _detections(PINHOLE_TRUTH, 600, 11, 0.1, 12)
    every = solve_views(detections, BOARD, SQUARE_M, "pinhole")
    capped = solve_views(detections, BOARD, SQUARE_M, "pinhole", max_views=200)
    assert every.n_used == 600 and capped.n_used == 200
    true_rms = {name: float(np.sqrt(np.nanmean(_error_to_truth(result, PINHOLE_TRUTH) ** 2)))
                for name, result in (("every", every), ("capped", capped))}
    assert true_rms["every"] < true_rms["capped"] / 1.3
    assert every.uncertainty_px < capped.uncertainty_px / 1.3
    assert 0.5 < true_rms["every"] / every.uncertainty_px < 2.0
