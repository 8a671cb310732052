"""The export wizard's work without Qt: checks it shows while the user fills it in, and the export job itself
(`core.export.export_frames`), run on a snapshot of the project's export settings.
"""
from __future__ import annotations

import html
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from core.errors import GeorigInputError
from core.numbers import signed
from core.progress import Progress
from core.project import ExportSetup, Project
from core.timing.frame_times import ClipClock, parse_datetime_utc
from core.trajectory.summary import gap_threshold_s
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
        return GeorigInputError("no rig yet: set each camera's lever arm and boresight with Rig... (Survey step)")
    from core.rig import Rig, rig_problems

    try:
        rig = Rig.load(project.rig)
    except GeorigInputError as exc:
        return exc
    problems = rig_problems(rig, need_calibration=ex.undistort)
    if problems:
        return GeorigInputError("the rig is not ready: " + "; ".join(problems), project.rig)
    if project.trajectory.path is None:
        return GeorigInputError("open a GNSS trajectory in the Trajectory step first")
    try:   # the range (and a manual start) as the export reads them: said here, not after Start
        clock = ClipClock(ex.time_source, ex.time_zone, ex.start, ex.end)
        clock.window_utc()
        if clock.manual and (ex.start or ex.end):
            parse_datetime_utc(ex.start or ex.end, ex.time_zone or None, "the manual start" if ex.start
                               else "the manual end")
    except GeorigInputError as exc:
        return GeorigInputError(exc.message.replace("--start", "the start").replace("--end", "the end")
                                .replace(" or --tz", " or set the time zone"))
    if ex.crs:
        from core.geo.crs import ProjectedCRS

        try:
            ProjectedCRS(ex.crs)   # an unknown or geographic CRS: said here, not after "Ready."
        except GeorigInputError as exc:
            return exc
    if ex.output_dir is None:
        return GeorigInputError("choose an output folder")
    if not ex.output_dir.is_absolute():
        return GeorigInputError("give the output folder as a full path (a relative one would land wherever the "
                                "app was started)", ex.output_dir)
    from core.fileio.guards import FOLDER, Output, check_outputs

    inputs = [*ex.videos, project.rig, project.trajectory.path, *(c.calibration for c in rig.cameras)]
    try:   # the export's own rule (core.export.engine), checked before "Ready.": never into an input's folder
        check_outputs([p for p in inputs if p is not None], [Output(ex.output_dir, FOLDER, "the output folder")])
    except GeorigInputError as exc:
        return exc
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
        quality=ex.jpeg_quality, undistort=ex.undistort, overwrite=ex.overwrite, scheduler=ex.scheduler or None,
        still_interval_s=manual_still_interval(ex),
        max_gap_s=gap_threshold_s(trajectory_times(request.trajectory, request.gnss_time)))


def manual_still_interval(ex: ExportSetup) -> float | None:
    """The stills interval (s) when the clock is manual (kept in the project otherwise, but not used)."""
    return (ex.still_interval_s or None) if ex.time_source == "manual" else None


def run_export(request: ExportRequest, progress: Progress | None = None):
    """The export job: `core.workflows.export.run_export` on the wizard's settings; returns the `ExportResult`."""
    return run_export_workflow(export_options(request), progress).export


# --- what the pages show while the user fills them in (run as jobs; files read once per version) ------------
def _version(path: Path) -> tuple[str, int, int]:
    """(path, mtime in ns, size): a file's identity for the caches below (a new version is read again)."""
    stat = Path(path).stat()
    return str(path), stat.st_mtime_ns, stat.st_size


@lru_cache(maxsize=64)
def _probe(version: tuple[str, int, int]):
    from core.video.reader import probe

    return probe(Path(version[0]))


@lru_cache(maxsize=4)
def _trajectory_times(version: tuple[str, int, int], gnss_time: str | None) -> np.ndarray:
    from core.trajectory_input import read_trajectory

    return read_trajectory(Path(version[0]), gnss_time=gnss_time).t_utc


def probe_cached(video: Path):
    """`core.video.reader.probe`, cached by path, mtime and size. Raises `GeorigInputError` for a missing file."""
    try:
        version = _version(video)
    except OSError as exc:
        raise GeorigInputError(f"cannot read the video ({exc.strerror})", video) from None
    return _probe(version)


def trajectory_times(path: Path, gnss_time: str | None) -> np.ndarray:
    """The trajectory's epoch times (UTC POSIX s), read once per version of the file (path, mtime, size)."""
    try:
        version = _version(path)
    except OSError as exc:
        raise GeorigInputError(f"cannot read the trajectory ({exc.strerror})", path) from None
    return _trajectory_times(version, gnss_time)


def trajectory_span(path: Path, gnss_time: str | None) -> tuple[float, float]:
    """The trajectory's first and last UTC time (cached as `trajectory_times`)."""
    t = trajectory_times(path, gnss_time)
    return float(t[0]), float(t[-1])

def rig_camera_names(rig_path: Path | None) -> tuple[list[str], str]:
    if rig_path is None:
        return [], ""
    from core.rig import Rig

    try:
        return Rig.load(rig_path).names, ""
    except GeorigInputError as exc:
        return [], exc.one_line()


def describe_videos(videos: list[Path], progress: Progress | None = None) -> list[str]:
    from core.export.stills import jpeg_files

    lines = []
    for video in videos:
        if video.is_dir():  # a folder of stills (core.export.stills)
            lines.append(f"{html.escape(video.name)}/: {len(jpeg_files(video))} JPEG stills (copied as they are)")
            continue
        try:
            info = probe_cached(video)
        except GeorigInputError as exc:
            lines.append(f"<span style='color:#b00'>{html.escape(exc.one_line())}</span>")
            continue
        lines.append(f"{html.escape(video.name)}: {info.width}x{info.height} {info.codec}, {info.frame_count} frames, "
                     f"{info.duration_s:.2f} s, {info.nominal_fps:.2f} fps")
    return lines


def _utc(t: float) -> str:
    from core.timing.utc import iso_utc_ms

    return iso_utc_ms(t)


def timing_report(ex: ExportSetup, trajectory: Path | None, gnss_time: str | None,
                  progress: Progress | None = None) -> str:
    """Each clip's UTC span by the chosen time source, and whether the trajectory covers it (a job: pass a
    copy of the export settings)."""
    from core.export.planning import clip_frames
    from core.timing.frame_times import frame_times_utc

    span = None
    lines = []
    if trajectory is not None:
        try:
            span = trajectory_span(trajectory, gnss_time)
            lines.append(f"GNSS: {_utc(span[0])} to {_utc(span[1])}")
        except GeorigInputError as exc:
            lines.append(f"<span style='color:#b00'>{html.escape(exc.one_line())}</span>")
    for video in ex.videos:
        try:
            info, timing, _ = clip_frames(video, ClipClock(ex.time_source, ex.time_zone, ex.start, ex.end),
                                          manual_still_interval(ex), probe=probe_cached)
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


def frame_count_report(videos: list[Path], fps: float, progress: Progress | None = None) -> str:
    from core.export.stills import jpeg_files
    from core.video.reader import frame_indices_at_rate

    total = 0
    for video in videos:
        if video.is_dir():  # a folder of stills: each image a frame (--fps caps a faster sequence)
            total += len(jpeg_files(video))
            continue
        try:
            total += len(frame_indices_at_rate(probe_cached(video).frame_times_s, fps))
        except GeorigInputError as exc:
            return html.escape(exc.one_line())
    return f"about {total} frames at {fps:g} frames/s (before the time range and trajectory checks)"


def review_html(project: Project) -> str:
    """Everything the export will use, on one page, before it starts: clips, rig values, time, rate, outputs."""
    from core.rig import Rig

    ex = project.export
    rows = [("clips", "<br>".join(html.escape(str(v)) for v in ex.videos) or "none"),
            ("rig camera", html.escape(ex.camera or "by file name (every rig camera)")),
            ("trajectory", html.escape(str(project.trajectory.path or "none"))),
            ("time source", html.escape(ex.time_source + (f", zone {ex.time_zone}" if ex.time_zone else ""))),
            ("clock offset", "estimated per clip from its telemetry" if ex.time_offset_auto
             else f"{signed(ex.time_offset_s, 3)} s"),
            ("rate and range", html.escape(f"{ex.fps:g} frames/s, from {ex.start or 'the start'} to "
                                           f"{ex.end or 'the end'}")),
            ("CRS", html.escape(ex.crs or "the UTM zone of the trajectory")),
            ("output", html.escape(f"{ex.output_dir} (JPEG quality {ex.jpeg_quality}"
                                   f"{', undistorted' if ex.undistort else ''}"
                                   f"{', may write into a folder with files' if ex.overwrite else ''})")),
            ("runs on", html.escape(f"the Dask scheduler {ex.scheduler}" if ex.scheduler else "this computer"))]
    rig_rows = ""
    if project.rig is not None:
        try:
            rig = Rig.load(project.rig)
            rig_rows = "".join(
                f"<tr><td>{html.escape(c.name)}</td><td>{', '.join(f'{signed(v, 3)}' for v in c.lever_arm_m)}</td>"
                f"<td>{signed(c.boresight_deg['yaw'], 3)} / {signed(c.boresight_deg['pitch'], 3)} / "
                f"{signed(c.boresight_deg['roll'], 3)}</td><td>{signed(1000 * c.time_offset_s, 1)}</td>"
                f"<td>{html.escape(c.calibration.name if c.calibration else 'none')}</td></tr>" for c in rig.cameras)
        except GeorigInputError as exc:
            rig_rows = f"<tr><td colspan='5' style='color:#b00'>{html.escape(exc.one_line())}</td></tr>"
    problem = preflight(project)
    verdict = ("<p style='color:#0a8a0a'><b>Ready.</b> Next starts the export.</p>" if problem is None else
               f"<p style='color:#b00'><b>Not ready:</b> {html.escape(problem.one_line())}</p>")
    return ("<table cellspacing='0' cellpadding='3'>"
            + "".join(f"<tr><td><b>{name}</b></td><td>{value}</td></tr>" for name, value in rows)
            + "</table><p><b>Rig</b> " + html.escape(project.rig.name if project.rig else "none") + "</p>"
            "<table border='1' cellspacing='0' cellpadding='3'><tr><th>camera</th><th>lever arm x/y/z (m)</th>"
            "<th>yaw/pitch/roll (deg)</th><th>clock (ms)</th><th>calibration</th></tr>" + rig_rows + "</table>"
            + verdict)


def summary_html(result) -> str:
    """Frames written, skipped and why, expected accuracy per clip, the files."""
    reasons: dict[str, int] = {}
    for skipped in result.skipped:
        reasons[skipped.reason] = reasons.get(skipped.reason, 0) + 1
    skipped = "".join(f"<li>{n} {html.escape(r)}</li>" for r, n in sorted(reasons.items())) or "<li>none</li>"
    clips = "".join(
        f"<tr><td>{html.escape(Path(c.video).name)}</td><td>{html.escape(c.camera)}</td>"
        f"<td>{c.frames_written}</td><td>{c.frames_skipped}</td><td nowrap>{_utc(c.start_utc).replace('T', '<br>')}</td>"
        f"<td>{signed(c.time_offset_s, 3)} s &plusmn; {1000 * c.offset_sigma_s:.1f} ms ({html.escape(c.offset_method)}"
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
