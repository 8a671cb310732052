"""`sync`: each clip's clock offset against a GNSS trajectory, from the clip's own telemetry: a camera's GNSS
track (GoPro GPMF, CAMM: `core.telemetry.sync.estimate_telemetry_offset`), else a Tesla clip's SEI, decoded once
(`core.tesla.sei.read_sei`) and handed to `core.sync.offset.clip_offset`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from core.numbers import signed
from core.progress import CancelToken, Progress
from core.workflows.base import WorkflowResult, progress_for

SYNC_FORMAT = "georig-sync"


@dataclass(frozen=True)
class SyncOptions:
    inputs: tuple                   # clips, or folders searched below (each TeslaCam slot+camera once)
    trajectory: Path
    gnss_time: str | None = None
    time_source: str = "mtime"      # `core.timing.frame_times.ClipClock`
    tz: str | None = None
    start: str | None = None
    end: str | None = None
    max_offset_s: float = 120.0


@dataclass
class SyncWorkflowResult(WorkflowResult):
    clips: list[dict] = field(default_factory=list)   # one entry per clip (the JSON document's "clips")

    def document(self, trajectory: str) -> dict:
        return {"format": SYNC_FORMAT, "version": 1, "trajectory": str(trajectory), "clips": self.clips}


def find_videos(inputs) -> list[Path]:
    """The clips to sync: files as given, folders searched below (each TeslaCam slot+camera once)."""
    from core.tesla.clips import find_clips

    videos = []
    for given in inputs:
        path = Path(given)
        if path.is_dir():
            clips, _duplicates, others = find_clips(path)
            videos.extend(sorted([clip.path for clip in clips] + others))
        else:
            videos.append(path)
    return videos


def run_sync(options: SyncOptions, progress: Progress | None = None,
             cancel: CancelToken | None = None) -> SyncWorkflowResult:
    from core.errors import GeorigInputError
    from core.sync.offset import clip_offset
    from core.telemetry.sync import estimate_telemetry_offset
    from core.tesla.sei import read_sei
    from core.timing.frame_times import ClipClock, frame_times_utc
    from core.timing.utc import iso_utc_ms
    from core.trajectory_input import read_trajectory
    from core.video.reader import probe

    progress = progress_for(progress, cancel)
    if not options.max_offset_s > 0:
        raise GeorigInputError(f"--max-offset must be a positive number of seconds, not {options.max_offset_s}")
    videos = find_videos(options.inputs)
    if not videos:
        raise GeorigInputError(f"no video found in {', '.join(map(str, options.inputs))}")
    clock = ClipClock(options.time_source, options.tz, options.start, options.end)
    entries, failures, lines = [], [], []
    trajectory = read_trajectory(options.trajectory, gnss_time=options.gnss_time, progress=progress)
    for video in videos:
        entry = {"video": str(video), "time_source": options.time_source}
        try:
            info = probe(video)
            timing = clock.timing(info)
            for warning in timing.warnings:
                progress.warn(warning)
            entry["start_utc"] = iso_utc_ms(timing.start_utc)
            frame_times = frame_times_utc(info, timing)
            result = estimate_telemetry_offset(info, frame_times, trajectory, options.max_offset_s)
            if result is None:  # no camera GNSS track: a Tesla clip's SEI
                result = clip_offset(read_sei(video, progress), frame_times, trajectory, video,
                                     max_offset_s=options.max_offset_s)
        except GeorigInputError as exc:
            if len(videos) == 1:
                raise
            progress.warn(exc.one_line())
            failures.append(exc)
            entries.append({**entry, "time_offset_s": None, "sigma_s": None, "method": None,
                            "error": exc.one_line()})
            continue
        for warning in result.warnings:
            progress.warn(warning)
        details = result.as_dict()
        entries.append({**entry, "time_offset_s": result.time_offset_s, "sigma_s": result.sigma_s,
                        "method": result.method, "verdict": result.verdict,
                        "speed_scale": result.speed_scale, "channels": details["channels"]})
        lines.append(result.message)
    synced = [e for e in entries if e.get("time_offset_s") is not None]
    if not synced:
        raise GeorigInputError(f"no clip could be synced ({failures[0].one_line()})")
    offsets = [e["time_offset_s"] for e in synced]
    line = (f"sync: {len(synced)} of {len(entries)} clips synced, offsets {signed(min(offsets), 3)} .. "
            f"{signed(max(offsets), 3)} s, {sum(e['verdict'] == 'constrained' for e in synced)} constrained")
    return SyncWorkflowResult(lines=lines, summary=line, warnings=list(progress.warnings), clips=entries)
