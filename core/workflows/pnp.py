"""`pnp`: the exterior orientation of every marked image from surveyed control points (robust PnP)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from core.progress import CancelToken, Progress
from core.workflows.base import WorkflowResult, progress_for


@dataclass(frozen=True)
class PnpOptions:
    calib: Path
    gcps: Path
    marks: Path
    output: Path                    # poses.json
    crs: str | None = None          # projected CRS of the GCPs (lat/lon GCPs: default their UTM zone)
    skip_bad: bool = False          # skip images that cannot be solved instead of failing
    gcp_datum: str | None = None    # vertical datum of the GCP heights (None: ellipsoidal or the file's column)


@dataclass
class PnpResult(WorkflowResult):
    solution: object = None         # `core.pose.batch.PoseSolution`


def run_pnp(options: PnpOptions, progress: Progress | None = None, cancel: CancelToken | None = None) -> PnpResult:
    import numpy as np

    from core.camera import CameraModel
    from core.errors import GeorigInputError
    from core.pose.batch import solve_poses
    from core.pose.gcps import read_gcps
    from core.pose.poses_io import write_poses
    from core.records.marks import group_by_image, read_marks

    progress = progress_for(progress, cancel)
    camera = CameraModel.load(options.calib)
    gcps = read_gcps(options.gcps, crs=options.crs, height_datum=options.gcp_datum)
    marks = group_by_image(read_marks(options.marks))
    if gcps.crs is None:
        progress.warn("no --crs given: the poses are in the coordinates of the GCP file, CRS unknown")
    solution = solve_poses(camera, gcps, marks, progress=progress, skip_bad=options.skip_bad,
                           marks_source=options.marks)
    if not solution.images:
        reasons = "; ".join(f"{r['image']}: {r['reason']}" for r in solution.rejected[:3])
        raise GeorigInputError(f"no image could be solved ({reasons})", options.marks)
    write_poses(options.output, solution, gcps.crs, calibration=str(options.calib))
    n_blunders = sum(len(pose.outliers) for pose in solution.images)
    rmse = float(np.median([pose.rmse_px for pose in solution.images]))
    line = (f"pnp: {len(solution.images)} image(s) solved, {len(solution.rejected)} rejected, "
            f"{n_blunders} blunder(s) flagged, median RMSE {rmse:.2f} px -> {options.output}")
    return PnpResult(summary=line, warnings=list(progress.warnings), solution=solution)
