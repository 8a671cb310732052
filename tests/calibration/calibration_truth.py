"""Truth cameras and the board of the calibration tests (imported by conftest.py and the tests)."""
from __future__ import annotations

import numpy as np

from core.camera.model import CameraModel

BOARD = (9, 6)
SQUARE_M = 0.03

# The pinhole case: k1 = -0.28 (k2 keeps the distortion monotonic to the image corners).
PINHOLE_TRUTH = CameraModel("pinhole", (800, 600), np.array([[640.0, 0, 402.3], [0, 641.5, 297.8], [0, 0, 1]]),
                            [-0.28, 0.08, 0.0006, -0.0004, 0.0])
# A wide fisheye (about 150 degrees across the diagonal) seeing small boards: near the image edge the squares
# shrink below 20 px, where OpenCV's classic 23x23 px window (winSize 11) reaches the neighbouring corners.
FISHEYE_TRUTH = CameraModel("fisheye", (800, 600), np.array([[270.0, 0, 401.2], [0, 270.8, 301.1], [0, 0, 1]]),
                            [0.04, -0.015, 0.003, -0.0008])

# The lens: fx / fy = 1105.0 / 1103.5 = 1.0014 (here on an 800x600 sensor, scaled), and one with k3.
NON_SQUARE_TRUTH = CameraModel("pinhole", (800, 600), np.array([[640.87, 0, 402.3], [0, 640.0, 297.8], [0, 0, 1]]),
                               [-0.28, 0.08, 0.0006, -0.0004, 0.0])
WITH_K3_TRUTH = CameraModel("pinhole", (800, 600), np.array([[640.0, 0, 402.3], [0, 640.0, 297.8], [0, 0, 1]]),
                            [-0.30, 0.12, 0.0, 0.0, -0.06])

# The rendered-image lenses of the uncertainty tests, by name.
RENDERED_LENSES = {"pinhole": PINHOLE_TRUTH, "non-square": NON_SQUARE_TRUTH, "k3": WITH_K3_TRUTH}

# A lens whose distortion is rational only (OpenCV k4, k5 nonzero, k1..k3 = 0): r-dependence 1 / (1 + k4 r^2 +
# k5 r^4), barrel like k1 < 0 but of a shape k1, k2 cannot follow to the image corners.
RATIONAL_TRUTH = CameraModel("pinhole", (800, 600), np.array([[640.0, 0, 402.3], [0, 640.0, 297.8], [0, 0, 1]]),
                             [0.0, 0.0, 0.0, 0.0, 0.0, 0.3, -0.1, 0.0])
