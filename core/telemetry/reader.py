"""A camera's own telemetry (GoPro GPMF, CAMM) as one `CameraTelemetry`: GNSS samples on the video timeline,
the camera's clock from the GNSS time, IMU and orientation samples; and its GNSS as a `Trajectory`.

Honest accuracy, stated once here:
- Horizontal 1-sigma: CAMM type 6 states it (`horizontal_accuracy`, m) and it is used as is. GPMF gives a DOP
  only (GPSP / 100, or GPS9's): `sigma_h = DOP * UERE_SIGMA_M`, the textbook model with the 1-sigma range
  error of an uncorrected single-frequency receiver; `sigma_v = VERTICAL_FACTOR * sigma_h` (vertical DOP is
  typically 1.5 times the horizontal). CAMM type 5 (min GPS) gives no accuracy: NaN.
- Fix: samples without a fix (GPSF / fix type 0, or lat = lon = 0) are dropped; a 2D fix keeps its position
  but no height (NaN). Quality is `Quality.SINGLE` (an autonomous fix) for every epoch.
- Heights: GPMF GPS5/GPS9 and CAMM altitudes are taken as WGS84 ellipsoidal (the specs say so); a GPMF stream
  marked `GPSA MSLV` holds heights above mean sea level and is read as is, with a warning (no geoid here).
- Time: each epoch is `clock.start_utc + t_video` (see `TelemetryClock`): the samples' own PTS on the video
  timeline, placed in UTC by the GNSS time they carry, so frames and epochs share one clock.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.errors import GeorigInputError
from core.progress import Progress
from core.telemetry import CAMM_FORMAT, GPMF_FORMAT
from core.telemetry.mp4track import CAMM_KIND, GPMF_KIND, DataTrack, read_data_track
from core.timing.gpstime import GPS_EPOCH_UTC, utc_from_gpst
from core.trajectory.model import Quality, Trajectory

UERE_SIGMA_M = 3.0
VERTICAL_FACTOR = 1.5
CAMERA_DVID = 1  # GPMF: device 1 is the camera, others are connected sensors
KIND_NAMES = {GPMF_KIND: "GoPro GPMF", CAMM_KIND: "CAMM"}


@dataclass
class CameraGnss:
    """GNSS samples (all of them, fixed or not) on the video timeline."""

    t_video_s: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    height: np.ndarray        # m, NaN where unknown
    speed_mps: np.ndarray     # horizontal, NaN where the data has none
    fix: np.ndarray           # 0 none, 2 2D, 3 3D; 3 where the format gives none (CAMM type 5)
    sigma_h: np.ndarray
    sigma_v: np.ndarray
    utc: np.ndarray           # the sample's GNSS time as UTC POSIX seconds where it has one, else NaN
    utc_resolution_s: float   # how closely a GNSS time is tied to its sample's PTS (see TelemetryClock)

    @property
    def has_fix(self) -> np.ndarray:
        return (self.fix >= 2) & np.isfinite(self.lat) & np.isfinite(self.lon) & \
            ~((self.lat == 0.0) & (self.lon == 0.0))


@dataclass
class TelemetryClock:
    """The camera's clock: `start_utc` is the UTC of t_video = 0, the median of (GNSS time - PTS) over the
    fixed samples that carry a time. `sigma_s` (1-sigma) combines the scatter of those differences (over
    sqrt of their count) with how closely a GNSS time is tied to a sample: GPS9 and CAMM time every sample
    (1 ms), GPS5's GPSU times a payload's first sample only to within one GPS sample interval (uniform)."""

    start_utc: float
    sigma_s: float
    samples: int
    scatter_s: float


@dataclass
class CameraTelemetry:
    path: Path
    kind: str                                  # GPMF_KIND or CAMM_KIND
    device: str                                # GPMF DVNM of the GNSS device, CAMM: ""
    gnss: CameraGnss | None
    imu: dict[str, tuple[np.ndarray, np.ndarray]]  # ACCL, GYRO, CORI, GRAV (GPMF); acceleration, gyro, angle_axis, ...
    track_span_s: tuple[float, float]           # first sample start .. last sample end, video timeline
    warnings: list[str] = field(default_factory=list)

    @property
    def name(self) -> str:
        return KIND_NAMES[self.kind]

    @property
    def format(self) -> str:
        return GPMF_FORMAT if self.kind == GPMF_KIND else CAMM_FORMAT


def _report_damaged(track: DataTrack, damaged: list[int], unit: str, warnings: list[str]) -> None:
    """All samples damaged: `GeorigInputError`; some: a warning."""
    if not damaged:
        return
    total, name = len(track.payloads), KIND_NAMES[track.kind]
    if len(damaged) == total:
        raise GeorigInputError(f"the {name} telemetry is damaged: none of its {total} {unit}s parses", track.path)
    warnings.append(f"{track.path}: {len(damaged)} of {total} {name} {unit}s are damaged and skipped (first: "
                    f"{unit} {damaged[0]})")


def _gpmf(track: DataTrack, warnings: list[str]) -> tuple[str, CameraGnss | None, dict]:
    from core.telemetry.gpmf import parse_payloads

    parsed = parse_payloads(track.t_s, track.duration_s, track.payloads)
    _report_damaged(track, parsed.damaged_payloads, "payload", warnings)
    g = parsed.gnss
    if g is not None and parsed.gnss_device_id != CAMERA_DVID:
        warnings.append(f"{track.path}: the GPS comes from the GPMF device {parsed.gnss_device!r} (DVID "
                        f"{parsed.gnss_device_id}), not the camera (DVID {CAMERA_DVID})")
    if g is None:
        return parsed.gnss_device, None, parsed.imu
    if g.altitude_msl:
        warnings.append(f"{track.path}: GPMF altitudes are above mean sea level (GPSA MSLV), not the WGS84 "
                        "ellipsoid: heights are off by the local geoid height (up to +-100 m)")
    sigma_h = g.dop * UERE_SIGMA_M
    interval = float(np.median(np.diff(g.t_video_s))) if len(g.t_video_s) > 1 else 1.0
    gnss = CameraGnss(t_video_s=g.t_video_s, lat=g.lat, lon=g.lon, height=np.where(g.fix >= 3, g.alt, np.nan),
                      speed_mps=g.speed_2d_mps, fix=np.nan_to_num(g.fix, nan=3.0).astype(np.int64),
                      sigma_h=sigma_h, sigma_v=sigma_h * VERTICAL_FACTOR, utc=g.utc,
                      utc_resolution_s=0.001 if g.key == "GPS9" else interval)
    return parsed.gnss_device, gnss, parsed.imu


def _camm(track: DataTrack, warnings: list[str]) -> tuple[str, CameraGnss | None, dict]:
    from core.telemetry.camm import parse_samples

    parsed = parse_samples(track.t_s, track.payloads)
    _report_damaged(track, parsed.damaged, "sample", warnings)
    imu = {k: v for k, v in parsed.records.items() if k not in ("gps", "min_gps")}
    if "gps" in parsed.records:
        t, v = parsed.records["gps"]
        fix = v[:, 1].astype(np.int64)
        gps_time = v[:, 0]
        utc = np.where(gps_time > 0, utc_from_gpst(GPS_EPOCH_UTC + gps_time), np.nan)
        gnss = CameraGnss(t_video_s=t, lat=v[:, 2], lon=v[:, 3], height=np.where(fix >= 3, v[:, 4], np.nan),
                          speed_mps=np.hypot(v[:, 7], v[:, 8]), fix=fix,
                          sigma_h=np.where(v[:, 5] > 0, v[:, 5], np.nan),
                          sigma_v=np.where(v[:, 6] > 0, v[:, 6], np.nan), utc=utc, utc_resolution_s=0.001)
    elif "min_gps" in parsed.records:
        t, v = parsed.records["min_gps"]
        n = len(t)
        gnss = CameraGnss(t_video_s=t, lat=v[:, 0], lon=v[:, 1], height=v[:, 2], speed_mps=np.full(n, np.nan),
                          fix=np.full(n, 3), sigma_h=np.full(n, np.nan), sigma_v=np.full(n, np.nan),
                          utc=np.full(n, np.nan), utc_resolution_s=float("nan"))
    else:
        gnss = None
    return "", gnss, imu


def read_camera_telemetry(path: str | Path) -> CameraTelemetry:
    """The GPMF or CAMM telemetry of a video. `GeorigInputError` when the file has none or it is damaged."""
    path = Path(path)
    track = read_data_track(path)
    if track is None:
        raise GeorigInputError("has no camera telemetry track (GoPro GPMF 'gpmd' or CAMM 'camm')", path)
    return telemetry_from_track(track)


def telemetry_from_track(track: DataTrack) -> CameraTelemetry:
    path = track.path
    warnings: list[str] = []
    device, gnss, imu = (_gpmf if track.kind == GPMF_KIND else _camm)(track, warnings)
    span = (float(track.t_s[0]), float(track.t_s[-1] + track.duration_s[-1]))
    return CameraTelemetry(path=path, kind=track.kind, device=device, gnss=gnss, imu=imu, track_span_s=span,
                           warnings=warnings)


def require_fixes(telemetry: CameraTelemetry) -> CameraGnss:
    """The GNSS samples of a telemetry that has fixes; `GeorigInputError` naming what is missing otherwise."""
    gnss = telemetry.gnss
    if gnss is None or len(gnss.t_video_s) == 0:
        raise GeorigInputError(f"the {telemetry.name} telemetry has no GPS samples (the camera's GPS was off)",
                               telemetry.path)
    if not gnss.has_fix.any():
        raise GeorigInputError(f"the {telemetry.name} telemetry has {len(gnss.t_video_s)} GPS samples but no fix "
                               "on any (the camera had no satellite lock)", telemetry.path)
    return gnss


def telemetry_clock(telemetry: CameraTelemetry) -> TelemetryClock:
    """The camera's clock from its GNSS time (see `TelemetryClock`). `GeorigInputError` without one."""
    gnss = require_fixes(telemetry)
    timed = gnss.has_fix & np.isfinite(gnss.utc)
    if not timed.any():
        raise GeorigInputError(f"the {telemetry.name} telemetry has GPS fixes but no GPS time (no GPSU, GPS9 or "
                               "CAMM type 6 time): use --time-source mtime, container or manual", telemetry.path)
    differences = gnss.utc[timed] - gnss.t_video_s[timed]
    start = float(np.median(differences))
    scatter = float(1.4826 * np.median(np.abs(differences - start)))
    n = int(timed.sum())
    sigma = float(np.hypot(scatter / np.sqrt(n), gnss.utc_resolution_s / np.sqrt(12.0)))
    return TelemetryClock(start_utc=start, sigma_s=sigma, samples=n, scatter_s=scatter)


def check_track_matches_video(telemetry: CameraTelemetry, video_duration_s: float) -> str | None:
    """A warning when the telemetry track does not span the video (telemetry from another recording or
    device remuxed into this file), else None."""
    t0, t1 = telemetry.track_span_s
    if t0 > 2.0 or abs(t1 - video_duration_s) > max(2.0, 0.1 * video_duration_s):
        return (f"{telemetry.path}: the {telemetry.name} track spans {t0:.1f} .. {t1:.1f} s, the video 0 .. "
                f"{video_duration_s:.1f} s: is the telemetry from another recording or device?")
    return None


def read_telemetry_trajectory(path: str | Path) -> Trajectory:
    """The camera's own GNSS track of a video (`trajectory_from_telemetry`)."""
    return trajectory_from_telemetry(read_camera_telemetry(path))


def trajectory_from_telemetry(telemetry: CameraTelemetry) -> Trajectory:
    """The camera's own GNSS track: one epoch per fixed sample, timed on the camera's GNSS clock (module
    docstring). `extra`: `t_video_s`, `speed_mps`, `fix`."""
    from core.video.reader import probe

    gnss = require_fixes(telemetry)
    clock = telemetry_clock(telemetry)
    info = probe(telemetry.path)
    warnings = list(telemetry.warnings)
    mismatch = check_track_matches_video(telemetry, info.duration_s)
    if mismatch:
        warnings.append(mismatch)
    keep = gnss.has_fix
    dropped = int((~keep).sum())
    if dropped:
        warnings.append(f"{telemetry.path}: {dropped} of {len(keep)} GPS samples without a fix dropped")
    n = int(keep.sum())
    t_video = gnss.t_video_s[keep]
    warnings.append(f"{telemetry.path}: the camera's own GPS ({telemetry.name}"
                    + (f", {telemetry.device}" if telemetry.device else "") + f"): times from its GPS clock "
                    f"(start +-{clock.sigma_s * 1000:.0f} ms), 1-sigma from "
                    + ("its stated accuracy" if telemetry.kind == CAMM_KIND else
                       f"DOP x {UERE_SIGMA_M:.0f} m"))
    return Trajectory(t_utc=clock.start_utc + t_video, lat=gnss.lat[keep], lon=gnss.lon[keep],
                      height=gnss.height[keep], quality=np.full(n, int(Quality.SINGLE)), sigma_h=gnss.sigma_h[keep],
                      sigma_v=gnss.sigma_v[keep], source=telemetry.path, format=telemetry.format, time_scale="UTC",
                      warnings=warnings, extra={"t_video_s": t_video, "speed_mps": gnss.speed_mps[keep],
                                                "fix": gnss.fix[keep]})


def camera_telemetry_trajectory(path: str | Path, progress: Progress | None = None) -> Trajectory | None:
    """`trajectory_from_telemetry` for a video with a GPMF or CAMM track; None for one without (a Tesla clip)
    or that FFmpeg cannot open (the next reader names the problem)."""
    try:
        track = read_data_track(path)
    except GeorigInputError:
        return None
    if track is None:
        return None
    if progress is not None:
        progress.start(1, f"reading {KIND_NAMES[track.kind]} telemetry")
    return trajectory_from_telemetry(telemetry_from_track(track))
