"""Benchmark: calibrating a 20 s 1280x960 board video, Georig against the naive OpenCV loop.

Naive loop (the baseline, measured in the same run): decode every frame, full-resolution `findChessboardCorners`
+ `cornerSubPix` with OpenCV's classic 11x11 window on each, then one `calibrateCamera` on every detected view.
Georig: `core.calibration.calibrate` on the same file (5 candidate frames per second, downscaled detection on
both cores, spacing-following refinement windows, diversity selection of 40 views, minimal parameter set, robust
second pass, diagnostics and cross-validation included).
Accuracy of both: the projection difference to the true camera (mrcal style, after the best small rotation) on a
pixel grid over the image cells the views cover, and each solve's RMSE.

Run: `.venv/bin/python bench/calibrate_video.py [--fps 30] [--seconds 20] [--repeat 3]` (times: fastest of the
alternated runs of each method).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.calibration import calibrate  # noqa: E402
from core.calibration.board import board_object_points  # noqa: E402
from core.calibration.diagnostics import data_pixels, heat_map, projection_difference  # noqa: E402
from core.camera.model import CameraModel  # noqa: E402
from core.synthetic.checkerboard import render_calibration_video  # noqa: E402
from core.video.reader import iter_frames  # noqa: E402

BOARD = (9, 6)
SQUARE_M = 0.03
# The lens: fx / fy = 1105.0 / 1103.5 = 1.0014 (non-square pixels a calibration must free).
TRUTH = CameraModel("pinhole", (1280, 960), np.array([[1105.0, 0, 645.3], [0, 1103.5, 478.1], [0, 0, 1]]),
                    [-0.28, 0.08, 0.0005, -0.0003, 0.0])


def naive_loop(path: Path) -> tuple[CameraModel, float, np.ndarray, int]:
    """Full-resolution detection + 11x11 cornerSubPix on every frame, then calibrateCamera on all views."""
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)
    image_points = []
    for frame in iter_frames(path, gray=True):
        ok, corners = cv2.findChessboardCorners(frame.image, BOARD, None)
        if ok:
            image_points.append(cv2.cornerSubPix(frame.image, corners, (11, 11), (-1, -1), criteria))
    obj = board_object_points(BOARD, SQUARE_M).astype(np.float32)
    rms, K, dist, _, _ = cv2.calibrateCamera([obj] * len(image_points), image_points, TRUTH.image_size, None, None)
    points = np.vstack([p.reshape(-1, 2) for p in image_points])
    return CameraModel("pinhole", TRUTH.image_size, K, dist.ravel()[:5]), float(rms), points, len(image_points)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fps", type=float, default=30.0, help="frame rate of the rendered clip (30, a camera's)")
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--repeat", type=int, default=3,
                        help="time each method this many times, alternating, and keep the fastest (the machine is "
                             "shared: the minimum is the least disturbed run)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        video = Path(tmp) / "board.mp4"
        t0 = time.perf_counter()
        truth = render_calibration_video(video, TRUTH, BOARD, SQUARE_M, duration_s=args.seconds, fps=args.fps,
                                         seed=7)
        render_s = time.perf_counter() - t0
        print(f"rendered {len(truth.frame_times_s)} frames {TRUTH.image_size[0]}x{TRUTH.image_size[1]} "
              f"({args.seconds:.0f} s at {args.fps:g} fps) in {render_s:.1f} s")

        georig_times, naive_times = [], []
        for _ in range(max(1, args.repeat)):
            t0 = time.perf_counter()
            result = calibrate([video], BOARD, SQUARE_M, model="pinhole")
            georig_times.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            naive_camera, naive_rms, naive_points, naive_views = naive_loop(video)
            naive_times.append(time.perf_counter() - t0)
        georig_s, naive_s = min(georig_times), min(naive_times)
        t0 = time.perf_counter()
        for _ in iter_frames(video, gray=True):
            pass
        decode_s = time.perf_counter() - t0
        print("runs (s): georig " + ", ".join(f"{t:.1f}" for t in georig_times) + "; naive "
              + ", ".join(f"{t:.1f}" for t in naive_times))

    georig_points = np.vstack([d.corners for d in result.detections if d.found])
    region = heat_map(np.vstack([georig_points, naive_points]), TRUTH.image_size)
    pixels = data_pixels(region, TRUTH.image_size)
    diff_georig = projection_difference(result.camera, TRUTH, pixels)
    diff_naive = projection_difference(naive_camera, TRUTH, pixels)
    print(f"naive  : {naive_s:6.1f} s  {naive_views} views  RMSE {naive_rms:.3f} px  vs truth median "
          f"{np.nanmedian(diff_naive):.3f} px, p95 {np.nanpercentile(diff_naive, 95):.3f} px, "
          f"max {np.nanmax(diff_naive):.3f} px")
    print(f"georig : {georig_s:6.1f} s  {result.n_used} views  RMSE {result.rmse_px:.3f} px  vs truth median "
          f"{np.nanmedian(diff_georig):.3f} px, p95 {np.nanpercentile(diff_georig, 95):.3f} px, "
          f"max {np.nanmax(diff_georig):.3f} px")
    true_rms = float(np.sqrt(np.nanmean(diff_georig ** 2)))
    print(f"georig : fx/fy {result.camera.fx / result.camera.fy:.5f} (truth {TRUTH.fx / TRUTH.fy:.5f}); held: "
          f"{', '.join(result.fixed) or 'none'}; stated 1-sigma {result.uncertainty_px:.3f} px against a true RMS "
          f"error of {true_rms:.3f} px (ratio {true_rms / result.uncertainty_px:.2f})")
    print(f"decode floor: {decode_s:.1f} s to decode every frame (both methods pay it: H.264 frames depend on "
          "each other)")
    print(f"speed-up {naive_s / georig_s:.1f}x (naive {naive_s:.1f} s / georig {georig_s:.1f} s); accuracy ratio "
          f"(p95 vs truth, naive / georig) {np.nanpercentile(diff_naive, 95) / np.nanpercentile(diff_georig, 95):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
