"""Real images: OpenCV's left01..14 (9x6, 25 mm; Apache-2.0 / BSD-3-Clause, see tests/data/README.md)."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from core.calibration import calibrate
from core.calibration.board import board_object_points
from core.calibration.diagnostics import data_pixels, projection_difference
from core.calibration.formats import read_opencv_yaml

SIZE = (640, 480)


@pytest.fixture(scope="module")
def left(real_data):
    return calibrate([real_data / "opencv_left"], (9, 6), 0.025)


def _careful_reference(folder):
    """OpenCV's own recipe (11x11 windows, fixed aspect ratio, k3 free), minus left02, the one view it mis-refines
    (the published per-view error of left02 is 1.18 px against about 0.2 px for the others)."""
    obj, img = [], []
    for path in sorted(folder.glob("left*.jpg")):
        if path.name == "left02.jpg":
            continue
        gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        ok, corners = cv2.findChessboardCorners(gray, (9, 6))
        assert ok
        criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.001)
        img.append(cv2.cornerSubPix(gray, corners, (11, 11), (-1, -1), criteria))
        obj.append(board_object_points((9, 6), 0.025).astype(np.float32))
    _, K, dist, _, _ = cv2.calibrateCamera(obj, img, SIZE, np.eye(3), None, flags=cv2.CALIB_FIX_ASPECT_RATIO)
    from core.camera.model import CameraModel

    return CameraModel("pinhole", SIZE, K, dist.ravel())


def test_rmse_beats_the_published_calibration(left):
    assert left.n_used == 13
    assert left.rmse_px <= 0.25  # published: 0.39 px
    assert left.verdict in ("good", "fair")


def test_matches_careful_reference_where_the_views_put_data(left, real_data):
    reference = _careful_reference(real_data / "opencv_left")
    diff = projection_difference(left.camera, reference, data_pixels(left.heat, SIZE))
    assert np.nanmedian(diff) < 0.5
    assert np.nanpercentile(diff, 95) < 0.5


def test_within_a_pixel_of_the_published_calibration(left, real_data):
    published = read_opencv_yaml(real_data / "opencv_left" / "left_intrinsics.yml", SIZE)
    diff = projection_difference(left.camera, published, data_pixels(left.heat, SIZE))
    assert np.nanmedian(diff) < 1.0
    assert left.camera.fx == pytest.approx(535.9, abs=4.0)


def test_left02_is_no_longer_an_outlier(left):
    view = next(v for v in left.views if v.label == "left02.jpg")
    assert view.status == "used"
    assert view.rmse_px < 0.5  # 1.18 px with OpenCV's fixed 11x11 window
