"""Measuring world points from georeferenced frames: multi-ray intersection and single ray to a plane.

The names below load their modules on first use (PEP 562), so that importing a light submodule such as
`core.measure.errors` (the CLI does, for its option defaults) does not pull in scipy.stats.
"""
from importlib import import_module

_EXPORTS = {
    "CameraCommonErrors": "core.measure.errors", "ErrorModel": "core.measure.errors",
    "FramePose": "core.measure.frames", "FrameTable": "core.measure.frames", "read_frame_table": "core.measure.frames",
    "Mark": "core.records.marks", "read_marks_csv": "core.measure.marks",
    "measure_points": "core.measure.measure",
    "MeasuredPoint": "core.measure.points_csv", "read_points_csv": "core.measure.points_csv",
    "write_points_csv": "core.measure.points_csv",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'core.measure' has no attribute {name!r}")
    return getattr(import_module(_EXPORTS[name]), name)
