"""Synthetic Tesla drives with known truth: a VFR clip with per-frame SEI, the car's degraded GPS, a PPK track.

For tests, the benchmark and demos. The path is one of the drive model (`core.synthetic.drive.DriveOptions`,
at the site of `core.synthetic.site`): `TESLA_DRIVE` (speed between 9 and 14 m/s, one smooth 90 degree right turn)
or `STRAIGHT_DRIVE` (12 m/s on a straight line). Its speed and heading are integrated here on the WGS84 ellipsoid
with pyproj's `Geod`, on purpose not with `core.synthetic.make_drive`'s integration in a projected CRS: the sync
under test (`core.sync`) projects the lat/lon it reads into a UTM frame and compares speeds and headings there,
so a truth built in that same frame would share its conventions (grid against true heading, the meridian
convergence, the projection's scale) and an error in them would cancel out. The car's GPS is what a real one
gives: a fix at each whole UTC second, shown from `CAR_GPS_LATENCY_S` later and held until the next, with a 1 m
bias and 1.5 m noise. The PPK trajectory is 5 Hz with 1 cm noise. Frames come at Tesla's variable frame rate
(intervals within +-20 % of 1/36 s). The clip's file time (mtime, Eq. 5) is `FILE_TIME_ERROR_S` behind the
truth, so the offset to find is `+FILE_TIME_ERROR_S`.
"""
from __future__ import annotations

import datetime as dt
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pyproj

from core.synthetic.drive import DriveOptions, video_frame_times
from core.tesla.writer import write_tesla_clip
from core.trajectory.model import Quality, Trajectory
from core.video.reader import probe

# The clip's start, in step with the clip names and the creation time the tests write (2026-05-01, 10:00 EDT).
T0_UTC = dt.datetime(2026, 5, 1, 14, 0, 0, 250000, tzinfo=dt.timezone.utc).timestamp()
FILE_TIME_ERROR_S = 0.37
CAR_GPS_LATENCY_S = 0.2
CLIP_S = 30.0
FPS = 36.0
SIZE = (160, 120)
_GEOD = pyproj.Geod(ellps="WGS84")
_STEP_S = 0.005


@dataclass
class TruthPath:
    t: np.ndarray        # UTC (s), 200 Hz
    lat: np.ndarray
    lon: np.ndarray
    speed: np.ndarray    # m/s
    heading: np.ndarray  # deg true

    def at(self, t_utc):
        t_utc = np.asarray(t_utc, dtype=np.float64)
        return (np.interp(t_utc, self.t, self.lat), np.interp(t_utc, self.t, self.lon),
                np.interp(t_utc, self.t, self.speed), np.interp(t_utc, self.t, np.unwrap(self.heading, period=360)) % 360)


TESLA_DRIVE = DriveOptions(duration_s=CLIP_S, speed_mps=11.5, speed_wave_mps=2.5, heading_deg=20.0, turn_deg=90.0,
                           turn_start_s=12.0, turn_duration_s=8.0, start_utc=T0_UTC, margin_s=20.0)
STRAIGHT_DRIVE = replace(TESLA_DRIVE, speed_mps=12.0, speed_wave_mps=0.0, turn_deg=0.0)


def truth_path(drive: DriveOptions = TESLA_DRIVE) -> TruthPath:
    """The drive's path on the WGS84 ellipsoid (module docstring), every 5 ms, from the site's origin `margin_s`
    before the clip to `margin_s` after it."""
    tau = np.arange(-drive.margin_s, drive.duration_s + drive.margin_s, _STEP_S)
    speed = drive.speed_at(tau)
    heading = drive.heading_deg + drive.heading_change_at(tau)
    lat = np.empty_like(tau)
    lon = np.empty_like(tau)
    lat[0], lon[0] = drive.site.lat_deg, drive.site.lon_deg
    mid_heading = 0.5 * (heading[1:] + heading[:-1])
    step = 0.5 * (speed[1:] + speed[:-1]) * _STEP_S
    for i in range(len(tau) - 1):
        lon[i + 1], lat[i + 1], _ = _GEOD.fwd(lon[i], lat[i], mid_heading[i], step[i])
    return TruthPath(drive.start_utc + tau, lat, lon, speed, heading % 360)


def offset_metres(lat, lon, north_m, east_m):
    """Move WGS84 points by small metric offsets (noise), on the ellipsoid."""
    az = np.degrees(np.arctan2(east_m, north_m))
    dist = np.hypot(east_m, north_m)
    lon2, lat2, _ = _GEOD.fwd(lon, lat, az, dist)
    return np.asarray(lat2), np.asarray(lon2)


def ppk_trajectory(path: TruthPath, rng, rate_hz: float = 5.0, sigma_m: float = 0.01) -> Trajectory:
    t = np.arange(path.t[0] + 0.5, path.t[-1] - 0.5, 1.0 / rate_hz)
    t = np.round(t, 3)
    lat, lon, _, _ = path.at(t)
    lat, lon = offset_metres(lat, lon, rng.normal(0, sigma_m, t.size), rng.normal(0, sigma_m, t.size))
    n = t.size
    return Trajectory(t, lat, lon, np.full(n, 210.0), np.full(n, int(Quality.FIX)), np.full(n, sigma_m),
                      np.full(n, 2 * sigma_m), format="synthetic-ppk", time_scale="UTC")


def car_records(path: TruthPath, t_true: np.ndarray, rng, heading_stepped: bool = False,
                speed_noise: float = 0.03, gps_noise_m: float = 1.5, gps_bias_m=(0.7, -0.7),
                gps_latency_s: float = CAR_GPS_LATENCY_S, speed_scale: float = 1.0) -> list[dict]:
    """Per-frame SEI records for frames shown at true UTC `t_true` (the car's GPS degraded, see module)."""
    lat, lon, speed, heading = path.at(t_true)
    shown_fix = np.floor(t_true - gps_latency_s)              # the last whole second whose fix has arrived
    seconds = np.unique(shown_fix)
    fix_lat, fix_lon, _, fix_heading = path.at(seconds)
    fix_lat, fix_lon = offset_metres(fix_lat, fix_lon, gps_bias_m[0] + rng.normal(0, gps_noise_m, seconds.size),
                                     gps_bias_m[1] + rng.normal(0, gps_noise_m, seconds.size))
    index = np.searchsorted(seconds, shown_fix)
    accel = np.gradient(speed, t_true)
    records = []
    held_heading = (fix_heading + rng.normal(0, 0.5, seconds.size))[index]
    for i in range(t_true.size):
        h = held_heading[i] if heading_stepped else heading[i] + rng.normal(0, 0.3)
        records.append(dict(version=1, gear_state=1, frame_seq_no=50_000 + i,
                            vehicle_speed_mps=float(speed_scale * speed[i] + rng.normal(0, speed_noise)),
                            accelerator_pedal_position=20.0, steering_wheel_angle=0.0,
                            latitude_deg=float(fix_lat[index[i]]), longitude_deg=float(fix_lon[index[i]]),
                            heading_deg=float(h % 360), linear_acceleration_mps2_x=float(accel[i]),
                            linear_acceleration_mps2_y=0.0, linear_acceleration_mps2_z=9.81))
    return records


@dataclass
class SyntheticDrive:
    clip: Path
    truth: TruthPath
    ppk: Trajectory
    t_video: np.ndarray       # frame PTS (s)
    t_true: np.ndarray        # true UTC of every frame
    mtime_utc: float          # the file's (wrong) end-of-recording time


def make_drive(folder: Path, name: str, seed: int, drive: DriveOptions = TESLA_DRIVE, heading_stepped: bool = False,
               drop_first: int = 0, size: tuple[int, int] = SIZE, file_time_error_s: float = FILE_TIME_ERROR_S,
               speed_scale: float = 1.0, speed_noise: float = 0.03, gps_latency_s: float = CAR_GPS_LATENCY_S,
               ppk_rate_hz: float = 5.0, ppk_sigma_m: float = 0.01) -> SyntheticDrive:
    """Write the clip `folder/name` of a synthetic drive (module docstring) and return it with its truth.

    `file_time_error_s`: how far the file's mtime (Eq. 5) puts the frames before their true time;
    `speed_scale`: the odometer's error (a tyre size); `drop_first`: frames without SEI at the start."""
    rng = np.random.default_rng(seed)
    path = truth_path(drive)
    t_video = video_frame_times(CLIP_S, FPS, interval_jitter=0.2, rng=rng)
    t_true = drive.start_utc + t_video
    records = car_records(path, t_true, rng, heading_stepped=heading_stepped, speed_noise=speed_noise,
                          gps_latency_s=gps_latency_s, speed_scale=speed_scale)
    records[:drop_first] = [None] * drop_first
    clip = write_tesla_clip(folder / name, records, t_video, size=size, creation_time_iso="2026-05-01T14:00:00Z")
    mtime = drive.start_utc + probe(clip).duration_s - file_time_error_s
    os.utime(clip, (mtime, mtime))
    ppk = ppk_trajectory(path, rng, rate_hz=ppk_rate_hz, sigma_m=ppk_sigma_m)
    return SyntheticDrive(clip, path, ppk, t_video, t_true, mtime)
