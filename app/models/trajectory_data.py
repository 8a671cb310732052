"""What the trajectory panel draws, computed without Qt: the track in the projected CRS, heading and speed per
epoch (the core's centred-window heading), gaps, and the video spans over the GNSS span.

Times are UTC POSIX seconds; positions metres in the projected CRS; headings degrees clockwise from true north.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.georef.interpolate import TrajectoryInterpolator
from core.progress import Progress, ensure_progress
from core.trajectory.model import Quality, Trajectory

# Colours per fix quality (RTKLIB's Q): the colours RTKPLOT uses, so surveyors read them at a glance.
QUALITY_COLOURS = {Quality.FIX: (0, 170, 0), Quality.FLOAT: (255, 165, 0), Quality.SBAS: (200, 0, 200),
                   Quality.DGPS: (0, 120, 255), Quality.SINGLE: (220, 0, 0), Quality.PPP: (0, 170, 170),
                   Quality.ESTIMATED: (128, 128, 128)}


@dataclass
class VideoSpan:
    video: Path
    start_utc: float
    end_utc: float
    frame_times_utc: np.ndarray  # the frames the export would take (at its rate), UTC
    warnings: list[str] = field(default_factory=list)


@dataclass
class TrajectoryPlotData:
    trajectory: Trajectory
    crs_name: str
    easting: np.ndarray
    northing: np.ndarray
    heading_true_deg: np.ndarray
    speed_mps: np.ndarray
    gaps: list[tuple[float, float]]          # (start, end) UTC of intervals longer than `gap_threshold_s`
    gap_threshold_s: float                   # core.trajectory.summary.gap_threshold_s of this trajectory
    videos: list[VideoSpan]
    frame_easting: np.ndarray                # planned or exported frame positions (antenna), metres
    frame_northing: np.ndarray
    frames_label: str                        # "planned frames" or "exported frames"
    min_speed_mps: float = 0.5               # below this speed the heading is undefined (held or none)


def _sampling(t_start: float, t_end: float, fps: float) -> np.ndarray:
    step = 1.0 / fps
    return np.arange(t_start, t_end + 1e-9, step)


def video_spans(videos: list[Path], time_source: str, time_offset_s: float, fps: float,
                start: str = "", end: str = "") -> list[VideoSpan]:
    """When each video ran (UTC), by the export's time source, and the frame times the export would take."""
    from core.export.planning import clip_frames
    from core.timing.frame_times import ClipClock, frame_times_utc

    spans = []
    clock = ClipClock(time_source, None, start, end)
    for video in videos:
        info, timing, _ = clip_frames(video, clock)  # a video, or a folder of stills
        times = frame_times_utc(info, timing, time_offset_s)
        taken = times[np.searchsorted(times, _sampling(times[0], times[-1], fps)).clip(0, len(times) - 1)]
        spans.append(VideoSpan(video, float(times[0]), float(times[-1]), np.unique(taken), list(timing.warnings)))
    return spans


def plot_data(trajectory: Trajectory, videos: list[VideoSpan], crs: str = "",
              exported_frames: tuple[np.ndarray, np.ndarray] | None = None,  # camera centres, lat/lon deg
              progress: Progress | None = None) -> TrajectoryPlotData:
    progress = ensure_progress(progress)
    progress.start(3, "preparing the trajectory plots")
    from core.geo.crs import ProjectedCRS

    from core.trajectory.summary import gap_threshold_s

    threshold = gap_threshold_s(trajectory.t_utc)
    projected = ProjectedCRS.for_points(trajectory.lat, trajectory.lon, crs or None)
    interpolator = TrajectoryInterpolator(trajectory, projected, max_gap_s=threshold)
    progress.advance()
    poses = interpolator.vehicle_poses(trajectory.t_utc)
    progress.advance()
    dt = np.diff(trajectory.t_utc)
    gaps = [(float(trajectory.t_utc[i]), float(trajectory.t_utc[i + 1])) for i in np.flatnonzero(dt > threshold)]
    if exported_frames is not None:
        frame_e, frame_n = projected.to_projected(exported_frames[0], exported_frames[1])
        label = "exported frames"
    else:
        times = np.concatenate([v.frame_times_utc for v in videos]) if videos else np.zeros(0)
        if times.size:
            planned = interpolator.vehicle_poses(times)
            frame_e, frame_n = planned.position[planned.valid, 0], planned.position[planned.valid, 1]
        else:
            frame_e = frame_n = np.zeros(0)
        label = "planned frames"
    progress.advance()
    return TrajectoryPlotData(
        trajectory=trajectory, crs_name=projected.name, easting=poses.position[:, 0], northing=poses.position[:, 1],
        heading_true_deg=poses.heading_true_deg, speed_mps=poses.speed_mps, gaps=gaps, gap_threshold_s=threshold,
        min_speed_mps=interpolator.min_speed_mps, videos=videos,
        frame_easting=np.asarray(frame_e, float), frame_northing=np.asarray(frame_n, float), frames_label=label)


def load_plot_data(trajectory_path: Path, gnss_time: str | None, videos: list[Path], time_source: str,
                   time_offset_s: float, fps: float, crs: str = "", start: str = "", end: str = "",
                   exported_frames_csv: Path | None = None, progress: Progress | None = None) -> TrajectoryPlotData:
    """Read the trajectory and the videos' timing, then `plot_data` (the job the panel runs off the GUI thread)."""
    from core.trajectory_input import read_trajectory

    trajectory = read_trajectory(trajectory_path, gnss_time=gnss_time, progress=progress)
    spans = video_spans(videos, time_source, time_offset_s, fps, start, end) if videos else []
    exported = None
    if exported_frames_csv is not None and exported_frames_csv.exists():
        exported = _exported_positions(exported_frames_csv)
    return plot_data(trajectory, spans, crs, exported, progress)


def _exported_positions(frames_csv: Path) -> tuple[np.ndarray, np.ndarray]:
    """Camera centres written by an export (`frames.csv` columns lat, lon; degrees), for the plan view."""
    from core.records.frames_csv import read_frames_csv

    rows = read_frames_csv(frames_csv, required=("image", "lat", "lon"))
    return (np.array([r.lat for r in rows], dtype=float), np.array([r.lon for r in rows], dtype=float))


# --- the car's own telemetry (Tesla SEI) and the clip's clock sync against the GNSS trajectory ----------------
SYNC_PLOT_MARGIN_S = 3.0   # GNSS speed shown this far beyond the clip


@dataclass
class CarTelemetry:
    """One clip's SEI track in the panel's CRS and its clock offset against the GNSS trajectory.

    `message` is the one line to show when the clip gives no track or no sync (no SEI, encrypted, no overlap);
    then the arrays are empty and `sync` is None (or the track is there but `sync` is None: `message` says why).
    `sync` is `core.sync.offset.SyncResult`: its `profiles` hold the SEI speed at the corrected UTC."""

    video: Path
    time_source: str
    message: str = ""          # one line (the lead of the reason); `details` holds all of it
    details: str = ""
    easting: np.ndarray = field(default_factory=lambda: np.zeros(0))    # SEI track (dead-reckoned car GPS), m
    northing: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sync: object | None = None
    gnss_t_utc: np.ndarray = field(default_factory=lambda: np.zeros(0))  # GNSS speed around the clip
    gnss_speed_mps: np.ndarray = field(default_factory=lambda: np.zeros(0))


def car_telemetry(video: Path, data: TrajectoryPlotData, time_source: str = "mtime", tz: str = "",
                  start: str = "", end: str = "", progress: Progress | None = None) -> CarTelemetry:
    """The SEI track of `video` over the GNSS plan view and its clock offset (`core.sync`) against
    `data.trajectory`, from the clip's frame times by `time_source` (no offset added: the fit is the offset)."""
    from core.errors import GeorigInputError
    from core.geo.crs import ProjectedCRS
    from core.sync.offset import clip_offset
    from core.telemetry.mp4track import read_data_track
    from core.tesla.sei import read_sei
    from core.tesla.telemetry import trajectory_from_sei
    from core.timing.frame_times import ClipClock, frame_times_utc
    from core.video.reader import probe

    video = Path(video)
    out = CarTelemetry(video=video, time_source=time_source)
    clock = ClipClock(time_source, tz, start, end)
    try:  # the clip's SEI is decoded once, for its track and for the sync
        info = probe(video)
        if read_data_track(video) is not None:  # a camera's own GNSS (GPMF, CAMM): the telemetry report says it
            out.message = f"{video.name}: timed by the camera's own GNSS (no Tesla SEI): see the telemetry report"
            return out
        timing = clock.timing(info)
        sei = read_sei(video, progress)
        track = trajectory_from_sei(sei, video, timing)
    except GeorigInputError as exc:
        out.message, out.details = f"{video.name}: {_lead(_reason(exc))}", _reason(exc)
        return out
    projected = ProjectedCRS(data.crs_name)
    easting, northing = projected.to_projected(track.lat, track.lon)
    out.easting, out.northing = np.asarray(easting, float), np.asarray(northing, float)
    try:
        out.sync = clip_offset(sei, frame_times_utc(info, timing), data.trajectory, video)
    except GeorigInputError as exc:
        out.message, out.details = f"{video.name}: no clock sync: {_lead(_reason(exc))}", _reason(exc)
        return out
    t = out.sync.profiles["t_utc"]
    near = (data.trajectory.t_utc >= t.min() - SYNC_PLOT_MARGIN_S) & (data.trajectory.t_utc <= t.max() +
                                                                       SYNC_PLOT_MARGIN_S)
    out.gnss_t_utc, out.gnss_speed_mps = data.trajectory.t_utc[near], data.speed_mps[near]
    return out


def load_car_telemetry(videos: list[Path], data: TrajectoryPlotData, time_source: str = "mtime", tz: str = "",
                       start: str = "", end: str = "", progress: Progress | None = None) -> list[CarTelemetry]:
    """`car_telemetry` for every clip (the panel's job); a clip without SEI gives its one-line message."""
    progress = ensure_progress(progress)
    return [car_telemetry(v, data, time_source, tz, start, end, progress) for v in videos]


def _lead(text: str) -> str:
    """The first clause of a core message ("has no Tesla SEI telemetry: clips carry it only ..." -> its head)."""
    return text.split(": ")[0]


def _reason(exc) -> str:
    """The error's text without the path (the clip's name leads the line already)."""
    return getattr(exc, "message", None) or str(exc)


def sync_clips(trajectory_path: Path, gnss_time: str | None, videos: list[Path], time_source: str = "mtime",
               tz: str = "", start: str = "", end: str = "", crs: str = "",
               progress: Progress | None = None) -> list[CarTelemetry]:
    """Read the trajectory, then `load_car_telemetry` (the export wizard's per-clip sync check, as a job)."""
    from core.trajectory_input import read_trajectory

    from core.errors import GeorigInputError

    try:
        trajectory = read_trajectory(trajectory_path, gnss_time=gnss_time, progress=progress)
    except GeorigInputError as exc:
        return [CarTelemetry(Path(v), time_source, f"{Path(v).name}: no clock sync: the trajectory cannot be read",
                             str(exc)) for v in videos]
    return load_car_telemetry(videos, plot_data(trajectory, [], crs, None, progress), time_source, tz, start, end,
                              progress)


# --- a camera's own telemetry (GoPro GPMF, CAMM): its clock and its orientation against the track's heading ------
@dataclass
class CameraOrientation:
    """One clip's camera-telemetry report: `text` is `core.workflows.trajectory.camera_report` (the clock
    against container time and mtime, then the orientation against the trajectory's heading, or one line saying
    the clip has none). The series (UTC, degrees clockwise from true north) are empty without orientation."""

    video: Path
    text: str
    t_utc: np.ndarray = field(default_factory=lambda: np.zeros(0))
    track_heading_deg: np.ndarray = field(default_factory=lambda: np.zeros(0))
    camera_heading_deg: np.ndarray = field(default_factory=lambda: np.zeros(0))  # aligned at the median offset


def camera_orientation(clips: list[Path], trajectory: Trajectory,
                       progress: Progress | None = None) -> list[CameraOrientation]:
    """`CameraOrientation` of every clip that carries a camera-telemetry track (the panel's job); clips without
    one (a Tesla clip, a plain video, a GNSS file) are left out."""
    from core.errors import GeorigInputError
    from core.telemetry.attitude import attitude_prior, heading_series
    from core.telemetry.reader import read_camera_telemetry, telemetry_clock
    from core.video.reader import VIDEO_SUFFIXES
    from core.workflows.trajectory import camera_report

    progress = ensure_progress(progress)
    out = []
    for clip in dict.fromkeys(Path(c) for c in clips if Path(c).suffix.lower() in VIDEO_SUFFIXES):
        try:
            telemetry = read_camera_telemetry(clip)
        except GeorigInputError:
            continue
        try:
            item = CameraOrientation(clip, camera_report(clip, trajectory, require_orientation=False))
            prior = attitude_prior(telemetry)
            series = heading_series(prior, telemetry_clock(telemetry).start_utc, trajectory) if prior else None
        except GeorigInputError as exc:
            out.append(CameraOrientation(clip, f"{clip.name}: camera telemetry but no report: {_reason(exc)}"))
            continue
        if series is not None:
            item.t_utc, item.track_heading_deg = series.t_utc, series.track_heading_deg
            item.camera_heading_deg = series.camera_heading_deg
        out.append(item)
    return out
