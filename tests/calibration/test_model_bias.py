"""Model bias the corner residuals cannot show, and the selection's robustness to a mis-detected corner.

Corner-noise sets (corner_sets.py: true projections by cv2.projectPoints plus white noise), so that the truth and
the noise-free bias of a model are exact. Lenses:
- LENS_RATIONAL_MILD, rational only (k4 = 0.1, k5 = -0.05): k1, k2 fit its corners to the noise at 0.1 px, and
  its error to the truth is then variance, which the stated 1-sigma covers; the bias is a tenth of it;
- LENS_RATIONAL_STRONG (k4 = 0.3, k5 = -0.1, k6 = 0.05): k1, k2 alone are biased by ~0.5 px RMS, mostly a
  radial scale (the focal length direction, which the board distance absorbs in the corner fit);
- K1K2 (k1 = -0.28, k2 = 0.08, square pixels): the false-alarm control.
And a fit whose radial mapping folds or meets a pole within the corners' reach is no lens (solve.folds_within).
"""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from calibration_truth import BOARD, NON_SQUARE_TRUTH, SQUARE_M
from corner_sets import corner_detections, pose_renderer
from core.calibration.board import board_object_points
from core.calibration.diagnostics import data_pixels, heat_map, projection_difference
from core.calibration.pipeline import solve_views
from core.calibration.refine import Fit, refine
from core.calibration.solve import F_TEST_ALPHA, folds_within, solve
from core.calibration.specification import projection_change, projection_specification_test
from core.calibration.uncertainty import pixel_jacobian
from core.camera.model import CameraModel
from core.synthetic.checkerboard import diverse_poses

_K = np.array([[640.0, 0, 402.3], [0, 640.0, 297.8], [0, 0, 1]])
LENS_RATIONAL_MILD = CameraModel("pinhole", (800, 600), _K, [0, 0, 0, 0, 0, 0.1, -0.05, 0])
LENS_RATIONAL_STRONG = CameraModel("pinhole", (800, 600), _K, [0, 0, 0, 0, 0, 0.3, -0.1, 0.05])
K1K2 = CameraModel("pinhole", (800, 600), _K, [-0.28, 0.08, 0, 0, 0])
RESTRICTED = ["f", "cx", "cy", "k1", "k2"]
RICH = RESTRICTED + ["k3", "k4", "k5", "k6"]
WITH_K3 = RESTRICTED + ["k3"]


def _fits_from_true_poses(truth: CameraModel, n_views: int, seed: int, noise_px: float, rich_names=RICH):
    """The k1, k2 fit and the richer fit (`rich_names`) of noisy corners (poses started at the truth), the k1, k2
    fit of the noise-free corners (its bias alone), and the data-area pixels."""
    renderer = pose_renderer(truth)
    poses = diverse_poses(renderer, n_views, np.random.default_rng(seed), size_range=(0.3, 0.55))
    clean = [renderer.corners_px(R, t) for R, t in poses]
    rng = np.random.default_rng(seed + 1000)
    noisy = [c + rng.normal(0.0, noise_px, c.shape) for c in clean]
    rvecs = [cv2.Rodrigues(R)[0] for R, _ in poses]
    tvecs = [np.asarray(t, dtype=float).reshape(3, 1) for _, t in poses]
    obj = [renderer.object_points] * n_views
    small = refine("pinhole", obj, noisy, _K, np.zeros(12), rvecs, tvecs, RESTRICTED)
    rich = refine("pinhole", obj, noisy, small.K, small.dist, small.rvecs, small.tvecs, rich_names)
    noise_free = refine("pinhole", obj, clean, _K, np.zeros(12), rvecs, tvecs, RESTRICTED)
    pixels = data_pixels(heat_map(np.vstack(clean), truth.image_size), truth.image_size, per_cell=1)
    return small, rich, noise_free, pixels


def _camera(fit) -> CameraModel:
    return CameraModel("pinhole", (800, 600), fit.K, fit.dist[:8])


@pytest.mark.parametrize("seed", [1, 2])
def test_the_projection_test_sees_a_real_bias_and_sizes_it(seed):
    """k1, k2 on the strong rational lens at 0.1 px, against k1..k3 (k1..k6 are often undetermined, even on this
    lens: k2 and k5 of 11 that cancel): the test rejects them, and its bias estimate (from the noisy fits alone)
    matches the true bias (the noise-free fit against the truth) within 20 % (the estimate is a
    difference of noisy squares). The bias is a radial scale: over 90 % of its square lies along the
    focal-length direction of the projection (the direction the board distance trades with)."""
    small, rich, noise_free, pixels = _fits_from_true_poses(LENS_RATIONAL_STRONG, 20, seed, 0.1, WITH_K3)
    test = projection_specification_test(small, rich, (800, 600), pixels)
    true_bias = projection_difference(_camera(noise_free), LENS_RATIONAL_STRONG, pixels)
    true_rms = float(np.sqrt(np.nanmean(true_bias ** 2)))
    assert true_rms > 0.4
    assert test.p_value < 1e-12 and test.material(F_TEST_ALPHA)
    assert np.sqrt(test.excess_px2) == pytest.approx(true_rms, rel=0.2)
    error = projection_change(LENS_RATIONAL_STRONG, _camera(noise_free), pixels).ravel()
    along_f = pixel_jacobian(LENS_RATIONAL_STRONG, ["f"], np.eye(1), pixels).ravel()
    assert (along_f @ error) ** 2 / (along_f @ along_f) / (error @ error) > 0.9


def test_the_projection_test_is_quiet_when_the_model_is_right():
    """k1, k2 on a k1, k2 lens, 8 pose sets at 0.1 px, against k1..k3 and (where the views determine them, the
    rational terms of a lens without them often are not) k1..k6: no rejection at the selection's level, and the
    bias it estimates stays below the model's own 1-sigma (so folding it in changes the stated figure little)."""
    p_values = []
    for seed in range(8):
        for rich_names in (WITH_K3, RICH):
            small, rich, _, pixels = _fits_from_true_poses(K1K2, 20, 20 + seed, 0.1, rich_names)
            test = projection_specification_test(small, rich, (800, 600), pixels)
            if test is None:
                assert rich_names == RICH
                continue
            p_values.append(test.p_value)
            assert not test.material(F_TEST_ALPHA)
            assert test.excess_px2 < test.restricted_px2
    assert len(p_values) >= 8 and min(p_values) > F_TEST_ALPHA


@pytest.mark.parametrize("n_views", [15, 30])
def test_a_rational_lens_fitted_by_k1_k2_is_honest(n_views):
    """The mild rational lens through the pipeline at 0.1 px: k1, k2 are chosen (k3 and the rational terms held,
    the projection test does not reject them); the chosen model's own bias (noise-free corners, same parameter
    set) stays under 0.1 px at the 95th percentile and its RMS over the sets under a quarter of the stated
    1-sigma: the error to the truth (p95 up to 0.67 px here) is variance, and the stated 1-sigma holds over 6
    sets (RMS(true) / RMS(stated) within 0.5-2)."""
    true_sq, stated_sq, bias_sq = [], [], []
    obj = board_object_points(BOARD, SQUARE_M)
    for seed in range(6):
        detections = corner_detections(LENS_RATIONAL_MILD, n_views, 40 + seed, 0.1, 90 + seed)
        result = solve_views(detections, BOARD, SQUARE_M, "pinhole")
        assert "k4, k5, k6 (rational)" in result.fixed
        assert result.uncertainty["projection_test"]["p_value"] > F_TEST_ALPHA  # tested, and not rejected
        pixels = data_pixels(result.heat, (800, 600))
        error = projection_difference(result.camera, LENS_RATIONAL_MILD, pixels)
        clean = corner_detections(LENS_RATIONAL_MILD, n_views, 40 + seed, 0.0, 90 + seed)
        bias_fit = solve("pinhole", [obj] * n_views, [d.corners for d in clean], (800, 600),
                         flags=result.solution.flags, robust=False, initial=(result.camera.K, result.camera.dist))
        bias = projection_difference(CameraModel("pinhole", (800, 600), bias_fit.K, bias_fit.dist), LENS_RATIONAL_MILD,
                                     pixels)
        assert np.nanpercentile(bias, 95) < 0.1
        bias_sq.append(np.nanmean(bias ** 2))
        true_sq.append(np.nanmean(error ** 2))
        stated_sq.append(result.uncertainty_px ** 2)
    assert np.sqrt(np.mean(bias_sq) / np.mean(stated_sq)) < 0.25
    assert 0.5 < np.sqrt(np.mean(true_sq) / np.mean(stated_sq)) < 2.0


def test_one_mis_detected_corner_does_not_free_the_rich_terms():
    """10 views of the non-square lens at 0.03 px (the rendered sets' corner noise), one corner 4.8 px off: chosen
    on all corners, the F test frees terms the truth lacks (k3, thin prism: in 1 of 30 rendered sets it freed k3,
    the rational and the thin-prism terms, stated 1-sigma 0.89 px against a true 0.23 px); chosen without the
    outlier corners they stay held and the result lands within 0.2 px (95th percentile) of the truth."""
    obj = [board_object_points(BOARD, SQUARE_M)] * 10
    for seed in range(2):
        detections = corner_detections(NON_SQUARE_TRUTH, 10, 60 + seed, 0.03, 70 + seed)
        detections[2].corners[0] += (3.5, -3.3)
        img = [d.corners for d in detections]
        polluted = solve("pinhole", obj, img, (800, 600), robust=False, select_robustly=False)
        assert not {"k3", "k4, k5, k6 (rational)", "s1..s4 (thin prism)"} <= set(polluted.fixed)
        cleaned = solve("pinhole", obj, img, (800, 600), robust=False, select_robustly=True)
        assert {"k4, k5, k6 (rational)", "s1..s4 (thin prism)"} <= set(cleaned.fixed)
        assert "aspect ratio (fx = fy)" not in cleaned.fixed
        assert (2, 0) in {(v, c) for v, c, _ in cleaned.dropped_corners}
        result = solve_views(detections, BOARD, SQUARE_M, "pinhole")
        error = projection_difference(result.camera, NON_SQUARE_TRUTH, data_pixels(result.heat, (800, 600)))
        assert np.nanpercentile(error, 95) < 0.2


def _pixel_radius_falls(dist, reach: float) -> bool:
    """Independently of solve.py: along a ray fan out to 1.2 x `reach` (normalised radius), whether
    cv2.projectPoints' pixel radius ever falls or jumps back (a fold or a pole of the distortion)."""
    r = np.linspace(1e-3, 1.2 * reach, 400)
    points = np.column_stack([r, np.zeros_like(r), np.ones_like(r)])
    pixels, _ = cv2.projectPoints(points, np.zeros(3), np.zeros(3), _K, np.asarray(dist, dtype=float))
    radius = pixels.reshape(-1, 2)[:, 0] - _K[0, 2]
    return bool(np.any(np.diff(radius) <= 0))


@pytest.mark.parametrize("dist, folds", [
    ([-0.544, -0.625, 0, 0, -0.48, -0.246, -0.874, -0.664], True),  # a converged rational fit of a rendered set
    (LENS_RATIONAL_STRONG.dist, False), (K1K2.dist, False), ([-0.45, 0.0, 0, 0, 0.0], True)])
def test_a_fit_that_folds_within_the_corners_reach_is_no_lens(dist, folds):
    fit = Fit("pinhole", _K, np.asarray(dist, dtype=float), [], [], [], 0.0, 0, np.zeros((0, 0)),
              np.zeros((0, 6, 6)), np.zeros((0, 0, 6)))
    assert folds_within(fit, 0.814) == folds == _pixel_radius_falls(dist, 0.814)
