"""Planning an export: for one clip, which frames to keep, when each was taken, and the pose it gets.

Planning reads only the container (no decoding) and the trajectory, so every problem with the inputs (times that
miss the trajectory, gaps, a bad time source) is found before any JPEG is written. Its product, `ClipJob`, is
plain picklable data: the unit of work that `core.export.worker.export_clip` runs, here or on a cluster.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.camera import CameraModel
from core.export.tags import FrameTags, LensTags, lens_tags
from core.geo.geoid import EGM96, VerticalDatum, to_datum
from core.georef.camera_pose import camera_poses
from core.georef.interpolate import TrajectoryInterpolator
from core.records.frames_csv import FrameRecord
from core.rig import RigCamera
from core.timing.frame_times import ClipTiming, SyncBudget, frame_times_utc, sync_uncertainty
from core.trajectory.model import Quality
from core.video.reader import VideoInfo, frame_indices_at_rate

# 1-sigma (horizontal, vertical) in metres assumed per fix quality when the trajectory gives no sigmas (GPX, a
# car's own GPS, NMEA without GST): typical figures for each kind of solution, said in a warning when used.
DEFAULT_SIGMA_BY_QUALITY = {Quality.FIX: (0.02, 0.04), Quality.FLOAT: (0.3, 0.6), Quality.SBAS: (1.0, 2.0),
                            Quality.DGPS: (0.7, 1.5), Quality.SINGLE: (3.0, 5.0), Quality.PPP: (0.1, 0.2),
                            Quality.ESTIMATED: (5.0, 10.0)}


def _sigmas_or_defaults(sigma_h: np.ndarray, sigma_v: np.ndarray, quality: np.ndarray):
    """Sigmas with the quality defaults where the trajectory has none; True where a default was used."""
    defaults = np.array([DEFAULT_SIGMA_BY_QUALITY.get(int(q), DEFAULT_SIGMA_BY_QUALITY[Quality.ESTIMATED])
                         for q in quality]).reshape(-1, 2)
    missing = ~np.isfinite(sigma_h) | ~np.isfinite(sigma_v)
    return (np.where(np.isfinite(sigma_h), sigma_h, defaults[:, 0]),
            np.where(np.isfinite(sigma_v), sigma_v, defaults[:, 1]), missing)


@dataclass(frozen=True)
class SkippedFrame:
    video: str
    frame_index: int
    utc_s: float
    reason: str


@dataclass
class ClipJob:
    """Everything needed to export one clip of one camera (picklable, no open handles)."""

    video: Path
    camera: str
    outdir: Path
    records: list[FrameRecord]
    quality: int
    make: str
    model: str
    lens: LensTags | None
    image_size: tuple[int, int]
    undistort_model: CameraModel | None = None
    image_model: CameraModel | None = None    # the lens of the written JPEGs (pinhole without distortion if
                                              # undistorted): what the SfM hand-off files give
    include_angles: bool = False              # XMP Camera:Yaw/Pitch/Roll (core/export/tags.py says why not)
    stills: tuple = ()                        # a folder of stills: its `core.export.stills.StillImage`s by
                                              # frame index (copied, not decoded); empty for a video

    def frame_tags(self, record: FrameRecord) -> FrameTags:
        return FrameTags(utc_s=record.utc_s, lat=record.lat, lon=record.lon, altitude_m=record.height_exported_m,
                         img_direction_true_deg=record.img_direction_deg, sigma_h_m=record.sigma_h_m,
                         sigma_v_m=record.sigma_v_m, yaw_deg=record.yaw_deg, pitch_deg=record.pitch_deg,
                         roll_deg=record.roll_deg, image_size=self.image_size, make=self.make, model=self.model,
                         lens=self.lens,
                         differential=record.gnss_q in (Quality.FIX, Quality.FLOAT, Quality.DGPS, Quality.SBAS),
                         include_angles=self.include_angles)


@dataclass
class ClipPlan:
    job: ClipJob
    skipped: list[SkippedFrame]
    timing: ClipTiming
    time_offset_s: float
    span_utc: tuple[float, float]     # first and last frame of the clip (UTC)
    budget: SyncBudget | None
    expected_sigma_h_m: float         # GNSS sigma_h combined with the sync budget (median over the frames)
    warnings: list[str] = field(default_factory=list)


def image_name(video: Path, camera: str, frame_index: int) -> str:
    stem = video.stem
    base = stem if camera in stem else f"{camera}_{stem}"
    return f"{base}_{frame_index:06d}.jpg"


def plan_clip(info: VideoInfo, rig_camera: RigCamera, timing: ClipTiming, time_offset_s: float,
              interpolator: TrajectoryInterpolator, outdir: Path, fps: float, window_utc=(None, None),
              quality: int = 95, undistort: bool = False, camera_model: CameraModel | None = None,
              offset_sigma_s: float = 0.0, datum: VerticalDatum = EGM96, include_angles: bool = False,
              every_frame: bool = False) -> ClipPlan:
    """Choose frames at `fps` by PTS inside `window_utc` (`every_frame`: all of them, a folder of stills), time
    them, pose them; frames without a pose skipped.

    Each frame's exported height is its ellipsoidal height in `datum` (one vectorised geoid lookup per clip)."""
    total_offset = float(time_offset_s) + float(rig_camera.time_offset_s)
    times_all = frame_times_utc(info, timing, total_offset)
    start_s = None if window_utc[0] is None else window_utc[0] - (timing.start_utc + total_offset)
    end_s = None if window_utc[1] is None else window_utc[1] - (timing.start_utc + total_offset)
    if every_frame:
        relative = np.asarray(info.frame_times_s)
        indices = np.flatnonzero((relative >= (-np.inf if start_s is None else start_s))
                                 & (relative <= (np.inf if end_s is None else end_s)))
    else:
        indices = frame_indices_at_rate(info.frame_times_s, fps, start_s, end_s)
    t = times_all[indices]
    vehicle = interpolator.vehicle_poses(t)
    poses = camera_poses(vehicle, rig_camera)
    exported_height = to_datum(datum, poses.lat, poses.lon, poses.height)
    crs_name = interpolator.crs.name
    sigma_h, sigma_v, defaulted = _sigmas_or_defaults(vehicle.sigma_h, vehicle.sigma_v, vehicle.quality)
    warnings = list(timing.warnings)
    if np.any(defaulted & vehicle.valid):
        warnings.append(f"{info.path.name}: the trajectory gives no accuracy for some epochs; EXIF/XMP accuracies "
                        "there are typical values for their fix quality")
    records, skipped = [], []
    for k, index in enumerate(indices):
        if not vehicle.valid[k]:
            skipped.append(SkippedFrame(info.path.name, int(index), float(t[k]), vehicle.reason[k]))
            continue
        records.append(FrameRecord(
            image=image_name(info.path, rig_camera.name, int(index)), camera=rig_camera.name, video=info.path.name,
            frame_index=int(index), video_time_s=float(info.frame_times_s[index]), utc_s=float(t[k]),
            lat=float(poses.lat[k]), lon=float(poses.lon[k]), height_m=float(poses.height[k]),
            easting=float(poses.C_world[k, 0]), northing=float(poses.C_world[k, 1]), crs=crs_name,
            heading_deg=float(vehicle.heading_true_deg[k]), heading_grid_deg=float(vehicle.heading_grid_deg[k]),
            vehicle_pitch_deg=float(vehicle.pitch_deg[k]), speed_mps=float(vehicle.speed_mps[k]),
            omega_deg=float(poses.omega_deg[k]), phi_deg=float(poses.phi_deg[k]),
            kappa_deg=float(poses.kappa_deg[k]), yaw_deg=float(poses.yaw_deg[k]),
            pitch_deg=float(poses.pitch_deg[k]), roll_deg=float(poses.roll_deg[k]),
            img_direction_deg=float(poses.img_direction_true_deg[k]), sigma_h_m=float(sigma_h[k]),
            sigma_v_m=float(sigma_v[k]), gnss_q=int(vehicle.quality[k]),
            antenna_easting=float(vehicle.position[k, 0]), antenna_northing=float(vehicle.position[k, 1]),
            antenna_height_m=float(vehicle.position[k, 2]), time_source=timing.source,
            time_offset_s=total_offset, height_exported_m=float(exported_height[k]), vertical_datum=datum.name))
    lens = None
    if camera_model is not None:
        lens = lens_tags(camera_model.fx, camera_model.fy, (info.width, info.height),
                         rig_camera.extra.get("sensor_width_mm"))
    job = ClipJob(video=info.path, camera=rig_camera.name, outdir=outdir, records=records, quality=int(quality),
                  make=str(rig_camera.extra.get("make", "Georig")),
                  model=str(rig_camera.extra.get("model", f"rig camera {rig_camera.name}")), lens=lens,
                  image_size=(info.width, info.height), undistort_model=camera_model if undistort else None,
                  image_model=_image_model(camera_model, undistort), include_angles=include_angles)
    budget, expected = _budget(info, interpolator, vehicle, sigma_h, offset_sigma_s)
    return ClipPlan(job=job, skipped=skipped, timing=timing, time_offset_s=total_offset,
                    span_utc=(float(times_all[0]), float(times_all[-1])), budget=budget,
                    expected_sigma_h_m=expected, warnings=warnings)


def _image_model(camera_model: CameraModel | None, undistort: bool) -> CameraModel | None:
    """The lens of the exported JPEGs: the calibration, or its pinhole without distortion when undistorted."""
    if camera_model is None or not undistort:
        return camera_model
    return CameraModel("pinhole", camera_model.image_size, camera_model.K, np.zeros(5))


def _budget(info: VideoInfo, interpolator: TrajectoryInterpolator, vehicle, sigma_h: np.ndarray,
            offset_sigma_s: float):
    """The clip's sync budget and expected horizontal 1-sigma (NaN when no frame has a pose)."""
    if not np.any(vehicle.valid):
        return None, float("nan")
    frame_interval = float(np.median(np.diff(info.frame_times_s))) if info.frame_count > 1 else 0.0
    t_traj = interpolator.trajectory.t_utc
    inside = (t_traj >= vehicle.t_utc[vehicle.valid].min()) & (t_traj <= vehicle.t_utc[vehicle.valid].max())
    steps = np.diff(t_traj[inside]) if np.count_nonzero(inside) > 1 else np.diff(t_traj)
    gnss_interval = float(np.median(steps))
    speed = float(np.percentile(vehicle.speed_mps[vehicle.valid], 95))
    budget = sync_uncertainty(frame_interval, gnss_interval, speed, clock_sigma_s=offset_sigma_s,
                              interpolation=interpolator.method)
    gnss = float(np.median(sigma_h[vehicle.valid]))
    return budget, float(np.hypot(gnss, budget.position_sigma_m))
