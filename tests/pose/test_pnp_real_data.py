"""PnP on real images: OpenCV's `left01..14.jpg` (Apache-2.0 / BSD-3-Clause, OpenCV samples/data, see
tests/data/README.md) with their published calibration and per-view extrinsics (`left_intrinsics.yml`).

The 9x6 board corners (25 mm squares) are the control points, moved to UTM-sized coordinates so that the
centring matters. With the published intrinsics, our pose must reproduce the published extrinsics; in left02 the
hand-held board is visibly bent along its bottom row (the published calibration's worst view, 1.18 px RMS), and
the blunder test must find exactly that row.
"""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from core.camera import CameraModel
from core.geo.rotations import angle_between_rotations_deg
from core.pose.pnp import solve_image_pose

SQUARE_M = 0.025
COLS, ROWS = 9, 6
OFFSET = np.array([330000.0, 4430000.0, 220.0])


@pytest.fixture(scope="module")
def published(real_data):
    folder = real_data / "opencv_left"
    storage = cv2.FileStorage(str(folder / "left_intrinsics.yml"), cv2.FILE_STORAGE_READ)
    camera = CameraModel("pinhole", (640, 480), storage.getNode("camera_matrix").mat(),
                         storage.getNode("distortion_coefficients").mat().ravel())
    extrinsics = storage.getNode("extrinsic_parameters").mat()
    storage.release()
    names = sorted(p.name for p in folder.glob("left*.jpg"))
    assert len(names) == len(extrinsics) == 13
    board = {f"r{k // COLS}c{k % COLS}": OFFSET + np.array([(k % COLS) * SQUARE_M, (k // COLS) * SQUARE_M, 0.0])
             for k in range(COLS * ROWS)}
    poses = {}
    for k, name in enumerate(names):
        gray = cv2.imread(str(folder / name), cv2.IMREAD_GRAYSCALE)
        found, corners = cv2.findChessboardCorners(gray, (COLS, ROWS))
        assert found, name
        corners = cv2.cornerSubPix(gray, corners, (11, 11), (-1, -1),
                                   (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 30, 0.01)).reshape(-1, 2)
        marks = [(f"r{i // COLS}c{i % COLS}", *corners[i]) for i in range(COLS * ROWS)]
        R_camera_board, _ = cv2.Rodrigues(extrinsics[k, :3])
        C_published = OFFSET - R_camera_board.T @ extrinsics[k, 3:]
        poses[name] = (solve_image_pose(camera, board, marks, image=name), C_published, R_camera_board.T)
    return poses


def test_pose_reproduces_the_published_extrinsics(published):
    for name, (pose, C, R_world_camera) in published.items():
        if name in ("left02.jpg", "left13.jpg"):
            continue
        assert pose.outliers == [], name
        assert np.linalg.norm(pose.position - C) < 2e-4, name         # 0.2 mm at 0.3-0.5 m range
        assert angle_between_rotations_deg(pose.R_world_camera, R_world_camera) < 0.02, name
        assert pose.rmse_px < 0.35, name
        assert 0 < pose.std["E_m"] < 1e-3 and 0 < pose.std["kappa_deg"] < 0.05, name


def test_the_bent_row_of_left02_is_flagged(published):
    pose, _, _ = published["left02.jpg"]
    flagged = {p.id for p in pose.outliers}
    bent_edge = {f"r{r}c0" for r in range(ROWS)}  # the board's first corner column, along its bent edge
    assert all(p.v > 355 for p in pose.points if p.id in bent_edge)  # ... at the bottom of the image
    assert len(flagged) >= 4 and flagged <= bent_edge
    assert min(p.residual_px for p in pose.outliers) > 1.0
    assert pose.rmse_px < 0.3  # the rest of the board fits; the published view has 1.18 px with the row in


def test_at_most_one_corner_of_left13_disagrees(published):
    pose, C, R_world_camera = published["left13.jpg"]
    assert len(pose.outliers) <= 1
    assert np.linalg.norm(pose.position - C) < 1e-3
    assert angle_between_rotations_deg(pose.R_world_camera, R_world_camera) < 0.15
