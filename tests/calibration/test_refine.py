"""refine.py's Levenberg-Marquardt against an independent dense computation: noise-free views with unequal
numbers of corners are fitted back to the camera that made them, and the poses-eliminated normal matrix equals
the Schur complement of a dense finite-difference Jacobian."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from calibration_truth import BOARD, SQUARE_M
from core.calibration.board import board_object_points
from core.calibration.refine import refine

K_TRUE = np.array([[820.0, 0, 401.5], [0, 818.0, 298.0], [0, 0, 1]])
DIST_TRUE = {"pinhole": np.array([-0.25, 0.07, 0.0008, -0.0005, -0.01]), "fisheye": np.array([0.05, -0.02, 0.004, -0.001])}
NAMES = {"pinhole": ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"],
         "fisheye": ["fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"]}


def _project(model, obj, rvec, tvec, K, dist):
    o = obj.reshape(-1, 1, 3)
    proj = (cv2.fisheye.projectPoints(o, rvec, tvec, K, dist)[0] if model == "fisheye"
            else cv2.projectPoints(o, rvec, tvec, K, dist)[0])
    return proj.reshape(-1, 2)


def _views(model, n_views=8, seed=4):
    rng = np.random.default_rng(seed)
    board = board_object_points(BOARD, SQUARE_M) - [0.12, 0.075, 0.0]
    obj, img, rvecs, tvecs = [], [], [], []
    for _ in range(n_views):
        rvec = np.array([np.pi, 0, 0]) + rng.normal(0, 0.35, 3)
        tvec = np.array([rng.uniform(-0.08, 0.08), rng.uniform(-0.06, 0.06), rng.uniform(0.45, 0.8)])
        keep = rng.random(len(board)) > 0.25  # views with different numbers of corners
        obj.append(board[keep])
        img.append(_project(model, board[keep], rvec, tvec, K_TRUE, DIST_TRUE[model]))
        rvecs.append(rvec.reshape(3, 1))
        tvecs.append(tvec.reshape(3, 1))
    return obj, img, rvecs, tvecs


@pytest.mark.parametrize("model", ["pinhole", "fisheye"])
def test_refine_returns_to_the_camera_that_made_the_views(model):
    obj, img, rvecs, tvecs = _views(model)
    assert len({len(o) for o in obj}) > 1
    K0 = K_TRUE * [[1.01, 1, 1.002], [1, 0.99, 0.997], [1, 1, 1]]
    start_r = [r + 0.01 for r in rvecs]
    fit = refine(model, obj, img, K0, DIST_TRUE[model] * 0.8, start_r, tvecs, NAMES[model])
    assert np.sqrt(fit.ssr / fit.n_obs) < 1e-6  # px
    np.testing.assert_allclose(fit.K, K_TRUE, atol=1e-5)
    np.testing.assert_allclose(fit.dist[:len(DIST_TRUE[model])], DIST_TRUE[model], atol=1e-7)
    np.testing.assert_allclose(np.hstack(fit.rvecs), np.hstack(rvecs), atol=1e-8)


@pytest.mark.parametrize("model", ["pinhole", "fisheye"])
def test_normal_blocks_match_a_dense_finite_difference_schur_complement(model):
    obj, img, rvecs, tvecs = _views(model, n_views=5)
    names = NAMES[model]
    fit = refine(model, obj, img, K_TRUE, DIST_TRUE[model], rvecs, tvecs, names, iterations=0)
    intrinsics = np.r_[K_TRUE[0, 0], K_TRUE[1, 1], K_TRUE[0, 2], K_TRUE[1, 2], DIST_TRUE[model]][:len(names)]
    poses = np.concatenate([np.r_[r.ravel(), t.ravel()] for r, t in zip(rvecs, tvecs)])

    def residuals(x):
        a, b = x[:len(names)], x[len(names):].reshape(-1, 6)
        K = np.array([[a[0], 0, a[2]], [0, a[1], a[3]], [0, 0, 1]])
        return np.concatenate([_project(model, o, p[:3], p[3:], K, a[4:]).ravel() for o, p in zip(obj, b)])

    x0 = np.r_[intrinsics, poses]
    J = np.empty((len(residuals(x0)), len(x0)))
    for k in range(len(x0)):
        step = 1e-6 * max(1.0, abs(x0[k]))
        J[:, k] = (residuals(x0 + step * np.eye(len(x0))[k]) - residuals(x0 - step * np.eye(len(x0))[k])) / (2 * step)
    H = J.T @ J
    n = len(names)
    dense_schur = H[:n, :n] - H[:n, n:] @ np.linalg.solve(H[n:, n:], H[n:, :n])
    np.testing.assert_allclose(fit.S, dense_schur, rtol=2e-4, atol=1e-6 * np.abs(dense_schur).max())
