"""`calibrate`: intrinsic calibration from checkerboard images, folders or videos (or a data sheet), written as
the calibration JSON and, on request, OpenCV / COLMAP / Metashape files and previews.

`run_calibrate` is the one function behind `georig calibrate` and the app's calibration job; the app passes
`output=None` (it saves when the user asks) and keeps `CalibrateResult.calibration` to re-solve from. The files
are read by `core.calibration.sources.calibrate`, the computation is `core.calibration.pipeline.calibrate_frames`.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from core.calibration.defaults import DEFAULT_MAX_VIEWS, DEFAULT_VIDEO_SAMPLE_FPS
from core.progress import CancelToken, Progress
from core.workflows.base import WorkflowResult, progress_for


@dataclass(frozen=True)
class CalibrateOptions:
    sources: tuple = ()                     # images, folders, videos
    output: Path | None = Path("calibration.json")  # None: nothing written (the app saves on request)
    board: tuple[int, int] | None = None    # inner corners (cols, rows)
    square: float | None = None             # square size, m
    model: str = "pinhole"                  # pinhole, fisheye or auto
    preview: Path | None = None             # undistorted previews and the coverage map
    export_opencv: Path | None = None
    export_colmap: Path | None = None
    export_metashape: Path | None = None
    max_views: int = DEFAULT_MAX_VIEWS      # views kept by diversity selection for the final solve
    sample_fps: float = DEFAULT_VIDEO_SAMPLE_FPS  # candidate frames per second of video; 0: every frame
    spec_sheet: tuple | None = None         # (focal_mm, sensor_w_mm, sensor_h_mm, width_px, height_px)


@dataclass
class CalibrateResult(WorkflowResult):
    calibration: object = None              # `core.calibration.pipeline.CalibrationResult` (None: spec sheet)
    document: dict | None = None            # the spec-sheet calibration document


def run_calibrate(options: CalibrateOptions, progress: Progress | None = None,
                  cancel: CancelToken | None = None) -> CalibrateResult:
    from core.calibration import calibrate
    from core.calibration import formats
    from core.errors import GeorigInputError
    from core.fileio import written_together

    if options.spec_sheet is not None:
        return _run_spec_sheet(options)
    if not options.sources or options.board is None or options.square is None:
        raise GeorigInputError("give images, folders or videos with --board COLSxROWS and --square METRES "
                               "(or --spec-sheet for a camera without calibration images)")
    if options.max_views < 3:
        raise GeorigInputError(f"--max-views {options.max_views}: at least 3")
    progress = progress_for(progress, cancel)
    result = calibrate(list(options.sources), options.board, options.square, model=options.model,
                       progress=progress, max_views=options.max_views, sample_fps=options.sample_fps or None)
    with written_together():  # the calibration, its copies and previews: all or none
        if options.output is not None:
            formats.write_calibration_json(options.output, result.to_document())
        if options.export_opencv:
            formats.write_opencv_yaml(options.export_opencv, result.camera, result.rmse_px)
        if options.export_colmap:
            formats.write_colmap_cameras(options.export_colmap, result.camera)
        if options.export_metashape:
            formats.write_metashape_xml(options.export_metashape, result.camera)
        if options.preview:
            from core.calibration.preview import write_previews

            write_previews(options.preview, result, progress=progress)
    lines = report_lines(result)
    found, used = result.n_found, result.n_used
    n_tracked = sum(d.tracked and d.found for d in result.detections)
    tracked = f" ({n_tracked} followed from the frames before)" if n_tracked else ""
    rejected = sum(v.status in ("rejected", "dropped") for v in result.views)
    cv = "n/a" if result.cross_validation_px is None else f"{result.cross_validation_px:.2f} px"
    line = (f"calibrated {result.model} {result.image_size[0]}x{result.image_size[1]}: {len(result.views)} frames, "
            f"{found} boards found{tracked}, {used} used, {rejected} rejected; RMSE {result.rmse_px:.3f} px, coverage "
            f"{result.coverage_percent:.0f} %, cross-validation {cv}; verdict {result.verdict.upper()}"
            + (f" -> {options.output}" if options.output is not None else ""))
    return CalibrateResult(lines=lines, summary=line, warnings=list(progress.warnings), calibration=result)


def _run_spec_sheet(options: CalibrateOptions) -> CalibrateResult:
    from core.calibration import formats
    from core.calibration.specsheet import spec_sheet_document
    from core.camera.model import CameraModel
    from core.errors import GeorigInputError
    from core.fileio import written_together

    if options.sources:
        raise GeorigInputError("--spec-sheet takes no images: it is for a camera without calibration images")
    focal, sensor_w, sensor_h, width, height = options.spec_sheet
    document = spec_sheet_document(focal, (sensor_w, sensor_h), (int(width), int(height)))
    camera = CameraModel.from_dict(document)
    with written_together():
        formats.write_calibration_json(options.output, document)
        if options.export_opencv:
            formats.write_opencv_yaml(options.export_opencv, camera)
        if options.export_colmap:
            formats.write_colmap_cameras(options.export_colmap, camera)
        if options.export_metashape:
            formats.write_metashape_xml(options.export_metashape, camera)
    line = (f"spec-sheet pinhole {camera.image_size[0]}x{camera.image_size[1]}: fx {camera.fx:.1f} px, "
            f"fy {camera.fy:.1f} px, no distortion; verdict {document['verdict'].upper()} -> {options.output}")
    return CalibrateResult(lines=[f"warning    {document['health'][0]['message']}"], summary=line, document=document)


def report_lines(result) -> list[str]:
    """The calibration's report: model, every parameter with its 1-sigma and why it is free or held, the stated
    projection 1-sigma and its sources, where to hold the board next, rejections, worst views, health."""
    from core.calibration.relocation import why_as_detected

    lines = []
    lines.append(f"model      {result.model}" + (f" ({result.model_reason})" if result.model_reason else ""))
    for p in result.parameters:  # value, 1-sigma, and why free or held (core.calibration.solve.parameter_report)
        sigma = f"+- {p['std']:.4g}" if p["free"] else "held"
        lines.append(f"{p['name']:<10} {p['value']:12.6g} {sigma:<12} {p['reason']}")
    if result.uncertainty_px is not None:
        u = result.uncertainty
        halves = (f", views left out {sum(u['split_px']) / len(u['split_px']):.3f} +- {u['split_spread_px']:.3f} px"
                  if u.get("split_px") else "")
        near = u.get("at_board_distance")
        near = f"; at the boards' distance {near['distance_m']:.2f} m: {near['rms_px']:.3f} px" if near else ""
        lines.append(f"1-sigma    projection {result.uncertainty_px:.3f} px (RMS where the views put data; "
                     f"covariance {u['covariance_px']:.3f} px{halves}{near})")
    r = result.relocation
    if r.get("median_move_px") is not None:
        lines.append(f"corners    located again in the lens's tangent planes in {r['views']} views (median move "
                     f"{r['median_move_px']:.3f} px): the detector's outward bias through the lens, "
                     f"{r['detector_outward_px']:+.3f} px on average, removed")
    elif r.get("video_check") and not r["video_check"]["relocated"]:
        lines.append(f"corners    as detected: {why_as_detected(r['video_check'])}")
    if result.coverage.get("next_views"):
        lines.append("next views " + "; ".join(result.coverage["next_views"]))
    counts = result.rejection_counts()
    if counts:
        lines.append("rejected   " + "; ".join(f"{n} {reason}" for reason, n in sorted(counts.items())))
    if result.solution.dropped_corners:
        lines.append(f"robust     {len(result.solution.dropped_corners)} outlier corners dropped (listed in the JSON)")
    not_selected = sum(v.status == "not selected" for v in result.views)
    if not_selected:
        lines.append(f"selection  {not_selected} similar views left out by diversity selection")
    worst = sorted((v for v in result.views if v.status == "used"), key=lambda v: -v.rmse_px)[:3]
    if worst:
        lines.append("worst      " + ", ".join(f"{v.label} {v.rmse_px:.2f} px" for v in worst))
    for issue in result.health:
        lines.append(f"{issue['severity']:<10} {issue['code']}: {issue['message']}")
    return lines
