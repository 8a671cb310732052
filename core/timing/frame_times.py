"""UTC time of every video frame: the paper's Eq. 5 and the explicit alternatives (CONVENTIONS.md, "Time").

`t_frame(i) = t_start + t_video(i) + offset`, with `t_video(i)` the frame's PTS (variable frame rate safe) and
`t_start` from one of:

- `mtime` (default, the paper's Eq. 5): the file's modification time is the end of recording, so
  `t_start = mtime - duration`, `duration` being the end of the last frame;
- `filename`: a TeslaCam name `YYYY-MM-DD_HH-MM-SS-front.mp4` is the start in local time (needs a time zone);
- `container`: the container's `creation_time` tag, read as the start of recording;
- `manual`: a start or an end the user types (ISO 8601; a naive one needs a time zone);
- `telemetry`: the GNSS time in the camera's own telemetry (GoPro GPMF, CAMM: `core.telemetry.clock`), with
  the container and mtime starts beside it and a warning when they disagree;
- `auto`: `telemetry` for a clip with GNSS time in its telemetry, else `mtime`.

Times are UTC POSIX seconds.
"""
from __future__ import annotations

import datetime as dt
from dataclasses import dataclass, field
from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

import numpy as np

from core.errors import GeorigInputError
from core.numbers import signed
from core.timing import TIME_SOURCES
from core.timing.filenames import parse_teslacam_name
from core.video.reader import VideoInfo

# Civil time zones are whole multiples of 15 minutes away from UTC: without a zone, a file name and an mtime
# that agree are a multiple of this apart (up to the clip length).
_ZONE_STEP_S = 900.0


@dataclass
class ClipTiming:
    """When a clip started (UTC POSIX seconds), where that came from, and what looked wrong."""

    start_utc: float
    source: str
    warnings: list[str] = field(default_factory=list)
    resolution_s: float = 0.0  # granularity of the source (whole-second names, a FAT file system's 2 s mtime)
    sigma_s: float | None = None  # a source's own 1-sigma where it states one (the telemetry clock)
    others: dict[str, float] = field(default_factory=dict)  # the start by other sources, for display

    @property
    def clock_sigma_s(self) -> float:
        """1-sigma of the start: the source's own, else from its granularity alone (uniform within one step)."""
        if self.sigma_s is not None:
            return self.sigma_s
        return self.resolution_s / np.sqrt(12.0)


def _mtime_resolution_s(mtime_utc: float) -> float:
    """0 for a file system that keeps sub-second times; 1 or 2 s for one that does not (FAT keeps 2 s steps)."""
    if mtime_utc % 1.0 != 0.0:
        return 0.0
    return 2.0 if int(mtime_utc) % 2 == 0 else 1.0


def parse_tz(tz: str | dt.tzinfo | None) -> dt.tzinfo | None:
    """'Europe/Berlin', 'UTC', '+02:00' / '-0500', or a tzinfo, to a tzinfo; None stays None."""
    if tz is None or isinstance(tz, dt.tzinfo):
        return tz
    text = str(tz).strip()
    if text.upper() in ("UTC", "Z", "GMT"):
        return dt.timezone.utc
    if text[:1] in "+-":
        digits = text[1:].replace(":", "")
        if digits.isdigit() and len(digits) in (2, 4):
            minutes = int(digits[:2]) * 60 + (int(digits[2:]) if len(digits) == 4 else 0)
            return dt.timezone(dt.timedelta(minutes=minutes if text[0] == "+" else -minutes))
    try:
        return ZoneInfo(text)
    except (ZoneInfoNotFoundError, ValueError):
        raise GeorigInputError(f"unknown time zone {text!r} (use an IANA name like America/New_York, or +HH:MM)") \
            from None


def parse_datetime_utc(value: str | dt.datetime | float, tz: str | dt.tzinfo | None = None,
                       what: str = "time") -> float:
    """An ISO 8601 time (or datetime, or POSIX seconds) to UTC POSIX seconds; a naive time needs `tz`."""
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        try:
            value = dt.datetime.fromisoformat(value.strip().replace("Z", "+00:00"))
        except ValueError:
            raise GeorigInputError(f"{what} {value!r} is not an ISO 8601 date and time") from None
    if value.tzinfo is None:
        zone = parse_tz(tz)
        if zone is None:
            raise GeorigInputError(f"{what} {value.isoformat()} has no time zone: add one (Z, +02:00) or --tz")
        value = value.replace(tzinfo=zone)
    return value.timestamp()


def clip_start_utc(info: VideoInfo, source: str = "mtime", tz: str | dt.tzinfo | None = None,
                   start: str | dt.datetime | float | None = None,
                   end: str | dt.datetime | float | None = None) -> ClipTiming:
    """The UTC start of a clip by the chosen source (module docstring). `start`/`end` serve `manual` only."""
    if source not in TIME_SOURCES:
        raise GeorigInputError(f"unknown time source {source!r} (one of {', '.join(TIME_SOURCES)})")
    if source in ("auto", "telemetry"):
        from core.telemetry.clock import telemetry_clip_timing  # the telemetry time source's registration point

        timing = telemetry_clip_timing(info, required=source == "telemetry")
        if timing is not None:
            return timing
        source = "mtime"
    warnings: list[str] = []
    resolution = 0.0
    named = parse_teslacam_name(info.path.name)
    if info.damage:
        # `info.duration_s` is then the index's (the whole recording's), so the mtime rule keeps its clock.
        warnings.append(f"{info.path}: {info.damage}; only the readable frames are used, timed from the "
                        "container's duration")
    if source == "mtime":
        start_utc = info.mtime_utc - info.duration_s
        resolution = _mtime_resolution_s(info.mtime_utc)
        if resolution:
            warnings.append(f"{info.path}: the file time has whole seconds only (a FAT32 card, or a copy that "
                            f"rounded it): frame times are uncertain by up to {resolution:.0f} s; measure the "
                            "offset (--time-offset S or auto)")
        if named is not None:
            warning = _check_mtime_against_name(info, start_utc, named[0], parse_tz(tz))
            if warning:
                warnings.append(warning)
    elif source == "filename":
        if named is None:
            raise GeorigInputError("--time-source filename needs a TeslaCam name (YYYY-MM-DD_HH-MM-SS-front.mp4)",
                                   info.path)
        zone = parse_tz(tz)
        if zone is None:
            raise GeorigInputError("a TeslaCam file name is local time: give its time zone with --tz", info.path)
        start_utc = named[0].replace(tzinfo=zone).timestamp()
        resolution = 1.0  # the name has whole seconds
    elif source == "container":
        if info.creation_time is None:
            raise GeorigInputError("has no creation_time tag; use --time-source mtime, filename or manual",
                                   info.path)
        start_utc = info.creation_time.timestamp()
    else:
        if (start is None) == (end is None):
            raise GeorigInputError("--time-source manual needs exactly one of --start or --end", info.path)
        if start is not None:
            start_utc = parse_datetime_utc(start, tz, "--start")
        else:
            start_utc = parse_datetime_utc(end, tz, "--end") - info.duration_s
    return ClipTiming(start_utc=float(start_utc), source=source, warnings=warnings, resolution_s=resolution)


@dataclass(frozen=True)
class ClipClock:
    """How the clips of one run are timed: the time source, the zone of file names and naive times, and the
    user's `start` / `end` (ISO 8601 text, a datetime or POSIX seconds; empty text counts as absent).

    The one rule for start and end, for the CLI and the app alike: with the `manual` source they time the clip,
    and exactly one of them is given (its start, or its end: start = end - duration); with any other source
    they are the window of UTC to keep (`window_utc`).
    """

    source: str = "mtime"
    tz: str | dt.tzinfo | None = None
    start: str | dt.datetime | float | None = None
    end: str | dt.datetime | float | None = None

    def __post_init__(self):
        for name in ("tz", "start", "end"):
            if getattr(self, name) == "":
                object.__setattr__(self, name, None)

    @property
    def manual(self) -> bool:
        return self.source == "manual"

    def timing(self, info: VideoInfo) -> ClipTiming:
        """The clip's start by this clock (`clip_start_utc`)."""
        if self.manual:
            return clip_start_utc(info, self.source, self.tz, self.start, self.end)
        return clip_start_utc(info, self.source, self.tz)

    def window_utc(self) -> tuple[float | None, float | None]:
        """(start, end) UTC POSIX seconds of the span to keep (None: open); always open with `manual`."""
        if self.manual:
            return None, None
        return (None if self.start is None else parse_datetime_utc(self.start, self.tz, "--start"),
                None if self.end is None else parse_datetime_utc(self.end, self.tz, "--end"))


def _check_mtime_against_name(info: VideoInfo, start_from_mtime: float, name_start_local: dt.datetime,
                              zone: dt.tzinfo | None) -> str | None:
    """A warning when the mtime and the TeslaCam name disagree by more than the clip length, else None.

    Without a zone the name's offset from UTC is unknown but a multiple of 15 minutes: the disagreement is
    measured to the nearest such multiple.
    """
    if zone is not None:
        difference = start_from_mtime - name_start_local.replace(tzinfo=zone).timestamp()
    else:
        raw = start_from_mtime - name_start_local.replace(tzinfo=dt.timezone.utc).timestamp()
        difference = raw - _ZONE_STEP_S * round(raw / _ZONE_STEP_S)
    if abs(difference) <= max(info.duration_s, 1.0):
        return None
    return (f"{info.path}: the file time (end of recording, Eq. 5) and the TeslaCam name disagree by "
            f"{signed(difference, 0)} s, more than the clip length ({info.duration_s:.0f} s): the clip was probably "
            f"copied without its modification time; use --time-source filename --tz ZONE")


def frame_times_utc(info: VideoInfo, timing: ClipTiming, offset_s: float = 0.0) -> np.ndarray:
    """UTC POSIX seconds of every frame (presentation order): start + PTS + offset (paper Eq. 5 for mtime)."""
    return timing.start_utc + np.asarray(info.frame_times_s, dtype=np.float64) + float(offset_s)


@dataclass(frozen=True)
class SyncBudget:
    """The time-synchronisation part of the error budget of one clip (1-sigma unless stated)."""

    frame_interval_s: float        # median spacing of the clip's frames
    gnss_interval_s: float         # median spacing of the trajectory epochs over the clip
    speed_mps: float               # the clip's 95th-percentile horizontal speed
    time_sigma_s: float            # timing uncertainty of a frame: the clip clock's (see sync_uncertainty)
    interpolation_error_m: float   # worst-case chord error of linear interpolation at this speed and rate
    position_sigma_m: float        # speed * time_sigma combined with the interpolation error

    def as_dict(self) -> dict:
        return {k: float(getattr(self, k)) for k in self.__dataclass_fields__}


def sync_uncertainty(frame_interval_s: float, gnss_interval_s: float, speed_mps: float,
                     clock_sigma_s: float = 0.0, lateral_accel_mps2: float = 3.0,
                     interpolation: str = "linear") -> SyncBudget:
    """The position error that timing implies (the paper's section 3.1 budget, made explicit).

    - Each exported frame is timed by its own PTS, not by its index at a nominal rate, so the frame interval adds
      no timing error of its own (the paper budgets it as a 200 ms "temporal resolution" at 5 fps). Whatever
      delay there is between exposure and PTS is the same for every frame: a clock offset, which the rig solve
      and `georig sync` measure, not a per-frame error. The frame interval is reported, not summed.
    - `clock_sigma_s`: the uncertainty of the clip's start (the time source's granularity, a sync estimate's
      sigma). A file's mtime is taken as the end of recording (Eq. 5); how far the camera wrote it from that is
      not known here and is not in this figure: measure it (`--time-offset auto`, `georig rig solve`).
    - Linear interpolation between GNSS epochs cuts the chord of a curved path: the worst case is
      a * dt_gnss^2 / 8 for a lateral acceleration a (3 m/s^2 is a brisk urban turn). A cubic spline through
      the epochs (`interpolation="spline"`) follows the curve: its error is of order dt^4 and taken as 0.
    """
    time_sigma = float(clock_sigma_s)
    chord = lateral_accel_mps2 * gnss_interval_s ** 2 / 8.0 if interpolation == "linear" else 0.0
    position = float(np.hypot(speed_mps * time_sigma, chord))
    return SyncBudget(float(frame_interval_s), float(gnss_interval_s), float(speed_mps), time_sigma,
                      float(chord), position)
