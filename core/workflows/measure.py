"""`measure`: world points from marks in georeferenced frames (ray intersection, or one ray to a plane), with
their covariance; the error model from the options, a solved rig and frames.csv's own sigmas."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from core.measure.defaults import DEFAULT_GNSS_CORRELATION_S, DEFAULT_SIGMA_ATTITUDE_DEG, DEFAULT_SIGMA_TIME_S
from core.progress import CancelToken, Progress
from core.workflows.base import WorkflowResult, progress_for


@dataclass(frozen=True)
class MeasureOptions:
    frames: Path                          # the export's frames.csv
    calib: tuple                          # one CALIB.json, or NAME=CALIB.json per rig camera
    marks: Path | tuple                   # a marks CSV, or the marks themselves (`core.records.marks.Mark`s)
    output: Path                          # POINTS.csv
    plane_height: float | None = None     # single rays: the horizontal plane h = H (m, ellipsoidal)
    ground_points: Path | None = None     # single rays: a plane fitted to the nearest of these known points
    plane_sigma: float = 0.0
    rig: Path | None = None               # a solved rig: lever-arm, boresight and clock 1-sigma
    mark_sigma_px: float | None = None    # None: estimated from the rays' consistency
    attitude_sigma_deg: float = DEFAULT_SIGMA_ATTITUDE_DEG
    time_sigma_s: float = DEFAULT_SIGMA_TIME_S
    gnss_correlation_s: float = DEFAULT_GNSS_CORRELATION_S
    common_clock: bool = False
    lever_sigma_m: float = 0.0
    boresight_sigma_deg: float = 0.0
    min_angle_deg: float | None = None


@dataclass
class MeasureResult(WorkflowResult):
    points: list = field(default_factory=list)   # `core.measure.points_csv.MeasuredPoint`s
    output: Path | None = None


def _cameras(specs):
    """One `CameraModel`, or one per rig camera from NAME=CALIB.json specs."""
    from core.camera import CameraModel
    from core.errors import GeorigInputError

    if len(specs) == 1 and "=" not in specs[0]:
        return CameraModel.load(specs[0])
    cameras = {}
    for spec in specs:
        name, sep, path = spec.partition("=")
        if not sep or not name or not path:
            raise GeorigInputError(f"--calib {spec!r}: with several calibrations write CAMERA=CALIB.json")
        cameras[name] = CameraModel.load(path)
    return cameras


def run_measure(options: MeasureOptions, progress: Progress | None = None,
                cancel: CancelToken | None = None) -> MeasureResult:
    import numpy as np

    from core.accuracy.checkpoints import read_checkpoints_csv
    from core.errors import GeorigInputError
    from core.measure import ErrorModel, measure_points, read_frame_table, read_marks_csv, write_points_csv
    from core.measure.marks import checked_marks
    from core.measure.errors import DEFAULT_SIGMA_MARK_PX, CameraCommonErrors, camera_errors_from_rig
    from core.measure.measure import DEFAULT_MIN_ANGLE_DEG
    from core.rig import Rig

    for name in ("attitude_sigma_deg", "time_sigma_s", "gnss_correlation_s", "lever_sigma_m",
                 "boresight_sigma_deg", "plane_sigma"):
        if getattr(options, name) < 0:
            raise GeorigInputError(f"--{name.replace('_', '-')} must not be negative")
    frames = read_frame_table(options.frames)
    marks_path = options.marks if isinstance(options.marks, (str, Path)) else None
    marks = read_marks_csv(marks_path) if marks_path is not None else checked_marks(list(options.marks))
    if not marks:
        raise GeorigInputError("no marks to measure: click control points in the frames first")
    cameras = _cameras(options.calib)
    if options.rig:
        common = camera_errors_from_rig(Rig.load(options.rig), options.lever_sigma_m, options.boresight_sigma_deg)
    else:
        common = {name: CameraCommonErrors(np.full(3, options.lever_sigma_m), np.full(3, options.boresight_sigma_deg))
                  for name in {f.camera for f in frames.frames}}
    if options.mark_sigma_px is not None and not options.mark_sigma_px > 0:
        raise GeorigInputError("--mark-sigma-px must be positive")
    sigma_mark = options.mark_sigma_px if options.mark_sigma_px is not None else DEFAULT_SIGMA_MARK_PX
    model = ErrorModel(sigma_mark_px=sigma_mark, sigma_attitude_deg=options.attitude_sigma_deg,
                       sigma_time_s=options.time_sigma_s, gnss_correlation_s=options.gnss_correlation_s,
                       common_clock=options.common_clock, cameras=common)
    ground = None
    if options.ground_points:
        ground = np.array([p.X for p in read_checkpoints_csv(options.ground_points, frames.crs).values()])
    progress = progress_for(progress, cancel)
    min_angle = DEFAULT_MIN_ANGLE_DEG if options.min_angle_deg is None else options.min_angle_deg
    points = measure_points(marks, frames, cameras, model, plane_height_m=options.plane_height,
                            plane_sigma_m=options.plane_sigma, ground_points=ground,
                            ground_sigma_m=options.plane_sigma, min_angle_deg=min_angle, marks_path=marks_path,
                            progress=progress, estimate_mark_noise=options.mark_sigma_px is None)
    write_points_csv(options.output, points)
    counts, lines = {}, []
    for p in points:
        counts[p.status] = counts.get(p.status, 0) + 1
    rejected = sum(len(p.rejected_images) for p in points)
    done = [p for p in points if p.has_position]
    median_sigma = float(np.median([np.sqrt(np.trace(p.cov)) for p in done])) if done else float("nan")
    states = ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
    dof = sum(p.dof for p in done if p.method == "rays")
    if dof > 0:
        # A-posteriori variance factor of the ray fits: near 1 when the mark and per-frame sigmas fit the data
        # (errors common to all rays of a point, like a clock offset, do not show here).
        factor = sum(p.chi2 for p in done if p.method == "rays") / dof
        lines.append(f"ray consistency: chi2/dof = {factor:.2f} over {dof} degrees of freedom (1 = the stated mark "
                     "and pose sigmas fit the marks)")
    from_file = [name for name, values in (("sigma_attitude_deg", [f.sigma_attitude_deg for f in frames.frames]),
                                           ("sigma_time_s", [f.sigma_time_s for f in frames.frames]))
                 if np.all(np.isfinite(values))]
    given = f"; from frames.csv: {', '.join(from_file)}" if from_file else ""
    assumed = points[0].assumptions if points else model.describe()
    line = (f"measure: {len(points)} point(s) ({states}), {rejected} mark(s) rejected, median 3D 1-sigma "
            f"{100 * median_sigma:.1f} cm; model {assumed}{given} -> {options.output}")
    return MeasureResult(lines=lines, summary=line, warnings=list(progress.warnings), points=points,
                         output=Path(options.output))
