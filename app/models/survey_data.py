"""What the survey panel shows, without Qt: each clip's camera, length and UTC span by the chosen time source,
whether the trajectory covers it, and the time source the clips' clocks suggest (`core.project.survey`).

Run as a job: it probes every video (PyAV) and reads the trajectory once. Times are UTC POSIX seconds.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from core.errors import GeorigInputError
from core.progress import Progress, ensure_progress
from core.project.survey import SurveyClip, propose_time_source, scan_survey


# What each time source means, as the survey panel and the export wizard show it (core.timing.TIME_SOURCES).
TIME_SOURCE_TEXT = {
    "auto": "the clip's own GNSS-timed telemetry if it has some, else the file time",
    "mtime": "the file's modification time is the end of recording (the paper's Eq. 5)",
    "filename": "a TeslaCam file name is the start, in local time",
    "container": "the container's creation_time tag is the start",
    "manual": "a start or end time you type (ISO 8601, UTC)",
    "telemetry": "GNSS time in the clip's telemetry (GoPro GPMF, CAMM)",
}


@dataclass
class ClipRow:
    clip: SurveyClip
    frames: int | None = None
    duration_s: float | None = None
    size: str = ""
    start_utc: float | None = None
    end_utc: float | None = None
    covered: bool | None = None      # inside the trajectory's span (None: no trajectory or no times)
    problem: str = ""


@dataclass
class SurveyOverview:
    clips: list[SurveyClip]
    rows: list[ClipRow]
    proposed_source: str
    proposed_reason: str
    gnss_span: tuple[float, float] | None
    warnings: list[str] = field(default_factory=list)
    used_sources: set[str] = field(default_factory=set)   # what timed the clips (`auto` resolves per clip)

    def proposal_in_use(self, time_source: str) -> bool:
        """The proposed source is the chosen one, or `auto` timed every clip by it."""
        return self.proposed_source == time_source or (time_source == "auto" and
                                                       self.used_sources == {self.proposed_source})


def survey_overview(paths: list[Path], trajectory: Path | None, gnss_time: str | None, time_source: str,
                    time_zone: str, start: str, end: str, time_offset_s: float,
                    progress: Progress | None = None) -> SurveyOverview:
    """Sort the survey's files into clips (`scan_survey`: a TeslaCam drive may hold thousands), probe them, time
    them by `time_source` and compare with the trajectory's span."""
    from core.timing.frame_times import ClipClock, clip_start_utc, frame_times_utc
    from core.video.reader import probe

    progress = ensure_progress(progress)
    scan = scan_survey(paths, progress)
    clips, export_sources = scan.clips, set(scan.export_sources)
    progress.start(len(clips) + 1, "probing the clips")
    span = None
    warnings: list[str] = []
    if trajectory is not None:
        from core.trajectory.reader import read_trajectory

        try:
            t = read_trajectory(trajectory, gnss_time=gnss_time).t_utc
            span = (float(t[0]), float(t[-1]))
        except GeorigInputError as exc:
            warnings.append(exc.one_line())
    progress.advance()
    rows, infos, used = [], [], set()
    manual = time_source == "manual"
    for clip in clips:
        progress.check()
        row = ClipRow(clip)
        rows.append(row)
        stills = clip.kind != "video" and clip.path in export_sources   # a folder of JPEGs: exported as stills
        if clip.kind != "video" and not stills:
            from core.fileio.kinds import IMAGE_SUFFIXES

            row.frames = sum(1 for p in clip.path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
            row.problem = "frames to calibrate or click (an export needs a video or JPEG stills)"
            progress.advance()
            continue
        try:
            if stills:
                from core.export.planning import clip_frames

                info, timing, _ = clip_frames(clip.path, ClipClock(time_source, time_zone or None, start, end))
            else:
                info = probe(clip.path)
                infos.append(info)
                timing = clip_start_utc(info, time_source, tz=time_zone or None,
                                        start=(start or None) if manual else None,
                                        end=None if not manual or start else (end or None))
            row.frames, row.duration_s, row.size = info.frame_count, info.duration_s, f"{info.width}x{info.height}"
            times = frame_times_utc(info, timing, time_offset_s)
            row.start_utc, row.end_utc = float(times[0]), float(times[-1])
            warnings += timing.warnings
            used.add(timing.source)
            if span is not None:
                row.covered = span[0] <= row.start_utc and row.end_utc <= span[1]
        except GeorigInputError as exc:
            row.problem = exc.message
        progress.advance()
    source, reason = propose_time_source(infos, any(c.teslacam for c in clips))
    return SurveyOverview(clips, rows, source, reason, span, warnings, used)
