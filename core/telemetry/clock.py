"""The `telemetry` time source: a clip's start from the GNSS time in its own telemetry (GoPro GPMF, CAMM),
with the container's creation_time and the file's mtime (Eq. 5) beside it, and a warning naming the likely
cause when either disagrees by more than `DISAGREE_S`."""
from __future__ import annotations

from core.errors import GeorigInputError
from core.numbers import signed
from core.telemetry.mp4track import read_data_track
from core.telemetry.reader import telemetry_clock, telemetry_from_track
from core.timing.frame_times import ClipTiming
from core.video.reader import VideoInfo

DISAGREE_S = 1.0
_ZONE_STEP_S = 900.0   # civil time zones are multiples of 15 minutes from UTC


def likely_cause(difference_s: float, what: str) -> str:
    """Why a clip start from `what` ("container", "mtime") is `difference_s` off the GNSS clock."""
    zones = round(difference_s / _ZONE_STEP_S)
    if zones != 0 and abs(difference_s - zones * _ZONE_STEP_S) < 60.0:
        hours = zones * _ZONE_STEP_S / 3600.0
        if what == "container":
            return f"local time written as UTC ({hours:+g} h; a GoPro habit)"
        return f"a clock or copy {hours:+g} h off (local time taken as UTC?)"
    if what == "container":
        return "the camera's clock was not set from GPS"
    return "the file was copied or edited without keeping its modification time"


def telemetry_clip_timing(info: VideoInfo, required: bool) -> ClipTiming | None:
    """The clip's timing from its telemetry's GNSS time. Without a telemetry track, or with one that has no
    fix or no time: `GeorigInputError` when `required`, else None (the caller falls back to the mtime)."""
    track = read_data_track(info.path)
    if track is None:
        if required:
            raise GeorigInputError("--time-source telemetry: has no camera telemetry track (GoPro GPMF or CAMM)",
                                   info.path)
        return None
    telemetry = telemetry_from_track(track)
    try:
        clock = telemetry_clock(telemetry)
    except GeorigInputError:
        if required:
            raise
        return None
    warnings = list(telemetry.warnings)
    others = {"mtime": info.mtime_utc - info.duration_s}
    if info.creation_time is not None:
        others["container"] = info.creation_time.timestamp()
    for what, start in others.items():
        difference = start - clock.start_utc
        if abs(difference) > DISAGREE_S:
            label = "container creation_time" if what == "container" else "file time (mtime - duration, Eq. 5)"
            warnings.append(f"{info.path}: the {label} is {signed(difference, 1)} s off the {telemetry.name} GPS clock "
                            f"(likely {likely_cause(difference, what)}); frames are timed by the GPS clock")
    return ClipTiming(start_utc=clock.start_utc, source="telemetry", warnings=warnings, sigma_s=clock.sigma_s,
                      others=others)
