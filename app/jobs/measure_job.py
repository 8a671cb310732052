"""Measuring the marked control points from the georeferenced frames (core.measure), for the accuracy tab.

The marked images are frames of an export, so their poses come from its `frames.csv` (the camera centres and
attitudes the export wrote), not from PnP: the measured points are then an independent check of the export
against the surveyed coordinates.
"""
from __future__ import annotations

from pathlib import Path

from core.errors import GeorigInputError
from core.progress import Progress
from core.project import Mark


def frames_csv_for(images: list[Path]) -> Path:
    """The `frames.csv` of the export the marked images come from (beside them)."""
    folders = {p.parent for p in images}
    for folder in sorted(folders):
        if (folder / "frames.csv").is_file():
            return folder / "frames.csv"
    raise GeorigInputError("the marked images are not frames of an export (no frames.csv beside them): "
                           "export the frames first, then mark them")


def measure_marked_points(images: list[Path], calibration: Path, marks: list[Mark], out_csv: Path,
                          progress: Progress | None = None) -> Path:
    """Intersect the rays of every marked point (two or more frames) and write POINTS.csv to `out_csv`
    (`core.workflows.measure`, as `georig measure` with a stated mark sigma of DEFAULT_SIGMA_MARK_PX)."""
    from core.fileio.guards import Output, check_outputs
    from core.measure.defaults import DEFAULT_SIGMA_MARK_PX
    from core.workflows.measure import MeasureOptions, run_measure

    if not marks:
        raise GeorigInputError("no marks to measure: click control points in the frames first")
    frames_csv = frames_csv_for(images)
    check_outputs([frames_csv, calibration, *images], [Output(Path(out_csv), label="the points file")])
    options = MeasureOptions(frames=frames_csv, calib=(str(calibration),), marks=tuple(marks),
                             output=out_csv, mark_sigma_px=DEFAULT_SIGMA_MARK_PX)
    return run_measure(options, progress).output
