"""Control-point scenes with known truth for PnP and the rig solve (tests, benchmarks, the demo).

At the site of `core.synthetic.site` (UTM 17N near Columbus, Ohio: large coordinates, so that the centring of
the object coordinates matters), with its default cameras:
- `make_scene`: one camera seeing GCPs, noisy marks and blunders (PnP);
- `make_rig_scene`: a drive of the drive model (`RIG_DRIVE`: straight, a smooth 90-degree turn, straight, up a
  1 % grade, 5 Hz GNSS) with TeslaCam-like cameras mounted off their nominal lever arm and boresight
  (`MISMOUNT`), a clock offset, surveyed points beside the road and the marks a user would click in frames
  taken at 5 Hz.
The true poses and pixels are built with `core.synthetic.independent` (vectors and written-out lens formulas),
not with the rotations and the OpenCV projection the solvers use.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.camera import CameraModel
from core.rig import RigCamera
from core.synthetic.drive import DriveOptions, DriveTruth, camera_truth, default_rig, make_drive, video_frame_times
from core.synthetic.independent import boresight_axes, project, project_world, vehicle_axes
from core.synthetic.site import SITE, default_camera_model


@dataclass
class Scene:
    camera: CameraModel
    gcps: dict[str, np.ndarray]
    marks: list[tuple[str, float, float]]  # noisy (and blundered) marks
    R_world_camera: np.ndarray
    C_world: np.ndarray
    blunders: list[str]


def make_scene(seed: int, n_points: int = 12, noise_px: float = 0.4, blunder_px: float = 40.0,
               n_blunders: int = 1, camera: CameraModel | None = None, heading_grid_deg: float | None = None,
               max_range_m: float = 50.0) -> Scene:
    """A camera on a vehicle (slightly pitched, rolled and misaligned) within 50 m of the site's origin, seeing
    `n_points` GCPs at 5..max_range m; `camera` defaults to the site's pinhole."""
    rng = np.random.default_rng(seed)
    camera = camera or default_camera_model()
    heading = rng.uniform(0, 360) if heading_grid_deg is None else heading_grid_deg
    R_world_vehicle = vehicle_axes(heading, rng.uniform(-3, 3), rng.uniform(-2, 2))
    R_world_camera = R_world_vehicle @ boresight_axes(-rng.uniform(-3, 3), 0.0, 0.0)  # a small yaw misalignment
    C = SITE.origin_enh() + rng.uniform(-50, 50, 3)
    w, h = camera.image_size
    gcps, marks = {}, []
    while len(gcps) < n_points:
        depth = rng.uniform(5.0, max_range_m)
        X_camera = np.array([rng.uniform(-0.6, 0.6) * depth, rng.uniform(-0.4, 0.3) * depth, depth])
        X_world = C + R_world_camera @ X_camera
        uv = project_world(camera, X_world[None], R_world_camera, C)[0]
        if not (20 < uv[0] < w - 20 and 20 < uv[1] < h - 20):
            continue
        point_id = f"G{len(gcps) + 1}"
        gcps[point_id] = X_world
        noisy = uv + rng.normal(0.0, noise_px, 2)
        marks.append((point_id, float(noisy[0]), float(noisy[1])))
    blunders = []
    for k in rng.choice(n_points, size=n_blunders, replace=False):
        angle = rng.uniform(0, 2 * np.pi)
        point_id, u, v = marks[k]
        marks[k] = (point_id, u + blunder_px * np.cos(angle), v + blunder_px * np.sin(angle))
        blunders.append(point_id)
    return Scene(camera, gcps, marks, R_world_camera, C, blunders)


# --- a drive past surveyed points -------------------------------------------------------------------------------
RIG_DRIVE = DriveOptions(duration_s=20.0, speed_mps=12.0, heading_deg=60.0, turn_deg=90.0, turn_duration_s=6.0,
                         grade_percent=1.0, sigma_h_m=0.01, sigma_v_m=0.02, gcp_spacing_m=None)
# How each camera is really mounted against its nominal (TeslaCam-like) one: lever arm (m) and boresight (deg)
# differences, as a tape measure and a bracket leave them.
MISMOUNT = {"front": ([0.12, -0.04, -0.08], {"yaw": 2.1, "pitch": -1.4, "roll": 1.2}),
            "back": ([-0.15, 0.06, -0.12], {"yaw": 1.8, "pitch": 1.7, "roll": -0.9})}
FRAME_RATE_HZ = 5.0
FRAME_PHASE_S = 0.013   # frames are not on the GNSS epochs


@dataclass
class RigScene:
    drive: DriveTruth
    gcps: dict[str, np.ndarray]
    truth: dict          # camera name -> RigCamera (true)
    nominal: dict        # camera name -> RigCamera (the export's rig)
    frames: list[dict]   # frames.csv rows: image, camera, utc_s (nominal), true_t
    marks: dict          # image -> list of (id, u, v)
    camera: CameraModel
    offset_s: float      # true UTC = nominal + offset


def _mounted(nominal: RigCamera) -> RigCamera:
    lever, boresight = MISMOUNT[nominal.name]
    return RigCamera(nominal.name, lever_arm_m=nominal.lever_arm_m + lever,
                     boresight_deg={k: nominal.boresight_deg[k] + boresight[k] for k in boresight})


def make_rig_scene(seed: int = 0, offset_s: float = 0.1, noise_px: float = 0.5, n_gcps: int = 40,
                   max_marks_per_frame: int = 6, drive: DriveOptions = RIG_DRIVE, frame_step: int = 1,
                   camera_names=("front", "back")) -> RigScene:
    """The rig-solve scene (module docstring) on the drive `drive`: `n_gcps` points 4..12 m either side of the
    road and 0..3 m above it; every `frame_step`-th 5 Hz frame of each camera, stamped `offset_s` early, with up
    to `max_marks_per_frame` marks of the points 3..60 m ahead (`noise_px` noise)."""
    rng = np.random.default_rng(seed)
    truth_drive = make_drive(drive)
    camera = default_camera_model()
    nominals = {cam.name: cam for cam in default_rig(camera_names).cameras}
    truths = {name: _mounted(cam) for name, cam in nominals.items()}
    start = truth_drive.video_start_utc
    path = truth_drive.truth_at(start + rng.uniform(-1.0, truth_drive.duration_s + 1.0, n_gcps))
    side = rng.choice([-1.0, 1.0], n_gcps) * rng.uniform(4.0, 12.0, n_gcps)
    right = -path.R_world_vehicle[:, :, 1]
    xy = path.antenna[:, :2] + side[:, None] * right[:, :2]
    height = truth_drive.ground_height(xy[:, 0], xy[:, 1]) + rng.uniform(0.0, 3.0, n_gcps)
    gcps = {f"S{k + 1:02d}": np.array([xy[k, 0], xy[k, 1], height[k]]) for k in range(n_gcps)}
    ids = list(gcps)
    X = np.array([gcps[i] for i in ids])
    frames, marks = [], {}
    w, h = camera.image_size
    t_true = start + FRAME_PHASE_S + video_frame_times(truth_drive.duration_s, FRAME_RATE_HZ)
    sample = truth_drive.truth_at(t_true)
    for name in camera_names:
        poses = camera_truth(sample, truths[name])
        for k in range(0, len(t_true), frame_step):
            image = f"{name}/{name}_{k:04d}.jpg"
            frames.append({"image": image, "camera": name, "utc_s": t_true[k] - offset_s, "true_t": t_true[k],
                           "frame_index": k})
            X_camera = (X - poses.C_world[k]) @ poses.R_world_camera[k]
            uv = project(camera.model, camera.K, camera.dist, X_camera)
            visible = np.flatnonzero((X_camera[:, 2] > 3.0) & (X_camera[:, 2] < 60.0) & (uv[:, 0] > 10)
                                     & (uv[:, 0] < w - 10) & (uv[:, 1] > 10) & (uv[:, 1] < h - 10))
            if visible.size > max_marks_per_frame:
                visible = rng.choice(visible, max_marks_per_frame, replace=False)
            if visible.size:
                noisy = uv[visible] + rng.normal(0.0, noise_px, (visible.size, 2))
                marks[image] = [(ids[v], float(p[0]), float(p[1])) for v, p in zip(visible, noisy)]
    return RigScene(truth_drive, gcps, truths, nominals, frames, marks, camera, offset_s)


def frame_records(scene: RigScene):
    from core.records.frames_csv import FrameRecord

    crs = scene.drive.options.site.crs
    return {f["image"]: FrameRecord(f["image"], f["camera"], utc_s=f["utc_s"], crs=crs, time_offset_s=0.0,
                                    line=k + 2) for k, f in enumerate(scene.frames)}


def marks_by_image(marks: dict):
    from core.records.marks import Mark

    return {image: [Mark(image, *m) for m in items] for image, items in marks.items()}


def exported_poses(scene: RigScene, interpolator, rig_camera: RigCamera, offset_s: float):
    """(frames, poses) of every frame of `rig_camera` as an export computes them with this rig camera and clock
    offset through `interpolator` (`core.georef.camera_pose.camera_poses`): what a rig solve is judged by."""
    from core.georef.camera_pose import camera_poses

    frames = [f for f in scene.frames if f["camera"] == rig_camera.name]
    vehicle = interpolator.vehicle_poses(np.array([f["utc_s"] for f in frames]) + offset_s)
    return frames, camera_poses(vehicle, rig_camera)


def interpolator_for(drive: DriveTruth):
    """The trajectory interpolator an export of this drive would use (the export's defaults, 1 s gaps)."""
    from core.georef.interpolate import TrajectoryInterpolator

    return TrajectoryInterpolator(drive.trajectory(), drive.crs, max_gap_s=1.0)
