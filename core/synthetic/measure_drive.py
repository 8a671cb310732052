"""A synthetic drive past surveyed points, with known truth and errors drawn from a stated `ErrorModel`.

For tests, benchmarks and demos of `georig measure` / `georig accuracy`. A vehicle drives straight at constant
speed (the drive model of `core.synthetic.drive`, at its site); a front camera (the site's default pinhole, its
centre where the antenna is) takes frames at `fps`; points stand beside the road. The frames
written to frames.csv carry the *estimated* poses (truth + errors drawn exactly as the error model describes:
time-correlated GNSS, one clock offset per video, one lever-arm and boresight error per camera, per-frame
attitude), the marks are projections of the true points through the *true* poses plus pixel noise. So the
measured points should scatter about the truth as their covariances say (NEES ~ chi-square, 3 dof). The true
poses and pixels are built with `core.synthetic.independent`, not with the solvers' rotations and projection.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from core.camera import CameraModel
from core.fileio import atomic_write_json
from core.geo.crs import ProjectedCRS
from core.geo.rotations import opk_from_R_world_camera, ypr_from_R_world_camera
from core.measure.errors import CameraCommonErrors, ErrorModel
from core.records.frames_csv import FrameRecord, write_frames_csv
from core.records.marks import Mark, write_marks
from core.rig import Rig, RigCamera
from core.synthetic.drive import make_drive, video_frame_times, write_points_csv
from core.synthetic.independent import project_world
from core.synthetic.site import default_camera_model

CAMERA = "front"


@dataclass
class DriveSpec:
    seed: int = 0
    n_points: int = 12
    speed_mps: float = 8.0
    fps: float = 5.0
    heading_deg: float = 35.0            # true
    clip_s: float = 6.0                  # one video per clip (its own clock offset)
    camera_height_m: float = 1.6
    boresight_deg: tuple[float, float, float] = (0.0, -6.0, 0.0)   # yaw, pitch, roll
    range_m: tuple[float, float] = (10.0, 20.0)                   # ranges at which a point is marked
    lateral_m: tuple[float, float] = (3.0, 7.0)
    side: str = "both"                   # which side of the road the points stand: both, left, right
    max_rays: int = 6
    image_size: tuple[int, int] = (1280, 960)
    sigma_h_m: float = 0.010             # horizontal RMS: E and N each sigma_h / sqrt(2)
    sigma_v_m: float = 0.020
    sigma_attitude_deg: float = 0.03
    sigma_time_s: float = 0.002
    sigma_mark_px: float = 0.7
    gnss_correlation_s: float = 30.0
    common_clock: bool = True            # one clock offset per clip (else independent frame times)
    sigma_lever_m: tuple[float, float, float] = (0.004, 0.004, 0.004)
    sigma_boresight_deg: tuple[float, float, float] = (0.02, 0.02, 0.02)
    bad_mark_px: float = 0.0             # > 0: one mark of the first point is off by this many pixels
    write_sigma_columns: bool = True     # write sigma_attitude_deg / sigma_time_s into frames.csv


@dataclass
class SyntheticDrive:
    spec: DriveSpec
    camera: CameraModel
    truth: dict[str, np.ndarray]          # id -> (E, N, h)
    frames_csv: Path
    marks_csv: Path
    calib_json: Path
    truth_csv: Path
    model: ErrorModel                     # the error model the errors were drawn from
    bad_mark_image: str = ""
    mark_count: dict[str, int] = field(default_factory=dict)


def error_model_for(spec: DriveSpec) -> ErrorModel:
    return ErrorModel(sigma_mark_px=spec.sigma_mark_px, sigma_attitude_deg=spec.sigma_attitude_deg,
                      sigma_time_s=spec.sigma_time_s, gnss_correlation_s=spec.gnss_correlation_s,
                      common_clock=spec.common_clock,
                      cameras={CAMERA: CameraCommonErrors(
                          np.array(spec.sigma_lever_m), np.array(spec.sigma_boresight_deg),
                          dict(zip(("yaw", "pitch", "roll"), spec.boresight_deg)))})


def simulate_drive(out_dir: str | Path, spec: DriveSpec | None = None) -> SyntheticDrive:
    """Write frames.csv, marks.csv, calib.json and truth.csv into `out_dir`; return them with the truth."""
    spec = spec or DriveSpec()
    out = Path(out_dir)
    rng = np.random.default_rng(spec.seed)
    camera = default_camera_model(spec.image_size)
    w, h = spec.image_size
    model = error_model_for(spec)

    # Route: straight, constant speed; long enough for every point. The lever arm is folded into the antenna
    # track: the camera centre is what is exported.
    spacing = 9.0
    route_len = spacing * spec.n_points + spec.range_m[1] + 10.0
    rig = Rig([RigCamera(CAMERA, boresight_deg=dict(zip(("yaw", "pitch", "roll"), spec.boresight_deg)))])
    drive = make_drive("straight", duration_s=route_len / spec.speed_mps, speed_mps=spec.speed_mps,
                       heading_deg=spec.heading_deg, antenna_height_m=spec.camera_height_m, gcp_spacing_m=None,
                       rig=rig)
    crs = drive.crs
    t = video_frame_times(drive.duration_s, spec.fps)
    sample = drive.truth_at(drive.video_start_utc + t)
    C_true = sample.cameras[CAMERA].C_world
    R_world_camera_true = sample.cameras[CAMERA].R_world_camera[0]  # a straight level drive: one attitude
    R_world_vehicle = sample.R_world_vehicle[0]
    forward, left = R_world_vehicle[:, 0], R_world_vehicle[:, 1]
    velocity = spec.speed_mps * forward
    origin = np.array(drive.ground[:3])  # the road under the antenna at the first frame

    # Errors of the estimated poses.
    n = len(t)
    corr = np.exp(-np.abs(t[:, None] - t[None, :]) / spec.gnss_correlation_s) if spec.gnss_correlation_s > 0 \
        else np.eye(n)
    L = np.linalg.cholesky(corr + 1e-12 * np.eye(n))
    sigma_axis = spec.sigma_h_m / math.sqrt(2.0)
    gnss = np.column_stack([sigma_axis * L @ rng.standard_normal(n), sigma_axis * L @ rng.standard_normal(n),
                            spec.sigma_v_m * L @ rng.standard_normal(n)])
    video_of = (t // spec.clip_s).astype(int)
    clock = rng.normal(0.0, spec.sigma_time_s, video_of.max() + 1)[video_of] if spec.common_clock else \
        rng.normal(0.0, spec.sigma_time_s, n)
    lever_error = R_world_vehicle @ (np.array(spec.sigma_lever_m) * rng.standard_normal(3))
    common = model.camera(CAMERA)
    bore_theta = np.linalg.cholesky(common.boresight_cov_camera() + 1e-30 * np.eye(3)) @ rng.standard_normal(3)
    C_est = C_true + gnss + np.outer(clock, velocity) + lever_error
    att_sigma = math.radians(spec.sigma_attitude_deg)
    R_est = [R_world_camera_true @ Rotation.from_rotvec(att_sigma * rng.standard_normal(3) + bore_theta).as_matrix()
             for _ in range(n)]

    # Points beside the road.
    truth: dict[str, np.ndarray] = {}
    for k in range(spec.n_points):
        along = spec.range_m[1] + 5.0 + spacing * k + rng.uniform(-2.0, 2.0)
        sign = {"left": 1, "right": -1}.get(spec.side, 1 if k % 2 else -1)
        side = rng.uniform(*spec.lateral_m) * sign
        truth[f"P{k + 1:02d}"] = origin + along * forward + side * left + [0.0, 0.0, rng.uniform(-0.2, 0.4)]

    images = [f"{CAMERA}_{i:05d}.jpg" for i in range(n)]
    marks_rows, counts, bad_image = [], {}, ""
    for index, (pid, X) in enumerate(truth.items()):
        ranges = np.linalg.norm(X - C_true, axis=1)
        candidates = [i for i in range(n) if spec.range_m[0] <= ranges[i] <= spec.range_m[1]]
        seen = []
        for i in candidates:
            uv = project_world(camera, X, R_world_camera_true, C_true[i])[0]
            if np.all(np.isfinite(uv)) and 20 <= uv[0] <= w - 20 and 20 <= uv[1] <= h - 20:
                seen.append((i, uv))
        if len(seen) > spec.max_rays:
            pick = np.linspace(0, len(seen) - 1, spec.max_rays).round().astype(int)
            seen = [seen[j] for j in pick]
        for j, (i, uv) in enumerate(seen):
            noisy = uv + rng.normal(0.0, spec.sigma_mark_px, 2)
            if spec.bad_mark_px > 0 and index == 0 and j == len(seen) // 2:
                noisy = noisy + [spec.bad_mark_px, -0.5 * spec.bad_mark_px]
                bad_image = images[i]
            marks_rows.append((images[i], pid, noisy[0], noisy[1]))
        counts[pid] = len(seen)

    out.mkdir(parents=True, exist_ok=True)
    frames_csv, marks_csv = out / "frames.csv", out / "marks.csv"
    calib_json, truth_csv = out / "calib.json", out / "truth.csv"
    write_frames_csv(frames_csv, _frame_records(spec, images, video_of, sample, C_est, R_est, crs))
    write_marks(marks_csv, [Mark(image, pid, float(u), float(v)) for image, pid, u, v in marks_rows])
    document = {"format": "georig-calibration", "version": 1, **camera.to_dict(), "rmse_px": spec.sigma_mark_px}
    atomic_write_json(calib_json, document)
    write_points_csv(truth_csv, truth)
    return SyntheticDrive(spec, camera, truth, frames_csv, marks_csv, calib_json, truth_csv, model, bad_image,
                          counts)


def _frame_records(spec, images, video_of, sample, C_est, R_est, crs: ProjectedCRS) -> list[FrameRecord]:
    """The frames.csv rows: the estimated poses, as an export would write them (times: the true ones)."""
    records = []
    t = sample.t_utc - sample.t_utc[0]
    for i, image in enumerate(images):
        lat, lon = crs.to_geographic(C_est[i, 0], C_est[i, 1])
        gamma = float(crs.meridian_convergence_deg(lat, lon))
        omega, phi, kappa = opk_from_R_world_camera(R_est[i])
        yaw, pitch, roll = ypr_from_R_world_camera(R_est[i], gamma)
        video_time_s = float(t[i] - video_of[i] * spec.clip_s)
        sigmas = ({"sigma_attitude_deg": spec.sigma_attitude_deg, "sigma_time_s": spec.sigma_time_s}
                  if spec.write_sigma_columns else {})
        records.append(FrameRecord(
            image=image, camera=CAMERA, video=f"clip{video_of[i]:03d}.mp4",
            frame_index=int(round(video_time_s * spec.fps)), video_time_s=video_time_s, utc_s=float(sample.t_utc[i]),
            lat=float(lat), lon=float(lon), height_m=float(C_est[i, 2]), easting=float(C_est[i, 0]),
            northing=float(C_est[i, 1]), crs=crs.name, heading_deg=float(sample.heading_true_deg[i]),
            omega_deg=omega, phi_deg=phi, kappa_deg=kappa, yaw_deg=yaw, pitch_deg=pitch, roll_deg=roll,
            sigma_h_m=spec.sigma_h_m, sigma_v_m=spec.sigma_v_m, gnss_q=1, **sigmas))
    return records
