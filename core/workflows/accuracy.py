"""`accuracy`: check points (measured points against surveyed ones), or the GCPs of a PnP or a rig solve by
leave-one-out: RMSE, NSSDA 95 %, NEES, and the report files."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from core.progress import CancelToken, Progress
from core.workflows.base import WorkflowResult, progress_for


@dataclass(frozen=True)
class AccuracyOptions:
    measured: Path | None = None      # points.csv (check-point mode, with `truth`)
    truth: Path | None = None
    gcps: Path | None = None          # leave-one-out: the control points, with `marks` and `calib` or `rig`
    marks: Path | None = None
    calib: Path | None = None         # PnP leave-one-out
    rig: Path | None = None           # rig leave-one-out, with `trajectory` and `frames`
    trajectory: Path | None = None
    frames: Path | None = None
    camera: str | None = None
    fix_lever: bool = False
    gnss_time: str | None = None
    mark_sigma_px: float | None = None
    crs: str | None = None
    output: Path | None = None        # report folder
    truth_datum: str | None = None    # vertical datum of the check points' heights (None: ellipsoidal or the
                                      # file's vertical_datum column); converted before comparing
    gcp_datum: str | None = None      # leave-one-out: the same for the control points


@dataclass
class AccuracyResult(WorkflowResult):
    assessment: object = None         # `core.accuracy.assessment.Assessment`


def run_accuracy(options: AccuracyOptions, progress: Progress | None = None,
                 cancel: CancelToken | None = None) -> AccuracyResult:
    progress = progress_for(progress, cancel)
    from core.accuracy import assess, read_checkpoints_csv, write_report
    from core.errors import GeorigInputError
    from core.measure import read_points_csv

    if options.gcps and options.rig:
        if not (options.marks and options.trajectory and options.frames):
            raise GeorigInputError("the rig leave-one-out needs --rig, --trajectory, --frames, --gcps and --marks")
        from core.accuracy.leave_one_out import rig_leave_one_out
        from core.pose.gcps import read_gcps
        from core.records.marks import group_by_image, read_marks
        from core.rig import Rig
        from core.trajectory_input import read_trajectory

        gcps = read_gcps(options.gcps, crs=options.crs, height_datum=options.gcp_datum)
        trajectory = read_trajectory(options.trajectory, gnss_time=options.gnss_time, progress=progress)
        points, truth = rig_leave_one_out(Rig.load(options.rig), trajectory, options.frames, gcps,
                                          group_by_image(read_marks(options.marks)), options.crs, options.camera,
                                          options.fix_lever, options.mark_sigma_px, progress)
        result, mode = assess(points, truth), " (rig leave-one-out)"
    elif options.gcps:
        if not (options.marks and options.calib):
            raise GeorigInputError("leave-one-out needs --gcps, --marks and --calib")
        from core.accuracy.leave_one_out import pnp_leave_one_out
        from core.camera import CameraModel
        from core.pose.gcps import read_gcps
        from core.records.marks import group_by_image, read_marks

        gcps = read_gcps(options.gcps, crs=options.crs, height_datum=options.gcp_datum)
        points, truth = pnp_leave_one_out(CameraModel.load(options.calib), gcps.points,
                                          group_by_image(read_marks(options.marks)), gcps.crs, options.mark_sigma_px,
                                          progress)
        result, mode = assess(points, truth), " (PnP leave-one-out)"
    else:
        if not (options.measured and options.truth):
            raise GeorigInputError("give --measured POINTS.csv and --truth CHECKPOINTS.csv (or --gcps, --marks and "
                                   "--calib for the PnP leave-one-out)")
        points = read_points_csv(options.measured)
        names = {p.crs for p in points if p.crs}
        if len(names) > 1:
            raise GeorigInputError(f"points in several CRSs ({', '.join(sorted(names))})", options.measured)
        crs = options.crs or (names.pop() if names else None)
        if crs is None:
            raise GeorigInputError("POINTS.csv names no CRS: give --crs", options.measured)
        result, mode = assess(points, read_checkpoints_csv(options.truth, crs, options.truth_datum)), ""
    lines = list(result.statements())
    s = result.stats
    lines.append(f"RMSE E {s['E'].rmse:.3f}  N {s['N'].rmse:.3f}  U {s['U'].rmse:.3f}  2D {s['2D'].rmse:.3f}  "
                 f"3D {s['3D'].rmse:.3f} m; 3D range {result.range_3d[0]:.3f} - {result.range_3d[1]:.3f} m")
    if result.nees.n:
        lines.append(f"NEES mean {result.nees.mean:.2f} over {result.nees.n} points (95 % interval "
                     f"{result.nees.interval[0]:.2f}-{result.nees.interval[1]:.2f}): {result.nees.verdict}")
    where = ""
    if options.output:
        paths = write_report(result, options.output, title=f"GCP accuracy{mode}" if mode else "Check-point accuracy")
        where = f" -> {paths['html']}"
    line = (f"accuracy{mode}: {result.n} check point(s), horizontal 95 % {result.horizontal_95:.3f} m, vertical "
            f"95 % {result.vertical_95:.3f} m, NEES {result.nees.verdict}{where}")
    return AccuracyResult(lines=lines, summary=line, warnings=list(progress.warnings), assessment=result)
