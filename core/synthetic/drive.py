"""Analytic drives with exact truth, and the dataset a surveyor would bring home from them: the one drive model.

A drive (`DriveOptions`) is defined as functions of time from the clip start: horizontal speed (constant, or with
a slow sinusoidal wave, or stopping and starting again), heading (the true heading at the start plus a smooth
turn whose yaw rate rises and falls like 1 - cos, as a steering wheel turns) and a constant grade (the vehicle
pitches by atan(grade)). `make_drive` integrates it in the site's projected CRS (`core.synthetic.site`: UTM 17N
near Columbus, Ohio) on a 1 ms grid, so the truth is exact to well below a millimetre; the Tesla simulator
(`core.tesla.synthetic`) integrates the same speed and heading on the WGS84 ellipsoid instead. Presets
(`DRIVES`, the `kind` of `make_drive`):

- `straight`: constant heading and speed;
- `turn`: straight, a smooth 90-degree right turn over 7.5 s centred in the clip, straight again;
- `grade`: straight up a 6 % grade;
- `stop`: decelerates to a standstill, waits 4 s, drives on (tests heading hold at low speed).

The true vehicle and camera axes come from `core.synthetic.independent`, not from the rotations the solvers use.

`write_drive_dataset` writes what a surveyor brings home: a GPST RTKLIB `.pos` at the GNSS rate, one H.264 clip
per rig camera rendered from the truth (variable frame times from PTS; the file mtime is the end of recording,
the paper's Eq. 5), the calibration and rig JSON files, a GCP CSV, and `truth.csv` (every frame's true pose).

Rendering: the ground is a textured plane (asphalt, lane markings following the path, black/white checker discs
at the GCPs); each frame is the plane's homography into an undistorted canvas, then one `cv2.remap` applies the
lens distortion; above the horizon is sky. The ground of a graded drive is the tilted plane, so it is exact too.
"""
from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np

from core.camera import CameraModel
from core.fileio import atomic_write_json, atomic_write_text
from core.geo.crs import ProjectedCRS
from core.progress import check_cancel
from core.rig import Rig, RigCamera
from core.synthetic.independent import boresight_axes, vehicle_axes
from core.synthetic.site import SITE, START_UTC, Site, default_camera_model
from core.timing.gpstime import gps_minus_utc_s
from core.trajectory.model import Quality, Trajectory

_DENSE_DT_S = 0.001
_BRAKE_S = 3.0

# Rig cameras a TeslaCam-like car carries: lever arm (m, vehicle frame x fwd, y left, z up) and boresight (deg).
TESLA_LIKE_RIG = {
    "front": ([1.85, -0.15, -0.40], (0.0, -3.0, 0.0)),
    "back": ([-1.10, 0.0, -0.55], (180.0, -8.0, 0.0)),
    "left_repeater": ([0.95, 0.95, -0.75], (-135.0, -5.0, 0.0)),
    "right_repeater": ([0.95, -0.95, -0.75], (135.0, -5.0, 0.0)),
    "left_pillar": ([0.20, 0.75, -0.45], (-60.0, -3.0, 0.0)),
    "right_pillar": ([0.20, -0.75, -0.45], (60.0, -3.0, 0.0)),
}


def default_rig(cameras=("front",)) -> Rig:
    """A rig with the TeslaCam-like cameras named (front: lever arm 1.85 m forward, 0.15 m right, 0.40 m down)."""
    return Rig([RigCamera(name=name, lever_arm_m=np.asarray(TESLA_LIKE_RIG[name][0], dtype=np.float64),
                          boresight_deg=dict(zip(("yaw", "pitch", "roll"), TESLA_LIKE_RIG[name][1])))
                for name in cameras])


@dataclass(frozen=True)
class DriveOptions:
    """A drive's path and what is logged of it (module docstring). Times in s from the clip start, which is
    `start_utc`; the clip lasts `duration_s` and the path (and the GNSS epochs) extend `margin_s` on each side.

    Path: speed `speed_mps` + `speed_wave_mps` * sin(2 pi t / `speed_wave_period_s` + 0.5); with `stop_s` > 0 the
    vehicle brakes over 3 s to a standstill at 35 % of the clip, waits `stop_s` and accelerates again. Heading:
    `heading_deg` true at the start, then `turn_deg` (+ right) over `turn_duration_s` from `turn_start_s` (None:
    the turn is centred in the clip). Height: `grade_percent` up along the path, the antenna `antenna_height_m`
    above the road. GNSS: epochs at `gnss_rate_hz` on the receiver's GPST grid, Gaussian noise `noise_*_m`
    (horizontal RMS, vertical), stated sigmas `sigma_*_m`; `float_span_s` marks epochs FLOAT with 10x sigmas.
    GCPs every `gcp_spacing_m` beside the path (None: none).
    """

    duration_s: float = 20.0
    speed_mps: float = 11.2
    heading_deg: float = 20.0
    turn_deg: float = 0.0
    turn_duration_s: float = 7.5
    turn_start_s: float | None = None
    grade_percent: float = 0.0
    stop_s: float = 0.0
    speed_wave_mps: float = 0.0
    speed_wave_period_s: float = 17.0
    start_utc: float = START_UTC
    margin_s: float = 3.0
    gnss_rate_hz: float = 5.0
    noise_h_m: float = 0.0
    noise_v_m: float = 0.0
    sigma_h_m: float = 0.0057
    sigma_v_m: float = 0.011
    float_span_s: tuple[float, float] | None = None
    antenna_height_m: float = 1.65
    gcp_spacing_m: float | None = 12.0
    rig: Rig | None = None          # None: `default_rig()`
    site: Site = SITE
    seed: int = 0

    @property
    def turn_span_s(self) -> tuple[float, float]:
        """(start, end) of the turn, s from the clip start."""
        start = self.duration_s / 2.0 - self.turn_duration_s / 2.0 if self.turn_start_s is None else self.turn_start_s
        return start, start + self.turn_duration_s

    def speed_at(self, tau: np.ndarray) -> np.ndarray:
        """Horizontal speed (m/s) at times `tau` (s from the clip start)."""
        tau = np.asarray(tau, dtype=np.float64)
        speed = self.speed_mps + self.speed_wave_mps * np.sin(2.0 * np.pi * tau / self.speed_wave_period_s + 0.5)
        if self.stop_s > 0:
            stop_at = 0.35 * self.duration_s
            speed = speed * (1.0 - _ramp((tau - (stop_at - _BRAKE_S)) / _BRAKE_S)
                             + _ramp((tau - (stop_at + self.stop_s)) / _BRAKE_S))
        return speed

    def heading_change_at(self, tau: np.ndarray) -> np.ndarray:
        """Heading (deg, + right) at times `tau` relative to the start: 0 before the turn, `turn_deg` after it."""
        start, _ = self.turn_span_s
        return self.turn_deg * _smoothstep_integral((np.asarray(tau, dtype=np.float64) - start) / self.turn_duration_s)


DRIVES = {"straight": DriveOptions(), "turn": DriveOptions(turn_deg=90.0), "grade": DriveOptions(grade_percent=6.0),
          "stop": DriveOptions(stop_s=4.0)}


@dataclass
class CameraTruth:
    C_world: np.ndarray      # (N, 3) camera centre E, N, h
    R_world_camera: np.ndarray   # (N, 3, 3)


@dataclass
class TruthSample:
    """The exact state at N times (UTC). Positions in the drive's CRS, angles in degrees."""

    t_utc: np.ndarray
    antenna: np.ndarray           # (N, 3) E, N, ellipsoidal h
    R_world_vehicle: np.ndarray   # (N, 3, 3)
    heading_grid_deg: np.ndarray
    heading_true_deg: np.ndarray
    pitch_deg: np.ndarray
    speed_mps: np.ndarray
    cameras: dict[str, CameraTruth]


def camera_truth(sample: TruthSample, rig_camera: RigCamera) -> CameraTruth:
    """Exact poses of any rig camera (lever arm and boresight) at the sample's times."""
    C = sample.antenna + sample.R_world_vehicle @ np.asarray(rig_camera.lever_arm_m, dtype=np.float64)
    b = rig_camera.boresight_deg
    R_vehicle_camera = boresight_axes(b.get("yaw", 0.0), b.get("pitch", 0.0), b.get("roll", 0.0))
    return CameraTruth(C, sample.R_world_vehicle @ R_vehicle_camera)


@dataclass
class Gcp:
    id: str
    easting: float
    northing: float
    height: float


@dataclass
class DriveTruth:
    """An analytic drive: dense truth, GNSS epochs, rig, ground plane and GCPs. See the module docstring."""

    options: DriveOptions          # the path (a clip cut from the drive keeps its drive's options)
    crs: ProjectedCRS
    rig: Rig
    video_start_utc: float         # the clip, UTC
    duration_s: float
    gnss_t_utc: np.ndarray         # (M,) GNSS epochs, UTC
    gnss_enh: np.ndarray           # (M, 3) measured antenna positions (truth + noise)
    gnss_quality: np.ndarray       # (M,)
    gnss_sigma_h: np.ndarray
    gnss_sigma_v: np.ndarray
    ground: tuple[float, float, float, float, float]  # (E0, N0, h0, dh/dE, dh/dN): h = h0 + gE(E-E0) + gN(N-N0)
    gcps: list[Gcp]
    _t: np.ndarray = field(repr=False)         # dense times, UTC
    _enh: np.ndarray = field(repr=False)       # dense antenna positions
    _heading_grid: np.ndarray = field(repr=False)  # dense grid heading, unwrapped degrees
    _pitch: np.ndarray = field(repr=False)
    _speed: np.ndarray = field(repr=False)

    @property
    def video_end_utc(self) -> float:
        return self.video_start_utc + self.duration_s

    def truth_at(self, t_utc) -> TruthSample:
        """Exact antenna position, attitude and camera poses at UTC times within the trajectory's span."""
        t = np.atleast_1d(np.asarray(t_utc, dtype=np.float64))
        if np.any(t < self._t[0] - 1e-9) or np.any(t > self._t[-1] + 1e-9):
            raise ValueError("truth requested outside the drive")
        antenna = np.column_stack([np.interp(t, self._t, self._enh[:, k]) for k in range(3)])
        heading = np.interp(t, self._t, self._heading_grid)
        pitch = np.interp(t, self._t, self._pitch)
        speed = np.interp(t, self._t, self._speed)
        R = np.stack([vehicle_axes(h, p) for h, p in zip(heading, pitch)])
        lat, lon = self.crs.to_geographic(antenna[:, 0], antenna[:, 1])
        gamma = np.asarray(self.crs.meridian_convergence_deg(lat, lon), dtype=np.float64)
        sample = TruthSample(t, antenna, R, np.mod(heading, 360.0), np.mod(heading + gamma, 360.0), pitch, speed,
                             {})
        for cam in self.rig.cameras:
            sample.cameras[cam.name] = camera_truth(sample, cam)
        return sample

    def at(self, t_utc):
        """(lat, lon (deg), speed (m/s), true heading (deg)) of the antenna at UTC times: the car's view of the
        drive, as `core.tesla.synthetic.TruthPath.at` (what `car_records` reads)."""
        sample = self.truth_at(t_utc)
        lat, lon = self.crs.to_geographic(sample.antenna[:, 0], sample.antenna[:, 1])
        return np.asarray(lat), np.asarray(lon), sample.speed_mps, sample.heading_true_deg

    def trajectory(self) -> Trajectory:
        """The GNSS epochs as a `Trajectory` (UTC times; `time_scale` GPST as the .pos file says)."""
        lat, lon = self.crs.to_geographic(self.gnss_enh[:, 0], self.gnss_enh[:, 1])
        return Trajectory(self.gnss_t_utc.copy(), np.asarray(lat), np.asarray(lon), self.gnss_enh[:, 2].copy(),
                          self.gnss_quality.copy(), self.gnss_sigma_h.copy(), self.gnss_sigma_v.copy(),
                          format="synthetic", time_scale="GPST")

    def ground_height(self, easting, northing):
        E0, N0, h0, gE, gN = self.ground
        return h0 + gE * (np.asarray(easting) - E0) + gN * (np.asarray(northing) - N0)


def _smoothstep_integral(x: np.ndarray) -> np.ndarray:
    """Integral of a raised-cosine pulse normalised to 1: 0 for x <= 0, 1 for x >= 1, smooth in between."""
    x = np.clip(x, 0.0, 1.0)
    return x - np.sin(2.0 * np.pi * x) / (2.0 * np.pi)


def _ramp(x: np.ndarray) -> np.ndarray:
    """A smooth step 0 -> 1 over x in [0, 1] (half cosine)."""
    x = np.clip(x, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * x)


def make_drive(options: DriveOptions | str = "turn", **changes) -> DriveTruth:
    """The analytic drive of `options` (or of the preset `DRIVES[options]`), with any field `changes`d:
    `make_drive("turn", duration_s=8.0)`. See `DriveOptions` for the fields and their units."""
    if isinstance(options, str):
        if options not in DRIVES:
            raise ValueError(f"unknown drive kind {options!r} (one of {', '.join(DRIVES)})")
        options = DRIVES[options]
    options = replace(options, **changes)
    projected = options.site.projected()
    rig = options.rig if options.rig is not None else default_rig()
    E0, N0, h0 = options.site.origin_enh()
    gamma0 = float(projected.meridian_convergence_deg(options.site.lat_deg, options.site.lon_deg))
    heading0_grid = options.heading_deg - gamma0
    # Dense time grid over the trajectory span, relative to the clip start.
    tau = np.arange(-options.margin_s, options.duration_s + options.margin_s + _DENSE_DT_S / 2, _DENSE_DT_S)
    speed = options.speed_at(tau)
    heading = heading0_grid + options.heading_change_at(tau)
    grade = options.grade_percent / 100.0
    forward_e, forward_n = np.sin(np.radians(heading)), np.cos(np.radians(heading))
    de = _cumulative_trapezoid(speed * forward_e, _DENSE_DT_S)
    dn = _cumulative_trapezoid(speed * forward_n, _DENSE_DT_S)
    ds = _cumulative_trapezoid(speed, _DENSE_DT_S)
    at_start = int(round(options.margin_s / _DENSE_DT_S))
    e = E0 + de - de[at_start]
    n = N0 + dn - dn[at_start]
    h = h0 + grade * (ds - ds[at_start])
    pitch = np.full(tau.shape, math.degrees(math.atan(grade)))
    enh = np.column_stack([e, n, h])
    # Ground plane: the road under the antenna (tilted along the initial heading for a grade).
    gE = grade * math.sin(math.radians(heading0_grid))
    gN = grade * math.cos(math.radians(heading0_grid))
    ground = (float(E0), float(N0), h0 - options.antenna_height_m, gE, gN)

    start_utc = options.start_utc
    t_dense = start_utc + tau
    # GNSS epochs on the receiver's grid in GPST.
    step = 1.0 / options.gnss_rate_hz
    leap = float(gps_minus_utc_s(start_utc))
    first = math.ceil((t_dense[0] + leap) / step) * step - leap
    t_gnss = first + step * np.arange(int(math.floor((t_dense[-1] - first) / step + 1e-9)) + 1)
    t_gnss = np.round(t_gnss, 3)
    rng = np.random.default_rng(options.seed)
    m = len(t_gnss)
    gnss = np.column_stack([np.interp(t_gnss, t_dense, enh[:, k]) for k in range(3)])
    gnss[:, :2] += rng.normal(0.0, options.noise_h_m / math.sqrt(2.0), (m, 2)) if options.noise_h_m > 0 else 0.0
    gnss[:, 2] += rng.normal(0.0, options.noise_v_m, m) if options.noise_v_m > 0 else 0.0
    quality = np.full(m, int(Quality.FIX))
    sig_h = np.full(m, options.sigma_h_m)
    sig_v = np.full(m, options.sigma_v_m)
    if options.float_span_s is not None:
        in_float = (t_gnss >= start_utc + options.float_span_s[0]) & (t_gnss <= start_utc + options.float_span_s[1])
        quality[in_float] = int(Quality.FLOAT)
        sig_h[in_float] *= 10.0
        sig_v[in_float] *= 10.0
    truth = DriveTruth(options=options, crs=projected, rig=rig, video_start_utc=float(start_utc),
                       duration_s=float(options.duration_s), gnss_t_utc=t_gnss, gnss_enh=gnss,
                       gnss_quality=quality, gnss_sigma_h=sig_h, gnss_sigma_v=sig_v, ground=ground, gcps=[],
                       _t=t_dense, _enh=enh, _heading_grid=heading, _pitch=pitch, _speed=speed)
    if options.gcp_spacing_m:
        truth.gcps = _place_gcps(truth, options.gcp_spacing_m)
    return truth


def _cumulative_trapezoid(values: np.ndarray, dt: float) -> np.ndarray:
    out = np.zeros_like(values)
    out[1:] = np.cumsum((values[1:] + values[:-1]) * (dt / 2.0))
    return out


def _path_polyline(truth: DriveTruth, spacing_m: float = 0.5, extend_m: float = 80.0):
    """(E, N, grid heading) along the antenna path every `spacing_m`, extended straight at both ends."""
    e, n = truth._enh[:, 0], truth._enh[:, 1]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(e), np.diff(n)))])
    moving = np.concatenate([[True], np.diff(s) > 1e-9])
    s, e, n, psi = s[moving], e[moving], n[moving], truth._heading_grid[moving]
    samples = np.arange(0.0, s[-1], spacing_m)
    pe, pn, ppsi = np.interp(samples, s, e), np.interp(samples, s, n), np.interp(samples, s, psi)
    ext = np.arange(spacing_m, extend_m, spacing_m)
    before_e = pe[0] - ext[::-1] * np.sin(np.radians(ppsi[0]))
    before_n = pn[0] - ext[::-1] * np.cos(np.radians(ppsi[0]))
    after_e = pe[-1] + ext * np.sin(np.radians(ppsi[-1]))
    after_n = pn[-1] + ext * np.cos(np.radians(ppsi[-1]))
    return (np.concatenate([before_e, pe, after_e]), np.concatenate([before_n, pn, after_n]),
            np.concatenate([np.full(len(ext), ppsi[0]), ppsi, np.full(len(ext), ppsi[-1])]))


def _place_gcps(truth: DriveTruth, spacing_m: float) -> list[Gcp]:
    """Targets along the clip's path every `spacing_m`, alternately 3 m left and right of the antenna track."""
    inside = (truth._t >= truth.video_start_utc) & (truth._t <= truth.video_end_utc)
    e, n, psi = truth._enh[inside, 0], truth._enh[inside, 1], truth._heading_grid[inside]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(e), np.diff(n)))])
    gcps = []
    for k, along in enumerate(np.arange(spacing_m, s[-1] + 25.0, spacing_m)):
        if along <= s[-1]:
            ge, gn, gpsi = np.interp(along, s, e), np.interp(along, s, n), np.interp(along, s, psi)
        else:  # beyond the end, on the straight continuation (still in view of the front camera)
            gpsi = psi[-1]
            ge = e[-1] + (along - s[-1]) * math.sin(math.radians(gpsi))
            gn = n[-1] + (along - s[-1]) * math.cos(math.radians(gpsi))
        side = 3.0 if k % 2 == 0 else -3.0
        left_e, left_n = -math.cos(math.radians(gpsi)), math.sin(math.radians(gpsi))
        ge, gn = ge + side * left_e, gn + side * left_n
        gcps.append(Gcp(f"GCP{k + 1:02d}", float(ge), float(gn), float(truth.ground_height(ge, gn))))
    return gcps


class GroundRenderer:
    """Renders the drive's textured ground plane through a distorted pinhole camera (module docstring)."""

    SKY_BGR = (235, 206, 170)
    FAR_GROUND = 96

    def __init__(self, truth: DriveTruth, camera_model: CameraModel, texture_m_per_px: float | None = None,
                 seed: int = 1):
        self.truth = truth
        self.camera = camera_model
        w, h = camera_model.image_size
        self.res = float(texture_m_per_px or max(0.04, 0.05 * 1280.0 / w))
        self._build_texture(seed)
        self._build_distortion_maps()

    # --- texture ------------------------------------------------------------------------------------------------
    def _build_texture(self, seed: int) -> None:
        pe, pn, ppsi = _path_polyline(self.truth)
        margin = 40.0
        self.e_min, self.e_max = pe.min() - margin, pe.max() + margin
        self.n_min, self.n_max = pn.min() - margin, pn.max() + margin
        tw = int(math.ceil((self.e_max - self.e_min) / self.res))
        th = int(math.ceil((self.n_max - self.n_min) / self.res))
        rng = np.random.default_rng(seed)
        # Asphalt: grain at twice the texel size (upsampling smooths it) plus large patches.
        fine = cv2.resize(rng.normal(95.0, 12.0, ((th + 1) // 2, (tw + 1) // 2)).astype(np.float32), (tw, th),
                          interpolation=cv2.INTER_LINEAR)
        coarse = cv2.resize(rng.normal(0.0, 10.0, (max(2, th // 40), max(2, tw // 40))).astype(np.float32),
                            (tw, th), interpolation=cv2.INTER_CUBIC)
        texture = np.clip(fine + coarse, 0, 255).astype(np.uint8)
        shift = 4
        scale = float(1 << shift)
        thickness = max(1, int(round(0.15 / self.res)))

        def to_px(e, n):
            return np.column_stack([(e - self.e_min) / self.res * scale, (self.n_max - n) / self.res * scale])

        left_e, left_n = -np.cos(np.radians(ppsi)), np.sin(np.radians(ppsi))
        along = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(pe), np.diff(pn)))])
        for offset, dashed in ((-1.8, False), (1.8, True), (5.4, False)):
            pts = to_px(pe + offset * left_e, pn + offset * left_n)
            if dashed:
                on = (along % 9.0) < 3.0
                starts = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int)])) == 1)
                ends = np.flatnonzero(np.diff(np.concatenate([on.astype(int), [0]])) == -1)
                lines = [pts[a:b + 1] for a, b in zip(starts, ends) if b > a]
            else:
                lines = [pts]
            cv2.polylines(texture, [np.round(p).astype(np.int32).reshape(-1, 1, 2) for p in lines], False, 235,
                          thickness, cv2.LINE_AA, shift)
        radius = 0.30 / self.res
        for gcp in self.truth.gcps:
            c = to_px(np.array([gcp.easting]), np.array([gcp.northing]))[0]
            center = (int(round(c[0])), int(round(c[1])))
            r = int(round(radius * scale))
            cv2.circle(texture, center, int(round((radius + 0.05 / self.res) * scale)), 15, -1, cv2.LINE_AA, shift)
            cv2.circle(texture, center, r, 245, -1, cv2.LINE_AA, shift)
            for start in (0, 180):
                cv2.ellipse(texture, center, (r, r), 0, start, start + 90, 15, -1, cv2.LINE_AA, shift)
        self.texture = texture
        E0, N0, h0, gE, gN = self.truth.ground
        corner_h = h0 + gE * (self.e_min - E0) + gN * (self.n_max - N0)
        # World point of texture pixel (u, v): A @ [u, v, 1] on the ground plane.
        self._A = np.array([[self.res, 0.0, self.e_min], [0.0, -self.res, self.n_max],
                            [gE * self.res, -gN * self.res, corner_h]])
        normal = np.array([-gE, -gN, 1.0])
        self._plane_normal = normal / np.linalg.norm(normal)

    # --- distortion ---------------------------------------------------------------------------------------------
    def _build_distortion_maps(self) -> None:
        """Per distorted pixel, its undistorted normalized ray (x, y), exact (float32)."""
        w, h = self.camera.image_size
        u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
        xy = self.camera.normalized(np.column_stack([u.ravel(), v.ravel()])).reshape(h, w, 2)
        self._ray_x = np.ascontiguousarray(xy[..., 0], dtype=np.float32)
        self._ray_y = np.ascontiguousarray(xy[..., 1], dtype=np.float32)
        self._sky = np.empty((h, w, 3), dtype=np.uint8)
        fade = np.linspace(0.0, 1.0, h, dtype=np.float32)[:, None, None]
        sky_top = np.array(self.SKY_BGR, dtype=np.float32) * 0.85
        self._sky[:] = (sky_top + fade * (np.array(self.SKY_BGR, np.float32) - sky_top)).astype(np.uint8)

    def _linear(self, row: np.ndarray) -> np.ndarray:
        """row[0] * x + row[1] * y + row[2] over the image's rays (float32)."""
        return cv2.addWeighted(self._ray_x, float(row[0]), self._ray_y, float(row[1]), float(row[2]))

    def texture_coordinates(self, C_world: np.ndarray, R_world_camera: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For every image pixel, the texture pixel (u, v) its ray hits on the ground plane (float32 maps)."""
        R_camera_world = np.asarray(R_world_camera).T
        C = np.asarray(C_world, dtype=np.float64)
        # Texture pixel (u, v, 1) -> normalized camera ray: R_camera_world @ (A @ q - C); invert it per pixel.
        G = np.linalg.inv(R_camera_world @ (self._A - np.outer(C, [0.0, 0.0, 1.0])))
        w = self._linear(G[2])
        return cv2.divide(self._linear(G[0]), w), cv2.divide(self._linear(G[1]), w)

    def texture_pixel_of(self, easting: float, northing: float) -> tuple[float, float]:
        """The texture pixel (u, v) of a ground point (texel centres at integer coordinates, as OpenCV)."""
        return (easting - self.e_min) / self.res, (self.n_max - northing) / self.res

    def render(self, C_world: np.ndarray, R_world_camera: np.ndarray) -> np.ndarray:
        """The distorted BGR image (h, w, 3) of a camera at centre `C_world` with rotation `R_world_camera`."""
        map_u, map_v = self.texture_coordinates(C_world, R_world_camera)
        gray = cv2.remap(self.texture, map_u, map_v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                         borderValue=self.FAR_GROUND)
        # A ray hits the ground ahead when it points down through the plane: n . (R_world_camera @ ray) < 0.
        d = self._plane_normal @ np.asarray(R_world_camera)
        sky = cv2.compare(self._linear(d), -1e-3, cv2.CMP_GE)
        image = cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
        cv2.copyTo(self._sky, sky, image)
        return image


@dataclass
class DrivePaths:
    folder: Path
    videos: dict[str, Path]
    trajectory_pos: Path
    rig_json: Path
    calibrations: dict[str, Path]
    gcps_csv: Path
    truth_csv: Path
    frame_times_utc: dict[str, np.ndarray]  # true UTC of every frame, per camera


def video_frame_times(duration_s: float, fps: float, jitter_s: float = 0.0, seed: int = 2,
                      interval_jitter: float = 0.0, rng: np.random.Generator | None = None) -> np.ndarray:
    """Frame PTS (s from the first frame, to the microsecond) of a clip of `duration_s` at about `fps`.

    A steady clock: round(duration * fps) frames on the nominal 1/fps grid, each but the first moved by a uniform
    error within +-`jitter_s`. Or, with `interval_jitter` > 0, a variable frame rate as Tesla's: every interval
    1/fps * U(1 - j, 1 + j), so the frames drift off the grid, until `duration_s`. `rng` (default: one seeded
    with `seed`) draws the jitter."""
    rng = rng if rng is not None else np.random.default_rng(seed)
    if interval_jitter > 0:
        steps = rng.uniform(1.0 - interval_jitter, 1.0 + interval_jitter, int(duration_s * fps) + 5) / fps
        times = np.r_[0.0, np.cumsum(steps)]
        return np.round(times[times < duration_s], 6)
    n = int(round(duration_s * fps))
    times = np.arange(n) / fps
    if jitter_s > 0 and n > 2:
        times[1:] += rng.uniform(-jitter_s, jitter_s, n - 1)
    return np.round(times, 6)


def teslacam_clip_name(start_utc: float, camera: str, tz_offset_h: float = -4.0) -> str:
    """`YYYY-MM-DD_HH-MM-SS-<camera>.mp4` in local time (default UTC-4, Ohio in summer)."""
    import datetime as dt

    local = dt.datetime.fromtimestamp(math.floor(start_utc), tz=dt.timezone(dt.timedelta(hours=tz_offset_h)))
    return f"{local:%Y-%m-%d_%H-%M-%S}-{camera}.mp4"


def write_drive_dataset(folder: str | Path, truth: DriveTruth, camera_model: CameraModel | None = None,
                        video_size=(1280, 960), fps: float = 36.0, jitter_s: float = 0.002,
                        teslacam_names: bool = False, crf: int = 23, texture_m_per_px: float | None = None,
                        renderer=None, reuse_video: bool = False, progress=None) -> DrivePaths:
    """Write the dataset of a drive (module docstring) into `folder`; one clip per camera of the drive's rig.

    Every camera has `camera_model` (its image size is the clip's), default: the site's pinhole at `video_size`.
    `renderer` (anything with `render(C_world, R_world_camera)`) draws the frames, default: a `GroundRenderer`.
    Each clip's mtime is set to the end of recording (`stamp_end_of_recording`). `reuse_video`: keep a clip
    already there (benchmarks that render once).
    """
    from core.prefetch import prefetched
    from core.trajectory.writers import write_rtklib_pos
    from core.video.writer import write_video

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    model = camera_model or default_camera_model(video_size)
    pts = video_frame_times(truth.duration_s, fps, jitter_s)
    sample = truth.truth_at(truth.video_start_utc + pts)
    pos_path = write_rtklib_pos(folder / "trajectory.pos", truth.trajectory(), time_scale="GPST")
    videos, calibrations, frame_times = {}, {}, {}
    rig_cameras = []
    truth_rows = io.StringIO()
    writer = csv.writer(truth_rows, lineterminator="\n")
    writer.writerow(["camera", "video", "frame_index", "video_time_s", "utc_s", "easting", "northing", "height_m",
                     "heading_true_deg", "antenna_e", "antenna_n", "antenna_h"])
    for cam in truth.rig.cameras:
        calib_path = write_exact_calibration(folder / f"{cam.name}.calib.json", model)
        calibrations[cam.name] = calib_path
        rig_cameras.append(RigCamera(cam.name, calib_path, np.asarray(cam.lever_arm_m, float),
                                     dict(cam.boresight_deg), cam.time_offset_s, dict(cam.extra)))
        name = teslacam_clip_name(truth.video_start_utc, cam.name) if teslacam_names else f"{cam.name}.mp4"
        poses = camera_truth(sample, cam)
        video_path = folder / name
        if not (reuse_video and video_path.is_file()):
            renderer = renderer or GroundRenderer(truth, model, texture_m_per_px)
            frames = (check_cancel(progress) or renderer.render(C, R) for C, R in zip(poses.C_world, poses.R_world_camera))
            write_video(video_path, prefetched(frames), pts, fps=fps, crf=crf)  # rendering overlaps encoding
        info = stamp_end_of_recording(video_path, truth.video_start_utc)
        videos[cam.name] = video_path
        frame_times[cam.name] = truth.video_start_utc + info.frame_times_s
        for i, t in enumerate(sample.t_utc):
            writer.writerow([cam.name, name, i, f"{pts[i]:.6f}", f"{t:.6f}", f"{poses.C_world[i, 0]:.4f}",
                             f"{poses.C_world[i, 1]:.4f}", f"{poses.C_world[i, 2]:.4f}",
                             f"{sample.heading_true_deg[i]:.4f}", f"{sample.antenna[i, 0]:.4f}",
                             f"{sample.antenna[i, 1]:.4f}", f"{sample.antenna[i, 2]:.4f}"])
    rig_path = Rig(rig_cameras).save(folder / "rig.json")
    gcps_path = write_points_csv(folder / "gcps.csv", {g.id: (g.easting, g.northing, g.height) for g in truth.gcps})
    truth_path = atomic_write_text(folder / "truth.csv", truth_rows.getvalue())
    return DrivePaths(folder, videos, pos_path, rig_path, calibrations, gcps_path, truth_path, frame_times)


def write_exact_calibration(path: Path, model: CameraModel) -> Path:
    """`model` as a Georig calibration file that claims to be exact (RMSE 0, full coverage): the true lens."""
    return atomic_write_json(path, {"format": "georig-calibration", "version": 1, **model.to_dict(), "rmse_px": 0.0,
                                    "coverage_percent": 100.0, "health": [], "frames": [], "std": {},
                                    "source": "synthetic (exact)"})


def write_points_csv(path: Path, points: dict) -> Path:
    """Points {id: (E, N, h) in m} as `id,easting,northing,height` (0.1 mm), as a survey's CSV."""
    lines = ["id,easting,northing,height"] + [f"{i},{x[0]:.4f},{x[1]:.4f},{x[2]:.4f}" for i, x in points.items()]
    return atomic_write_text(path, "\n".join(lines) + "\n")


def stamp_end_of_recording(video: Path, start_utc: float):
    """Set the clip's mtime to the end of recording (the paper's Eq. 5): start + the duration `probe` reads (the
    end of the last frame). Returns the probe's `VideoInfo`."""
    from core.video.reader import probe

    info = probe(video)
    end = start_utc + info.duration_s
    os.utime(video, (end, end))
    return info
