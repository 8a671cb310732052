"""The naive OpenCV loop over a board video, as its own program (the baseline of bench/calibrate_video.py).

Every frame decoded (the same PyAV decoder Georig uses, so both pay the same decode), full-resolution
`findChessboardCorners` with OpenCV's default flags, `cornerSubPix` with the classic 11x11 window and the
tutorial's criteria on each found board, then one `calibrateCamera` on every detected view (default flags).
Writes K, dist, the RMS and every detected corner to an .npz file.

Run: `.venv/bin/python bench/naive_video_calibration.py VIDEO COLSxROWS SQUARE_M OUT.npz`
"""
from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.video.reader import iter_frames  # noqa: E402


def main(argv: list[str]) -> int:
    video, board, square_m, out = Path(argv[0]), tuple(int(v) for v in argv[1].split("x")), float(argv[2]), argv[3]
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)
    image_points, size = [], None
    for frame in iter_frames(video, gray=True):
        size = (frame.image.shape[1], frame.image.shape[0])
        ok, corners = cv2.findChessboardCorners(frame.image, board, None)
        if ok:
            image_points.append(cv2.cornerSubPix(frame.image, corners, (11, 11), (-1, -1), criteria))
    cols, rows = board
    obj = np.zeros((rows * cols, 3), np.float32)
    obj[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square_m
    rms, K, dist, _, _ = cv2.calibrateCamera([obj] * len(image_points), image_points, size, None, None)
    np.savez(out, K=K, dist=dist.ravel()[:5], rms=rms, image_size=np.array(size),
             points=np.vstack([p.reshape(-1, 2) for p in image_points]), views=len(image_points))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
