"""Intrinsic camera calibration from checkerboard images and videos (pinhole and fisheye), with diagnostics.

Entry point: `calibrate(sources, board_size, square_m, model, progress)` -> `CalibrationResult`: the files read
by `core.calibration.sources`, the computation on their frames `core.calibration.pipeline.calibrate_frames` (see
it for what the result holds). Modules: `sources` (inputs), `detect` (corners),
`select` (diversity), `solve` (models), `diagnostics` (coverage, health, projection differences), `preview`
(undistorted images), `formats` (JSON, OpenCV YAML, COLMAP, Metashape), `specsheet` (K from a data sheet).
"""
from core.calibration.pipeline import CalibrationResult, ViewRecord, calibrate_frames, solve_views, with_excluded
from core.calibration.sources import calibrate

__all__ = ["CalibrationResult", "ViewRecord", "calibrate", "calibrate_frames", "solve_views", "with_excluded"]
