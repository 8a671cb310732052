"""The car's own track from a Tesla clip's SEI telemetry, as a low-accuracy `Trajectory`.

Honest accuracy, stated once here:
- Horizontal: the car's GNSS is a consumer single-frequency receiver; `CAR_GPS_SIGMA_M` (3 m, 1-sigma) is a
  typical open-sky figure for it. Tesla updates lat/lon about once a second and repeats the last fix on the
  frames in between (up to 14 m stale at 50 km/h). Between fixes the position is therefore carried forward
  from the last fix with the frame's own speed and heading (dead reckoning over at most a second), and each
  epoch's `sigma_h` is `hypot(CAR_GPS_SIGMA_M, DEAD_RECKONING_FRACTION * distance since the fix)`. The fix
  itself is taken as the position when it first appears: the receiver's latency (a few tenths of a second)
  is not known and not removed.
- Vertical: the SEI has no altitude. `height` is NaN and `sigma_v` NaN: consumers must not invent one.
- Quality: `Quality.ESTIMATED` on every epoch. (0, 0) means "no fix" and such frames are dropped.
- Time: each epoch is its frame's UTC time from the chosen time source (`core.timing.frame_times`); the car's
  GPS fixes carry no timestamp of their own.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from core.timing.utc import iso_utc_ms
from core.errors import GeorigInputError
from core.fileio import atomic_write_text
from core.progress import Progress
from core.tesla.sei import SeiTrack, read_sei
from core.timing.frame_times import ClipTiming, clip_start_utc
from core.trajectory.model import Quality, Trajectory
from core.video.reader import probe

CAR_GPS_SIGMA_M = 3.0
DEAD_RECKONING_FRACTION = 0.05   # odometer scale (2-3 %) and heading (2 deg) errors, per metre driven
GEAR_REVERSE = 2
TESLA_SEI_FORMAT = "tesla-sei"

# SeiMetadata field -> Trajectory.extra key (units in the key name where it has one).
EXTRA_FIELDS = {
    "vehicle_speed_mps": "speed_mps",
    "heading_deg": "heading_deg",
    "gear_state": "gear",
    "linear_acceleration_mps2_x": "accel_x_mps2",
    "linear_acceleration_mps2_y": "accel_y_mps2",
    "linear_acceleration_mps2_z": "accel_z_mps2",
    "steering_wheel_angle": "steering_wheel_angle_deg",
    "accelerator_pedal_position": "accelerator_pedal",
    "brake_applied": "brake_applied",
    "blinker_on_left": "blinker_left",
    "blinker_on_right": "blinker_right",
    "autopilot_state": "autopilot_state",
    "frame_seq_no": "frame_seq_no",
}


def clip_timing(path: str | Path, time_source: str = "auto", tz=None, start=None, end=None
                ) -> tuple[ClipTiming, np.ndarray]:
    """(timing, frame times in s from stream start) of a clip. `auto`: the container's creation time (Tesla
    writes its GPS-derived UTC start into `mvhd`) when present, else the file's modification time (Eq. 5)."""
    info = probe(path)
    source = time_source
    if source == "auto":
        source = "container" if info.creation_time is not None else "mtime"
    timing = clip_start_utc(info, source, tz=tz, start=start, end=end)
    if time_source == "auto":
        timing.warnings.append(f"{info.path}: frame times from the {source} time "
                               f"({'mvhd creation time' if source == 'container' else 'Eq. 5, end of recording'})")
    return timing, info.frame_times_s


def fix_mask(track: SeiTrack) -> np.ndarray:
    """Frames with a record and a GPS fix ((0, 0) and non-finite positions are 'no fix')."""
    lat, lon = track["latitude_deg"], track["longitude_deg"]
    return track.has_sei & np.isfinite(lat) & np.isfinite(lon) & ~((lat == 0.0) & (lon == 0.0))


def position_age_s(t_s: np.ndarray, lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
    """Seconds since the reported position last changed, per epoch (0 where it changed on this epoch)."""
    changed = np.ones(t_s.shape[0], dtype=bool)
    changed[1:] = (lat[1:] != lat[:-1]) | (lon[1:] != lon[:-1])
    last_change = np.maximum.accumulate(np.where(changed, np.arange(t_s.shape[0]), 0))
    return t_s - t_s[last_change]


def dead_reckoned(t_s: np.ndarray, lat: np.ndarray, lon: np.ndarray, speed_mps: np.ndarray,
                  heading_deg: np.ndarray, reverse: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lat, lon, metres driven since the fix) per epoch: each held fix carried forward with speed and heading.

    Integrates on the WGS84 ellipsoid (pyproj's `Geod`) from the epoch where the reported fix last changed,
    with each interval's speed (m/s) and direction (the heading, reversed in reverse gear). Epochs without a
    finite speed or heading keep the fix.
    """
    import pyproj

    changed = np.ones(t_s.shape[0], dtype=bool)
    changed[1:] = (lat[1:] != lat[:-1]) | (lon[1:] != lon[:-1])
    direction = np.radians(np.where(reverse, heading_deg + 180.0, heading_deg))
    step = np.nan_to_num(np.abs(speed_mps[:-1]) * np.diff(t_s))
    step_e = np.r_[0.0, step * np.nan_to_num(np.sin(direction[:-1]))]
    step_n = np.r_[0.0, step * np.nan_to_num(np.cos(direction[:-1]))]
    step_d = np.r_[0.0, step]
    segment = np.cumsum(changed) - 1
    starts = np.flatnonzero(changed)

    def since_fix(values):
        total = np.cumsum(values)
        return total - total[starts][segment]

    east, north, driven = since_fix(step_e), since_fix(step_n), since_fix(step_d)
    lon_out, lat_out, _ = pyproj.Geod(ellps="WGS84").fwd(lon, lat, np.degrees(np.arctan2(east, north)),
                                                          np.hypot(east, north))
    return np.asarray(lat_out), np.asarray(lon_out), driven


def read_sei_trajectory(path: str | Path, time_source: str = "auto", tz=None, start=None, end=None,
                        time_offset_s: float = 0.0, progress: Progress | None = None) -> Trajectory:
    """The car's track from a clip's SEI: one epoch per frame with a fix (module docstring for accuracy).

    Epoch times: the frame's UTC from `time_source` (`auto`, `mtime`, `filename` (needs `tz`), `container`,
    `manual` with `start`/`end`) plus `time_offset_s`. `lat`/`lon` are dead-reckoned between fixes (module
    docstring); `extra` holds, per epoch, `EXTRA_FIELDS` values plus `frame_index`, `t_video_s`,
    `position_age_s` and the fix as the car reported it (`fix_lat`, `fix_lon`).
    """
    path = Path(path)
    track = read_sei(path, progress)
    timing, _ = clip_timing(path, time_source, tz=tz, start=start, end=end)
    return trajectory_from_sei(track, path, timing, time_offset_s)


def trajectory_from_sei(track: SeiTrack, path: str | Path, timing: ClipTiming,
                        time_offset_s: float = 0.0) -> Trajectory:
    """`read_sei_trajectory` on a decoded SEI track and the clip's timing (`path` names the clip)."""
    path = Path(path)
    mask = fix_mask(track)
    if not mask.any():
        raise GeorigInputError("the SEI telemetry has no GPS fix on any frame (lat/lon all 0): "
                               "the car had no GNSS position; use a GNSS trajectory instead", path)
    t_utc = timing.start_utc + float(time_offset_s) + track.t_video_s[mask]
    fix_lat, fix_lon = track["latitude_deg"][mask], track["longitude_deg"][mask]
    age = position_age_s(t_utc, fix_lat, fix_lon)
    lat, lon, driven = dead_reckoned(t_utc, fix_lat, fix_lon, track["vehicle_speed_mps"][mask],
                                     track["heading_deg"][mask], track["gear_state"][mask] == GEAR_REVERSE)
    sigma_h = np.hypot(CAR_GPS_SIGMA_M, DEAD_RECKONING_FRACTION * driven)
    n = int(mask.sum())
    extra = {key: track[name][mask] for name, key in EXTRA_FIELDS.items()}
    extra["frame_index"] = np.flatnonzero(mask)
    extra["t_video_s"] = track.t_video_s[mask]
    extra["position_age_s"] = age
    extra["fix_lat"], extra["fix_lon"] = fix_lat, fix_lon
    warnings = list(track.warnings) + list(timing.warnings)
    warnings.append(f"{path}: car GPS from Tesla SEI: no altitude (height NaN), horizontal 1-sigma "
                    f"{CAR_GPS_SIGMA_M:.0f} m, plus {DEAD_RECKONING_FRACTION:.0%} of the distance dead-reckoned since the "
                    f"last fix")
    dropped = int(track.has_sei.sum()) - n
    if dropped:
        warnings.append(f"{path}: {dropped} frames with SEI but no GPS fix (0, 0) dropped")
    return Trajectory(t_utc=t_utc, lat=lat, lon=lon, height=np.full(n, np.nan),
                      quality=np.full(n, int(Quality.ESTIMATED)), sigma_h=sigma_h, sigma_v=np.full(n, np.nan),
                      source=path, format=TESLA_SEI_FORMAT, time_scale="UTC", warnings=warnings, extra=extra)


TELEMETRY_CSV_COLUMNS = ("utc", "frame_index", "t_video_s", "lat", "lon", "sigma_h_m", "fix_lat", "fix_lon",
                         "position_age_s", "speed_mps", "heading_deg", "gear", "accel_x_mps2", "accel_y_mps2",
                         "accel_z_mps2", "steering_wheel_angle_deg", "accelerator_pedal", "brake_applied",
                         "blinker_left", "blinker_right", "autopilot_state", "frame_seq_no")
GEAR_NAMES = {0: "P", 1: "D", 2: "R", 3: "N"}


def write_telemetry_csv(trajectory: Trajectory, path: str | Path) -> Path:
    """The car's track with all its telemetry, one row per frame (`TELEMETRY_CSV_COLUMNS`; utc ISO 8601 with
    ms and Z, gear as P/D/R/N). `trajectory` comes from `read_sei_trajectory`."""
    extra = trajectory.extra
    lines = [",".join(TELEMETRY_CSV_COLUMNS)]
    for i in range(len(trajectory)):
        row = [iso_utc_ms(trajectory.t_utc[i]), str(int(extra["frame_index"][i])),
               f"{extra['t_video_s'][i]:.6f}", f"{trajectory.lat[i]:.9f}", f"{trajectory.lon[i]:.9f}",
               f"{trajectory.sigma_h[i]:.3f}", f"{extra['fix_lat'][i]:.9f}", f"{extra['fix_lon'][i]:.9f}",
               f"{extra['position_age_s'][i]:.3f}", f"{extra['speed_mps'][i]:.3f}", f"{extra['heading_deg'][i]:.3f}",
               GEAR_NAMES.get(int(extra["gear"][i]), str(int(extra["gear"][i])))]
        row += [f"{extra[key][i]:.4f}" for key in ("accel_x_mps2", "accel_y_mps2", "accel_z_mps2",
                                                   "steering_wheel_angle_deg", "accelerator_pedal")]
        row += [str(int(extra[key][i])) for key in ("brake_applied", "blinker_left", "blinker_right",
                                                    "autopilot_state", "frame_seq_no")]
        lines.append(",".join(row))
    return atomic_write_text(path, "\n".join(lines) + "\n")
