"""The export wizard's work without Qt: checks it shows while the user fills it in, and the export job itself
(`core.export.export_frames`), run on a snapshot of the project's export settings.
"""
from __future__ import annotations

import html
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from core.errors import GeorigInputError
from core.progress import Progress
from core.project import ExportSetup, Project
from core.timing.frame_times import ClipClock
from core.workflows.export import ExportOptions, run_export as run_export_workflow


@dataclass(frozen=True)
class ExportRequest:
    """What the worker thread needs, copied from the project on the GUI thread (the project may change meanwhile)."""

    setup: ExportSetup
    trajectory: Path
    gnss_time: str | None
    rig: Path


def request_from(project: Project) -> ExportRequest:
    problem = preflight(project)
    if problem is not None:
        raise problem
    setup = replace(project.export, videos=list(project.export.videos))
    return ExportRequest(setup, project.trajectory.path, project.trajectory.gnss_time, project.rig)


def preflight(project: Project) -> GeorigInputError | None:
    """What is missing before an export can start, as the error the user sees, or None."""
    ex = project.export
    if not ex.videos:
        return GeorigInputError("add at least one video to export")
    if project.rig is None:
        return GeorigInputError("choose the rig file (rig.json) with the camera's lever arm and boresight")
    if project.trajectory.path is None:
        return GeorigInputError("open a GNSS trajectory in the Trajectory step first")
    if ex.output_dir is None:
        return GeorigInputError("choose an output folder")
    if ex.output_dir.is_dir() and any(ex.output_dir.iterdir()) and not ex.overwrite:
        return GeorigInputError("output folder is not empty: choose another, or tick 'write into a folder that "
                                "already holds files'", ex.output_dir)
    return None


def export_options(request: ExportRequest) -> ExportOptions:
    """The export workflow's options from the wizard's settings (the same rules as `georig export`)."""
    ex = request.setup
    return ExportOptions(
        sources=tuple(str(v) for v in ex.videos), trajectory=request.trajectory, rig=request.rig,
        output=ex.output_dir, gnss_time=request.gnss_time, camera=ex.camera or None, fps=ex.fps,
        crs=ex.crs or None, time_source=ex.time_source, tz=ex.time_zone or None, start=ex.start or None,
        end=ex.end or None, time_offset_s="auto" if ex.time_offset_auto else ex.time_offset_s,
        quality=ex.jpeg_quality, undistort=ex.undistort, overwrite=ex.overwrite)


def run_export(request: ExportRequest, progress: Progress | None = None):
    """The export job: `core.workflows.export.run_export` on the wizard's settings; returns the `ExportResult`."""
    return run_export_workflow(export_options(request), progress).export


# --- what the pages show while the user fills them in ---------------------------------------------------
def rig_camera_names(rig_path: Path | None) -> tuple[list[str], str]:
    if rig_path is None:
        return [], ""
    from core.rig import Rig

    try:
        return Rig.load(rig_path).names, ""
    except GeorigInputError as exc:
        return [], exc.one_line()


def describe_videos(videos: list[Path]) -> list[str]:
    from core.video.reader import probe

    lines = []
    for video in videos:
        try:
            info = probe(video)
        except GeorigInputError as exc:
            lines.append(f"<span style='color:#b00'>{html.escape(exc.one_line())}</span>")
            continue
        lines.append(f"{html.escape(video.name)}: {info.width}x{info.height} {info.codec}, {info.frame_count} frames, "
                     f"{info.duration_s:.2f} s, {info.nominal_fps:.2f} fps")
    return lines


def _utc(t: float) -> str:
    from core.timing.utc import iso_utc_ms

    return iso_utc_ms(t)


def timing_report(project: Project) -> str:
    """Each clip's UTC span by the chosen time source, and whether the trajectory covers it."""
    from core.timing.frame_times import frame_times_utc
    from core.trajectory_input import read_trajectory
    from core.video.reader import probe

    ex = project.export
    span = None
    lines = []
    if project.trajectory.path is not None:
        try:
            t = read_trajectory(project.trajectory.path, gnss_time=project.trajectory.gnss_time).t_utc
            span = (float(t[0]), float(t[-1]))
            lines.append(f"GNSS: {_utc(span[0])} to {_utc(span[1])}")
        except GeorigInputError as exc:
            lines.append(f"<span style='color:#b00'>{html.escape(exc.one_line())}</span>")
    for video in ex.videos:
        try:
            info = probe(video)
            timing = ClipClock(ex.time_source, ex.time_zone, ex.start, ex.end).timing(info)
            times = frame_times_utc(info, timing, ex.time_offset_s)
        except GeorigInputError as exc:
            lines.append(f"<span style='color:#b00'>{html.escape(exc.one_line())}</span>")
            continue
        inside = "" if span is None else (
            " <b style='color:#0a8a0a'>inside the GNSS span</b>" if span[0] <= times[0] and times[-1] <= span[1]
            else " <b style='color:#c00'>NOT inside the GNSS span: check the time source and offset</b>")
        lines.append(f"{html.escape(video.name)}: {_utc(times[0])} to {_utc(times[-1])}{inside}")
        lines += [f"<span style='color:#b36b00'>{html.escape(w)}</span>" for w in timing.warnings]
    return "<br>".join(lines)


def frame_count_report(project: Project) -> str:
    from core.video.reader import frame_indices_at_rate, probe

    total = 0
    for video in project.export.videos:
        try:
            total += len(frame_indices_at_rate(probe(video).frame_times_s, project.export.fps))
        except GeorigInputError as exc:
            return html.escape(exc.one_line())
    return f"about {total} frames at {project.export.fps:g} frames/s (before the time range and trajectory checks)"


def summary_html(result) -> str:
    """Frames written, skipped and why, expected accuracy per clip, the files."""
    reasons: dict[str, int] = {}
    for skipped in result.skipped:
        reasons[skipped.reason] = reasons.get(skipped.reason, 0) + 1
    skipped = "".join(f"<li>{n} {html.escape(r)}</li>" for r, n in sorted(reasons.items())) or "<li>none</li>"
    clips = "".join(
        f"<tr><td>{html.escape(Path(c.video).name)}</td><td>{html.escape(c.camera)}</td>"
        f"<td>{c.frames_written}</td><td>{c.frames_skipped}</td><td>{_utc(c.start_utc)}</td>"
        f"<td>{c.time_offset_s:+.3f} s &plusmn; {1000 * c.offset_sigma_s:.1f} ms ({html.escape(c.offset_method)}"
        f"{'' if c.offset_verdict == 'given' else ', ' + html.escape(c.offset_verdict)})</td>"
        f"<td>{100 * c.expected_sigma_h_m:.1f} cm</td></tr>" for c in result.clips)
    sigma_h = np.array([r.sigma_h_m for r in result.written], dtype=float)
    sigma_text = f"{100 * np.nanmedian(sigma_h):.1f} cm (median over the frames)" if sigma_h.size and \
        np.any(np.isfinite(sigma_h)) else "unknown"
    files = ", ".join(html.escape(p.name) for p in result.files if p.suffix != ".jpg")
    warnings = "".join(f"<li>{html.escape(w)}</li>" for w in result.warnings[:10])
    guide = result.import_guide
    guide_html = (f"<p><b>Import guide</b>: <a href='{html.escape(guide.resolve().as_uri())}'>{html.escape(guide.name)}"
                  "</a>: CRS, vertical datum, accuracies and the steps for PIX4Dmatic, PIX4Dmapper, Metashape, "
                  "OpenDroneMap, OpenSfM and COLMAP</p>") if guide is not None else ""
    return (f"<h3>{result.frames_written} frames written, {len(result.skipped)} skipped</h3>"
            f"<p>Folder: <b>{html.escape(str(result.outdir))}</b><br>CRS {html.escape(result.crs)}, heights "
            f"{html.escape(result.vertical_datum)}; GNSS horizontal "
            f"1-sigma: {sigma_text}; the expected camera-centre 1-sigma, with time synchronisation, is per clip "
            f"below</p>"
            f"<table border='1' cellspacing='0' cellpadding='3'><tr><th>video</th><th>camera</th><th>written</th>"
            f"<th>skipped</th><th>start (UTC)</th><th>offset</th><th>expected 1-sigma (h)</th></tr>{clips}</table>"
            f"{guide_html}<p><b>Skipped</b></p><ul>{skipped}</ul><p><b>Sidecars</b>: {files}</p>"
            + (f"<p><b>Warnings</b></p><ul>{warnings}</ul>" if warnings else ""))
