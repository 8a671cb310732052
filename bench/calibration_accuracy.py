"""Benchmark: calibration accuracy, Georig against OpenCV's classic recipe, on data with a known answer.

Cases (the issue's "done when" kinds):
1. pinhole synthetic, k1 = -0.28, 800x600, 24 views (noise 1.5 gray levels, blur 0.7 px): truth known;
2. fisheye synthetic, 800x600, about 200 degrees across the diagonal, small boards, where OpenCV's classic
   11x11 window mis-snaps corners: truth known;
3. real: OpenCV's left01..14 (tests/data/opencv_left, Apache-2.0 / BSD-3-Clause) against a careful OpenCV
   reference (11x11 windows, fixed aspect ratio, k3 free, without left02, the view that recipe mis-refines).
Baseline, in the same run: `findChessboardCorners` + `cornerSubPix` 11x11 on every image, then
`calibrateCamera` / `cv2.fisheye.calibrate` on all of them (no view or corner rejection).
Figure: projection difference to the truth / reference (mrcal style, after the best small rotation) on a pixel
grid over the image cells the views cover: median and max, px; and each solve's RMSE; Georig's stated
projection 1-sigma against its RMS distance to the truth (one calibration is one draw of its error: the ratio
scatters from about 0.2 to 2.5 between draws).

`--honesty N`: the stated 1-sigma over N independent pose sets of rendered images per lens (pinhole k1 = -0.28,
fx / fy = 1.0014, k3 = -0.06, rational only k4 = 0.3 k5 = -0.1, fisheye), at 10, 20 and 40 views (the first
views of each 40-view set): RMS of the true error over the data area, of the covariance figure and of the stated
figure, and RMS(true) / RMS(stated), which should lie within 0.5-2 (tests/calibration/test_uncertainty_rendered.py
checks it on fewer draws); the median and worst 95th percentile of the true error, and in how many sets the
rational or thin-prism terms were freed.

`--model-bias N`: rational-only lenses on corner-noise sets (0.1 px): is the error to the truth bias (the chosen
parameter set fitted to the noise-free corners) or variance, how much of it is a focal-length (radial scale)
error, and does the stated 1-sigma cover it.

`--corners N`: the corners themselves against the renderer's, the detector's and the relocated ones
(core/calibration/rectified.py): RMS and the mean outward bias.

Run: `.venv/bin/python bench/calibration_accuracy.py [--honesty 12 | --model-bias 8 | --corners 3]`
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.calibration import calibrate  # noqa: E402
from core.calibration.board import board_object_points  # noqa: E402
from core.calibration.diagnostics import data_pixels, projection_difference  # noqa: E402
from core.camera.model import CameraModel  # noqa: E402
from core.synthetic.checkerboard import render_views  # noqa: E402

BOARD = (9, 6)
PINHOLE = CameraModel("pinhole", (800, 600), np.array([[640.0, 0, 402.3], [0, 641.5, 297.8], [0, 0, 1]]),
                      [-0.28, 0.08, 0.0006, -0.0004, 0.0])
FISHEYE = CameraModel("fisheye", (800, 600), np.array([[270.0, 0, 401.2], [0, 270.8, 301.1], [0, 0, 1]]),
                      [0.04, -0.015, 0.003, -0.0008])
NON_SQUARE = CameraModel("pinhole", (800, 600), np.array([[640.87, 0, 402.3], [0, 640.0, 297.8], [0, 0, 1]]),
                         [-0.28, 0.08, 0.0006, -0.0004, 0.0])
WITH_K3 = CameraModel("pinhole", (800, 600), np.array([[640.0, 0, 402.3], [0, 640.0, 297.8], [0, 0, 1]]),
                      [-0.30, 0.12, 0.0, 0.0, -0.06])
# Rational only (k1..k3 = 0): a shape k1, k2 follow only approximately (tests/calibration/test_model_bias.py).
RATIONAL = CameraModel("pinhole", (800, 600), np.array([[640.0, 0, 402.3], [0, 640.0, 297.8], [0, 0, 1]]),
                       [0.0, 0.0, 0.0, 0.0, 0.0, 0.3, -0.1, 0.0])
LEFT = Path(__file__).resolve().parents[1] / "tests" / "data" / "opencv_left"
_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.001)


def classic_corners(images: list[np.ndarray]) -> list[np.ndarray]:
    corners = []
    for gray in images:
        ok, found = cv2.findChessboardCorners(gray, BOARD)
        if ok:
            corners.append(cv2.cornerSubPix(gray, found, (11, 11), (-1, -1), _CRITERIA))
    return corners


def classic_solve(model: str, corners: list[np.ndarray], size, square: float, flags: int = 0):
    obj = board_object_points(BOARD, square)
    if model == "fisheye":
        rms, K, D, _, _ = cv2.fisheye.calibrate(
            [obj.reshape(-1, 1, 3)] * len(corners), [c.reshape(-1, 1, 2).astype(np.float64) for c in corners],
            size, np.eye(3), np.zeros(4), flags=cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW)
        return CameraModel("fisheye", size, K, D.ravel()), float(rms)
    rms, K, D, _, _ = cv2.calibrateCamera([obj.astype(np.float32)] * len(corners), corners, size, np.eye(3), None,
                                          flags=flags)
    return CameraModel("pinhole", size, K, D.ravel()[:5]), float(rms)


def compare(name: str, result, baseline: CameraModel, baseline_rms: float, reference: CameraModel) -> None:
    pixels = data_pixels(result.heat, reference.image_size)
    ours = projection_difference(result.camera, reference, pixels)
    theirs = projection_difference(baseline, reference, pixels)
    print(f"{name}")
    print(f"  classic : RMSE {baseline_rms:.3f} px, vs reference median {np.nanmedian(theirs):.3f} px, "
          f"max {np.nanmax(theirs):.3f} px")
    print(f"  georig  : RMSE {result.rmse_px:.3f} px, vs reference median {np.nanmedian(ours):.3f} px, "
          f"max {np.nanmax(ours):.3f} px ({result.n_used} views, verdict {result.verdict})")
    print(f"  georig  : stated 1-sigma {result.uncertainty_px:.3f} px (covariance "
          f"{result.uncertainty['covariance_px']:.3f} px), RMS distance to the reference "
          f"{np.sqrt(np.nanmean(ours ** 2)):.3f} px; held: {', '.join(result.fixed) or 'none'}")
    print(f"  ratio (classic / georig, max difference): {np.nanmax(theirs) / np.nanmax(ours):.1f}")


def synthetic_case(name, truth, tmp: Path, **render) -> None:
    views = render_views(truth, BOARD, 0.03, 24, noise_sigma=1.5, blur_sigma=0.7, **render)
    folder = tmp / truth.model
    folder.mkdir()
    for k, image in enumerate(views.images):
        cv2.imwrite(str(folder / f"view{k:02d}.png"), image)
    result = calibrate([folder], BOARD, 0.03, model=truth.model)
    baseline, rms = classic_solve(truth.model, classic_corners(views.images), truth.image_size, 0.03)
    compare(name, result, baseline, rms, truth)


def real_case() -> None:
    paths = sorted(LEFT.glob("left*.jpg"))
    images = {p.name: cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) for p in paths}
    careful_corners = classic_corners([img for name, img in images.items() if name != "left02.jpg"])
    reference, _ = classic_solve("pinhole", careful_corners, (640, 480), 0.025, cv2.CALIB_FIX_ASPECT_RATIO)
    baseline, rms = classic_solve("pinhole", classic_corners(list(images.values())), (640, 480), 0.025,
                                  cv2.CALIB_FIX_ASPECT_RATIO)
    result = calibrate([LEFT], BOARD, 0.025)
    compare("real opencv_left (reference: careful OpenCV, without left02)", result, baseline, rms, reference)


def honesty(draws: int) -> None:
    from core.calibration.detect import detect_board
    from core.calibration.pipeline import solve_views

    lenses = {"pinhole k1 = -0.28": PINHOLE, "fx / fy = 1.0014": NON_SQUARE, "k3 = -0.06": WITH_K3,
              "rational k4 k5": RATIONAL, "fisheye": FISHEYE}
    print(f"stated 1-sigma over {draws} pose sets of rendered images (RMS over the sets, px)")
    for name, truth in lenses.items():
        sets = []
        for draw in range(draws):
            extra = dict(size_range=(0.2, 0.32), max_tilt_deg=35.0) if truth.model == "fisheye" else dict(
                size_range=(0.3, 0.55))
            views = render_views(truth, BOARD, 0.03, 40, seed=100 + draw, noise_sigma=1.5, blur_sigma=0.7, **extra)
            sets.append([detect_board(image, BOARD, label=f"v{k:02d}") for k, image in enumerate(views.images)])
        for n in (10, 20, 40):
            true_sq, cov_sq, stated_sq, p95, rich = [], [], [], [], 0
            for detections in sets:
                result = solve_views(detections[:n], BOARD, 0.03, truth.model)
                error = projection_difference(result.camera, truth, data_pixels(result.heat, truth.image_size))
                true_sq.append(np.nanmean(error ** 2))
                cov_sq.append(result.uncertainty["covariance_px"] ** 2)
                stated_sq.append(result.uncertainty_px ** 2)
                p95.append(np.nanpercentile(error, 95))
                rich += truth.model == "pinhole" and len(result.camera.dist) > 5
            t, c, st = (float(np.sqrt(np.mean(v))) for v in (true_sq, cov_sq, stated_sq))
            print(f"  {name:<20} {n:2d} views: true {t:.4f}  covariance {c:.4f}  stated {st:.4f}  "
                  f"true / stated {t / st:.2f}  p95 median {np.median(p95):.3f} max {np.max(p95):.3f}  "
                  f"rational/prism freed in {rich}/{len(sets)}")


def model_bias(draws: int) -> None:
    """Bias or variance? Rational-only lenses, corner-noise sets (true corners + 0.1 px white noise, N pose sets
    per view count): the pipeline's error to the truth, its stated 1-sigma, the chosen set's own bias (the same
    parameter set fitted to the noise-free corners) and the share of the squared error along the projection's
    focal-length direction (a radial scale: what the board distance trades with)."""
    from core.calibration.detect import Detection
    from core.calibration.pipeline import solve_views
    from core.calibration.solve import solve
    from core.calibration.specification import projection_change
    from core.calibration.uncertainty import pixel_jacobian
    from core.synthetic.checkerboard import CheckerboardRenderer, diverse_poses

    K = np.array([[640.0, 0, 402.3], [0, 640.0, 297.8], [0, 0, 1]])
    lenses = {"k4 = 0.1, k5 = -0.05": CameraModel("pinhole", (800, 600), K, [0, 0, 0, 0, 0, 0.1, -0.05, 0]),
              "k4 = 0.3, k5 = -0.1": RATIONAL}
    print(f"rational-only lenses, corner noise 0.1 px, {draws} pose sets (RMS over the sets, px)")
    for name, truth in lenses.items():
        renderer = CheckerboardRenderer(truth, BOARD, 0.03)
        obj = board_object_points(BOARD, 0.03)
        for n in (15, 30):
            true_sq, stated_sq, bias_sq, p95, bias_p95, along_f, total, held = [], [], [], [], [], 0.0, 0.0, {}
            for draw in range(draws):
                poses = diverse_poses(renderer, n, np.random.default_rng(40 + draw), size_range=(0.3, 0.55))
                clean = [renderer.corners_px(R, t) for R, t in poses]
                rng = np.random.default_rng(90 + draw)
                detections = [Detection(f"v{k:02d}", "synthetic", None, None, truth.image_size,
                                        c + rng.normal(0.0, 0.1, c.shape), "", 2.0) for k, c in enumerate(clean)]
                result = solve_views(detections, BOARD, 0.03, "pinhole")
                pixels = data_pixels(result.heat, truth.image_size)
                error = projection_difference(result.camera, truth, pixels)
                noise_free = solve("pinhole", [obj] * n, clean, truth.image_size, flags=result.solution.flags,
                                   robust=False, initial=(result.camera.K, result.camera.dist))
                bias = projection_difference(CameraModel("pinhole", truth.image_size, noise_free.K, noise_free.dist),
                                             truth, pixels)
                vector = projection_change(truth, result.camera, pixels)
                ok = np.all(np.isfinite(vector), axis=1)
                D = pixel_jacobian(truth, ["f"], np.eye(1), pixels[ok]).ravel()
                along_f += float(D @ vector[ok].ravel()) ** 2 / float(D @ D)
                total += float(np.sum(vector[ok] ** 2))
                true_sq.append(np.nanmean(error ** 2))
                stated_sq.append(result.uncertainty_px ** 2)
                bias_sq.append(np.nanmean(bias ** 2))
                p95.append(np.nanpercentile(error, 95))
                bias_p95.append(np.nanpercentile(bias, 95))
                key = ", ".join(g for g in ("k3", "k4, k5, k6 (rational)") if g not in result.fixed) or "k1, k2"
                held[key] = held.get(key, 0) + 1
            t, st, b = (float(np.sqrt(np.mean(v))) for v in (true_sq, stated_sq, bias_sq))
            print(f"  {name:<22} {n:2d} views: true {t:.3f} (p95 {min(p95):.2f}-{max(p95):.2f})  stated {st:.3f}  "
                  f"true / stated {t / st:.2f}  bias of the chosen set {b:.3f} (p95 up to {max(bias_p95):.3f})  "
                  f"along f {along_f / total:.0%}  free beyond k2: {held}")


def corner_bias(draws: int) -> None:
    """The corners themselves against the renderer's true corners (N pose sets of 40 views per lens, the honesty
    sets' rendering): the detector's (cornerSubPix) and the relocated ones (core/calibration/rectified.py, with
    the true lens): RMS per coordinate and the mean outward component (away from the principal point)."""
    from core.calibration.detect import detect_board
    from core.calibration.rectified import tangent_plane_corners

    print(f"corners against the truth, {draws} pose sets of 40 rendered views per lens (px)")
    for name, truth in {"pinhole k1 = -0.28": PINHOLE, "fisheye, small boards": FISHEYE}.items():
        errors = {"detector": [], "relocated": []}
        outward, seconds = [], 0.0
        for draw in range(draws):
            extra = dict(size_range=(0.2, 0.32), max_tilt_deg=35.0) if truth.model == "fisheye" else dict(
                size_range=(0.3, 0.55))
            views = render_views(truth, BOARD, 0.03, 40, seed=100 + draw, noise_sigma=1.5, blur_sigma=0.7, **extra)
            for image, true in zip(views.images, views.corners_px):
                det = detect_board(image, BOARD)
                if det.corners is None:
                    continue
                errors["detector"].append(det.corners - true)
                start = time.perf_counter()
                errors["relocated"].append(tangent_plane_corners(det.patches, det.corners, truth) - true)
                seconds += time.perf_counter() - start
                radial = true - truth.K[:2, 2]
                outward.append(radial / np.linalg.norm(radial, axis=1, keepdims=True))
        direction = np.vstack(outward)
        # the same corners for both: those the detector put within 0.5 px (a mis-detected view, which the solve's
        # robust pass drops, would otherwise dominate either RMS)
        kept = np.linalg.norm(np.vstack(errors["detector"]), axis=1) < 0.5
        for method, found in errors.items():
            e = np.vstack(found)[kept]
            print(f"  {name:<22} {method:<9}: RMS {np.sqrt(np.mean(e ** 2)):.4f}  outward "
                  f"{np.mean(np.sum(e * direction[kept], axis=1)):+.4f}  ({kept.sum()} of {len(kept)} corners)")
        print(f"  {name:<22} relocation {1e3 * seconds / len(errors['relocated']):.1f} ms a view")


def main() -> int:
    if len(sys.argv) == 3 and sys.argv[1] == "--corners":
        corner_bias(int(sys.argv[2]))
        return 0
    if len(sys.argv) == 3 and sys.argv[1] == "--honesty":
        honesty(int(sys.argv[2]))
        return 0
    if len(sys.argv) == 3 and sys.argv[1] == "--model-bias":
        model_bias(int(sys.argv[2]))
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        synthetic_case("pinhole synthetic, k1 = -0.28 (reference: truth)", PINHOLE, Path(tmp), seed=11,
                       size_range=(0.3, 0.55))
        synthetic_case("fisheye synthetic, small boards (reference: truth)", FISHEYE, Path(tmp), seed=5,
                       size_range=(0.2, 0.32), max_tilt_deg=35.0)
    real_case()
    return 0


if __name__ == "__main__":
    sys.exit(main())
