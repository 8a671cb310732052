"""Finding a clicked point in the other frames of its export (core.marks), for the control-point panel.

Qt-free: the panel runs `find_in_other_frames` as a job and shows the proposals; accepting one becomes an
ordinary mark (an undoable edit), so PnP, the rig solve and measure use it like a click.
"""
from __future__ import annotations

from pathlib import Path

from core.errors import GeorigInputError
from core.progress import Progress


def find_in_other_frames(images: list[Path], calibration: Path | None, gcps: Path | None, crs: str | None,
                         gcp_datum: str, point_id: str, seed_image: str, seed_uv: tuple[float, float],
                         progress: Progress | None = None):
    """(proposals, summary line): `core.marks.records.ProposedMark`s for `point_id` in the project's other
    frames of the export the seed image belongs to, predicted from its coordinates when the GCP file has them,
    else tracked through the clip (found beside frames.csv) or between the exported frames."""
    from app.jobs.measure_job import frames_csv_for
    from core.camera import CameraModel
    from core.marks.propagate import Seed, find_videos, propagate_marks
    from core.measure import read_frame_table
    from core.pose.gcps import read_gcps

    if calibration is None:
        raise GeorigInputError("the project has no calibration")
    table = read_frame_table(frames_csv_for(images))
    camera = CameraModel.load(calibration)
    points = {}
    if gcps is not None:
        known = read_gcps(gcps, crs or table.crs, gcp_datum or None)
        if point_id in known.points:
            points = {point_id: known.points[point_id]}
    result = propagate_marks(table, camera, [Seed(seed_image, point_id, float(seed_uv[0]), float(seed_uv[1]))],
                             points, find_videos(table), progress=progress)
    for text in result.warnings:
        if progress is not None:
            progress.warn(text)
    in_project = {path.name for path in images}   # the frames the panel can show (the export may have more)
    proposals = [m for m in result.marks if m.image in in_project and m.image != Path(seed_image).name]
    return proposals, result.summary()
