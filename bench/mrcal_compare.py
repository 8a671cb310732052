"""Benchmark: Georig, mrcal and the naive OpenCV loop side by side, on the same corners.

Sets: (1) synthetic pinhole with non-square pixels (fx / fy = 1.0014) and k1 = -0.28, 24 rendered 800x600 views,
truth known; (2) synthetic pinhole with a significant k3 (-0.06), truth known; (3) real OpenCV left01..14
(tests/data/opencv_left) against a careful OpenCV reference (11x11 windows, fixed aspect ratio, k3 free, without
left02, the view that recipe mis-refines), as bench/calibration_accuracy.py; (4) OpenCV's right01..14
(tests/data/opencv_right), for the stated 1-sigma: there the 11x11 recipe is no reference (its fx is 4 px longer
than Georig's and mrcal's on Georig's corners, with or without right05, the view Georig's robust pass drops).
Georig detects the corners (`core.calibration.calibrate`); mrcal gets exactly those corners (every view Georig
found, written to a corners file in mrcal's vnl format) and solves LENSMODEL_OPENCV8 with
`mrcal-calibrate-cameras` (its own seeding, staged solve and outlier rejection); the naive loop is
`findChessboardCorners` + `cornerSubPix` 11x11 + `calibrateCamera` on every image.
Reported: distance to the truth / reference (projection difference after the best small rotation, on a pixel grid
over the image cells the views cover: median, p95, max), RMSE, the stated projection 1-sigma (Georig: the honest
figure of core/calibration/uncertainty.py; mrcal: `projection_uncertainty` at infinity, worst direction, RMS over
the same pixels) and the time of each solve from the corners (Georig: `solve_views`, selection, robust pass and
uncertainty included; mrcal: the `mrcal-calibrate-cameras` process, its interpreter start included; naive:
detection and solve, which it does in one go), and Georig's detection-and-solve time.

mrcal runs in another interpreter (it is not in the project's venv). Either
- a venv with Python >= 3.12 for mrcal 2.5 from PyPI (its GUI dependency pyfltk does not build, so its numeric
  dependencies first, then mrcal without dependencies); with pyenv's python3.12 here:
  `~/.pyenv/versions/3.12.1/bin/python -m venv /tmp/mrcal312 && /tmp/mrcal312/bin/pip install numpy scipy
  numpysane pyyaml shapely gnuplotlib opencv-python-headless && /tmp/mrcal312/bin/pip install --no-deps mrcal`
  (2.5.2.post1; `mrcal-calibrate-cameras` lands in /tmp/mrcal312/bin), then
  `MRCAL_PYTHON=/tmp/mrcal312/bin/python`; or
- Debian's packages (bookworm: mrcal 2.2 for the system python3.11): `apt-get install mrcal python3-mrcal`, then
  `MRCAL_PYTHON=/usr/bin/python3` (the default when that python imports mrcal).
The same file is the worker: `MRCAL_PYTHON bench/mrcal_compare.py --worker corners.json result.json` (standard
library and mrcal only in that mode). Without mrcal the table says so and the other columns still print.
2.5 and 2.2 take the same command line and corners file here; 2.5 has no `mrcal.__version__` (the version is
read from the package metadata).

Measured 2026-12-15 (2-core machine), `MRCAL_PYTHON=/tmp/mrcal312/bin/python` (mrcal 2.5.2.post1, Python 3.12.1).
Georig's corners of still images are now located again in the tangent planes of the first solve's lens
(core/calibration/rectified.py) and mrcal gets those same corners. Synthetic lenses over SYNTHETIC_SETS = 6 pose
sets each (one set is one draw: a method can land 0.005 px or 0.05 px from the truth on a set): RMS over the sets
of each set's RMS distance to the truth (the range over the sets), the worst set's p95, and RMS(true) /
RMS(stated 1-sigma). Real sets: median / p95 / max distance to the reference, and the leave-one-view-out
prediction (each view left out, the rest solved, its corners predicted with its PnP pose), the referee where no
truth exists.

| set | georig | mrcal 2.5 | naive OpenCV loop |
| --- | --- | --- | --- |
| fx/fy = 1.0014, truth | 0.016 (0.006-0.029), p95 <= 0.046, true/stated 0.64 | 0.021 (0.005-0.031), p95 <= 0.052, 0.69 | 0.317 (0.007-0.755), p95 <= 1.170 |
| k3 = -0.06, truth | 0.026 (0.008-0.035), p95 <= 0.048, true/stated 1.10 | 0.034 (0.004-0.061), p95 <= 0.090, 1.18 | 0.045 (0.019-0.066), p95 <= 0.103 |
| opencv_left, careful reference | 0.247 / 0.375 / 0.651, RMSE 0.185, 1-sigma 0.123; left out 0.2658 | 0.181 / 0.277 / 0.327, RMSE 0.169, 1-sigma 0.168; left out 0.2628 | 0.665 / 0.995 / 1.308, RMSE 0.409 |
| opencv_right, 11x11 recipe (no reference) | 1.444 / 2.074 / 2.396, RMSE 0.187, 1-sigma 0.356; left out 0.3473 | 1.519 / 2.202 / 2.610, RMSE 0.171, 1-sigma 0.166; left out 0.3472 | (is the recipe) RMSE 0.459 |

Georig is closer than mrcal to the truth on both synthetic lenses over the sets, and closer than the naive loop
(whose k3, free, swings: 0.755 px RMS on one set). On opencv_left mrcal, on the same corners, is closer to the
reference (0.07 px at the median); the reference is itself an OpenCV calibration on cornerSubPix corners, with
the detector's outward bias that the relocation removes, and its own 1-sigma (the jackknife over its 12 views,
printed) is 0.32 px at the median, over both distances: it cannot rank the two. Both solvers set aside the corners
of the board's outer columns where its print is out of line (mrcal 16 of 702, Georig 12, residuals 0.8-2.6 px);
the reference keeps them. The referee that needs no reference says the two predict left-out views equally
(0.2658 vs 0.2628 px, 1 %; on
opencv_right 0.3473 vs 0.3472). On opencv_right Georig's stated 1-sigma (0.356 px, the fold check) is what parts
of the views say; mrcal's 0.166 px, like Georig's covariance figure, assumes white corner noise.

Run: `.venv/bin/python bench/mrcal_compare.py`
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BOARD = (9, 6)
SYNTHETIC_SETS = 6  # pose sets per synthetic lens (each set is one draw of a calibration's error)


# --- the mrcal side (runs under MRCAL_PYTHON) ---------------------------------------------------------------------
def mrcal_worker(corners_path: str, out_path: str) -> int:
    """Solve LENSMODEL_OPENCV8 with mrcal-calibrate-cameras on the corners file; write K, dist, RMSE, time and
    the stated uncertainty over the given pixels."""
    import shutil

    import mrcal
    import numpy as np

    data = json.loads(Path(corners_path).read_text())
    cols, rows = data["board"]
    work = Path(out_path).parent
    with open(work / "corners.vnl", "w") as f:
        f.write("# filename x y level\n")
        for k, view in enumerate(data["views"]):
            for x, y in view:
                f.write(f"view{k:03d}.png {x:.4f} {y:.4f} 0\n")
    tool = Path(sys.executable).parent / "mrcal-calibrate-cameras"
    tool = str(tool) if tool.exists() else shutil.which("mrcal-calibrate-cameras")
    w, h = data["image_size"]
    t0 = time.perf_counter()
    run = subprocess.run([sys.executable, tool, "--corners-cache", str(work / "corners.vnl"), "--lensmodel",
                          "LENSMODEL_OPENCV8", "--focal", str(data["focal_guess"]), "--object-spacing",
                          str(data["square_m"]), "--object-width-n", str(cols), "--object-height-n", str(rows),
                          "--imagersize", str(w), str(h), "--outdir", str(work), "view*.png"],
                         capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if run.returncode != 0:
        Path(out_path).write_text(json.dumps({"error": (run.stderr or run.stdout).strip()[-400:]}))
        return 0
    model = mrcal.cameramodel(str(work / "camera-0.cameramodel"))
    lensmodel, p = model.intrinsics()
    pixels = np.array(data["pixels"], dtype=float)
    sigma = mrcal.projection_uncertainty(mrcal.unproject(pixels, lensmodel, p), model, atinfinity=True,
                                         what="worstdirection-stdev")
    optimization = model.optimization_inputs()
    x = mrcal.optimizer_callback(**optimization)[1]
    residuals = np.asarray(x[:mrcal.num_measurements_boards(**optimization)]).reshape(-1, 2)
    inlier = optimization["observations_board"][..., 2].reshape(-1) > 0  # mrcal's outliers have weight <= 0
    residuals = residuals[inlier]
    Path(out_path).write_text(json.dumps({
        "K": [[p[0], 0, p[2]], [0, p[1], p[3]], [0, 0, 1]], "dist": [float(v) for v in p[4:12]],
        "rmse_px": float(np.sqrt(np.mean(np.sum(residuals ** 2, axis=1)))), "seconds": seconds,
        "sigma_px": float(np.sqrt(np.nanmean(sigma ** 2))), "version": _mrcal_version(mrcal)}))
    return 0


def _mrcal_version(mrcal) -> str:
    """mrcal's version: `__version__` (Debian's 2.2) or the package metadata (PyPI's 2.5 has no attribute)."""
    from importlib import metadata

    try:
        return getattr(mrcal, "__version__", None) or metadata.version("mrcal")
    except metadata.PackageNotFoundError:
        return ""


def mrcal_python() -> str | None:
    """The interpreter that imports mrcal: MRCAL_PYTHON, else the system python3 when it has Debian's mrcal."""
    for candidate in [os.environ.get("MRCAL_PYTHON"), "/usr/bin/python3"]:
        if candidate and subprocess.run([candidate, "-c", "import mrcal"], capture_output=True).returncode == 0:
            return candidate
    return None


# --- the comparison (runs in the project's venv) ------------------------------------------------------------------
def run_mrcal(python: str | None, corners: list, image_size, square_m: float, focal_guess: float, pixels):
    if python is None:
        return {"error": "mrcal not available (set MRCAL_PYTHON; see the docstring)"}
    with tempfile.TemporaryDirectory() as tmp:
        inp, out = Path(tmp) / "corners.json", Path(tmp) / "result.json"
        inp.write_text(json.dumps({"board": list(BOARD), "square_m": square_m, "image_size": list(image_size),
                                   "focal_guess": focal_guess, "views": [c.tolist() for c in corners],
                                   "pixels": pixels.tolist()}))
        t0 = time.perf_counter()
        run = subprocess.run([python, __file__, "--worker", str(inp), str(out)], capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if run.returncode != 0 or not out.exists():
            return {"error": (run.stderr or run.stdout).strip()[-400:]}
        result = json.loads(out.read_text())
        result["wall_s"] = wall
        return result


def compare(name: str, images: list, square_m: float, reference, folder: Path, python: str | None,
            referee: bool = False, reference_corners: list | None = None) -> dict:
    import numpy as np

    from calibration_accuracy import classic_corners, classic_solve
    from core.calibration import calibrate
    from core.calibration.diagnostics import data_pixels, projection_difference
    from core.camera.model import CameraModel

    t0 = time.perf_counter()
    result = calibrate([folder], BOARD, square_m)
    detect_and_solve_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    result = result.resolve()  # the solve alone, from the corners mrcal gets too
    georig_s = time.perf_counter() - t0
    pixels = data_pixels(result.heat, reference.image_size)
    t0 = time.perf_counter()
    naive, naive_rms = classic_solve("pinhole", classic_corners(images), reference.image_size, square_m)
    naive_s = time.perf_counter() - t0
    corners = [d.corners for d in result.detections if d.found]
    mrcal = run_mrcal(python, corners, reference.image_size, square_m, float(result.camera.fy), pixels)

    rows = {}

    def row(label, camera, rmse, sigma, seconds):
        d = projection_difference(camera, reference, pixels)
        rows[label.rstrip("0123456789.")] = {"rms": float(np.sqrt(np.nanmean(d ** 2))),
                                             "p95": float(np.nanpercentile(d, 95)), "sigma": sigma}
        sigma_text = f"{sigma:6.3f}" if sigma is not None else "     -"
        print(f"  {label:<8} median {np.nanmedian(d):.3f}  p95 {np.nanpercentile(d, 95):.3f}  max {np.nanmax(d):.3f}"
              f"  RMSE {rmse:.3f}  stated 1-sigma {sigma_text}  {seconds:5.2f} s")

    print(name)
    row("georig", result.camera, result.rmse_px, result.uncertainty_px, georig_s)
    if "error" in mrcal:
        print(f"  mrcal    {mrcal['error']}")
    else:
        camera = CameraModel("pinhole", reference.image_size, np.array(mrcal["K"]), np.array(mrcal["dist"]))
        row(f"mrcal{mrcal.get('version', '')[:3]}", camera, mrcal["rmse_px"], mrcal["sigma_px"], mrcal["seconds"])
    row("naive", naive, naive_rms, None, naive_s)
    print(f"  georig held: {', '.join(result.fixed) or 'none'}; verdict {result.verdict}; detection and solve "
          f"{detect_and_solve_s:.2f} s")
    if reference_corners is not None:
        reference_spread(reference_corners, reference.image_size, square_m, pixels)
    if referee:
        held_out(result, square_m, pixels, python)
    return rows


def reference_spread(corners: list, image_size, square_m: float, pixels) -> None:
    """How well the reference itself is known: the jackknife over its views (each left out, the reference solved
    again the same way; 1-sigma = sqrt((n - 1) / n x sum of the squared projection changes)), over the same
    pixels as the distances above. Distances to the reference smaller than this cannot rank two methods."""
    import cv2
    import numpy as np

    from calibration_accuracy import classic_solve
    from core.calibration.diagnostics import projection_difference

    full, _ = classic_solve("pinhole", corners, image_size, square_m, cv2.CALIB_FIX_ASPECT_RATIO)
    n = len(corners)
    squares = [projection_difference(classic_solve("pinhole", corners[:k] + corners[k + 1:], image_size, square_m,
                                                   cv2.CALIB_FIX_ASPECT_RATIO)[0], full, pixels) ** 2
               for k in range(n)]
    sigma = np.sqrt((n - 1) / n * np.sum(squares, axis=0))
    print(f"  the reference's own 1-sigma (jackknife over its {n} views): median {np.nanmedian(sigma):.3f}, "
          f"RMS {np.sqrt(np.nanmean(sigma ** 2)):.3f} px")


def held_out(result, square_m: float, pixels, python: str | None) -> None:
    """The referee where no truth exists: each view left out in turn, Georig and mrcal solved on the others
    (the same corners), the left-out view's corners predicted (its pose by PnP with those intrinsics): RMS over
    every corner of every left-out view."""
    import cv2
    import numpy as np

    from core.calibration.board import board_object_points
    from core.calibration.pipeline import solve_views
    from core.camera.model import CameraModel

    detections = [d for d in result.detections if d.found]
    obj = board_object_points(BOARD, square_m)

    def squared_misses(camera, corners):
        _, rvec, tvec = cv2.solvePnP(obj, corners, camera.K, camera.dist)
        projected, _ = cv2.projectPoints(obj, rvec, tvec, camera.K, camera.dist)
        return np.sum((projected.reshape(-1, 2) - corners) ** 2, axis=1)

    misses = {"georig": [], "mrcal": []}
    for k, det in enumerate(detections):
        rest = [d for j, d in enumerate(detections) if j != k]
        misses["georig"].append(squared_misses(solve_views(rest, BOARD, square_m, "pinhole",
                                                           cross_validate=False).camera, det.corners))
        mrcal = run_mrcal(python, [d.corners for d in rest], result.image_size, square_m, float(result.camera.fy),
                          pixels)
        if "error" not in mrcal:
            camera = CameraModel("pinhole", result.image_size, np.array(mrcal["K"]), np.array(mrcal["dist"]))
            misses["mrcal"].append(squared_misses(camera, det.corners))
    text = ", ".join(f"{m} {np.sqrt(np.mean(np.concatenate(v))):.4f} px" for m, v in misses.items()
                     if len(v) == len(detections))
    print(f"  each of the {len(detections)} views left out and predicted (RMS over its corners): {text}")


def summary(name: str, sets: list[dict]) -> None:
    """One lens over several pose sets: one calibration's error is a single draw (dominated by a few modes; a set
    can land a method 0.005 px or 0.05 px from the truth), so the methods are compared over the sets: the RMS of
    each set's RMS distance, the worst set's p95, and for the stated 1-sigma RMS(true) / RMS(stated)."""
    import numpy as np

    print(f"{name}: over {len(sets)} pose sets")
    for method in sets[0]:
        rms = np.array([s[method]["rms"] for s in sets if method in s])
        p95 = max(s[method]["p95"] for s in sets if method in s)
        sigmas = [s[method]["sigma"] for s in sets if method in s and s[method]["sigma"] is not None]
        honesty = (f"  true / stated {np.sqrt(np.mean(rms ** 2)) / np.sqrt(np.mean(np.square(sigmas))):.2f}"
                   if sigmas else "")
        print(f"  {method:<8} RMS distance {np.sqrt(np.mean(rms ** 2)):.3f} (sets {rms.min():.3f}-{rms.max():.3f})"
              f"  worst p95 {p95:.3f}{honesty}")


def main() -> int:
    if len(sys.argv) == 4 and sys.argv[1] == "--worker":
        return mrcal_worker(sys.argv[2], sys.argv[3])
    sys.path.insert(0, str(ROOT))
    sys.path.insert(0, str(ROOT / "bench"))
    import cv2
    import numpy as np

    from calibration_accuracy import classic_corners, classic_solve
    from core.camera.model import CameraModel
    from core.synthetic.checkerboard import render_views

    python = mrcal_python()
    print(f"mrcal interpreter: {python or 'none found'}")
    cases = [("synthetic, fx/fy = 1.0014, k1 = -0.28 (reference: truth)",
              CameraModel("pinhole", (800, 600), np.array([[640.9, 0, 402.3], [0, 640.0, 297.8], [0, 0, 1]]),
                          [-0.28, 0.08, 0.0006, -0.0004, 0.0]), 11),
             ("synthetic, k3 = -0.06 (reference: truth)",
              CameraModel("pinhole", (800, 600), np.array([[640.0, 0, 402.3], [0, 640.0, 297.8], [0, 0, 1]]),
                          [-0.30, 0.12, 0.0, 0.0, -0.06]), 31)]
    with tempfile.TemporaryDirectory() as tmp:
        for name, truth, first_seed in cases:
            sets = []
            for seed in range(first_seed, first_seed + SYNTHETIC_SETS):
                views = render_views(truth, BOARD, 0.03, 24, seed=seed, noise_sigma=1.5, blur_sigma=0.7,
                                     size_range=(0.3, 0.55))
                folder = Path(tmp) / f"set{seed}"
                folder.mkdir()
                for k, image in enumerate(views.images):
                    cv2.imwrite(str(folder / f"view{k:02d}.png"), image)
                sets.append(compare(f"{name}, pose set {seed}", views.images, 0.03, truth, folder, python))
            summary(name, sets)
    left = ROOT / "tests" / "data" / "opencv_left"
    images = {p.name: cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) for p in sorted(left.glob("left*.jpg"))}
    careful = classic_corners([im for n, im in images.items() if n != "left02.jpg"])
    reference, _ = classic_solve("pinhole", careful, (640, 480), 0.025, cv2.CALIB_FIX_ASPECT_RATIO)
    compare("real opencv_left (reference: careful OpenCV, without left02)", list(images.values()), 0.025,
            reference, left, python, referee=True, reference_corners=careful)
    right = ROOT / "tests" / "data" / "opencv_right"
    images = [cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) for p in sorted(right.glob("right*.jpg"))]
    reference, _ = classic_solve("pinhole", classic_corners(images), (640, 480), 0.025, cv2.CALIB_FIX_ASPECT_RATIO)
    compare("real opencv_right (no careful reference: distances are to the OpenCV 11x11 recipe, 4 px longer in "
            "fx than Georig and mrcal on Georig's corners alike; read the stated 1-sigma)", images, 0.025,
            reference, right, python, referee=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
