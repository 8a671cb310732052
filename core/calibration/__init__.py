"""Intrinsic camera calibration from checkerboard images and videos (pinhole and fisheye), with diagnostics.

Entry point: `calibrate(sources, board_size, square_m, model, progress)` -> `CalibrationResult`: the files read
by `core.calibration.sources`, the computation on their frames `core.calibration.pipeline.calibrate_frames` (see
it for what the result holds). Modules: `defaults`, `sources` (inputs), `detect` (corners), `track` (video tracking),
`select` (diversity), `solve` (models), `diagnostics` (coverage, health, projection differences), `preview`
(undistorted images), `formats` (JSON, OpenCV YAML, COLMAP, Metashape), `specsheet` (K from a data sheet).
"""
import importlib

__all__ = ["CalibrationResult", "ViewRecord", "calibrate", "calibrate_frames", "solve_views", "with_excluded"]
_HOME = {"calibrate": "core.calibration.sources"}


def __getattr__(name: str):
    """The entry points, imported on first use (PEP 562), so that `core.calibration.defaults` loads without
    OpenCV."""
    if name in __all__:
        return getattr(importlib.import_module(_HOME.get(name, "core.calibration.pipeline")), name)
    raise AttributeError(f"module 'core.calibration' has no attribute {name!r}")
