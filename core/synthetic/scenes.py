"""Synthetic control-point data with known truth, for the tests, the benchmarks and the demo.

Everything is in UTM 17N near Columbus, Ohio (eastings near 3.3e5, northings near 4.43e6, so that the centring
of the object coordinates matters):
- `make_scene`: one camera seeing GCPs, noisy marks and blunders (PnP);
- `Drive` / `make_drive`: an analytic drive (straight, a 90-degree turn, straight) and its 5 Hz trajectory;
- `make_rig_scene`: that drive with misaligned rig cameras, a lever arm, a clock offset, surveyed points and
  the marks a user would click in the exported frames.
The true poses and pixels are built with `core.synthetic.independent` (vectors and written-out lens formulas),
not with the rotations and the OpenCV projection the solvers use.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.camera import CameraModel
from core.geo.crs import ProjectedCRS
from core.synthetic.independent import boresight_axes, project, project_world, vehicle_axes

UTM17N = "EPSG:32617"
COLUMBUS_LAT, COLUMBUS_LON = 40.0011, -83.0154


@dataclass
class Scene:
    camera: CameraModel
    gcps: dict[str, np.ndarray]
    marks: list[tuple[str, float, float]]  # noisy (and blundered) marks
    R_world_camera: np.ndarray
    C_world: np.ndarray
    blunders: list[str]


def pinhole_camera() -> CameraModel:
    return CameraModel("pinhole", (1280, 960), [[1010.0, 0, 645.0], [0, 1005.0, 478.0], [0, 0, 1]],
                       [-0.21, 0.06, 0.0008, -0.0004, -0.01])


def fisheye_camera() -> CameraModel:
    return CameraModel("fisheye", (1280, 960), [[520.0, 0, 641.0], [0, 520.0, 482.0], [0, 0, 1]],
                       [0.05, -0.01, 0.003, -0.001])


def camera_centre_utm() -> np.ndarray:
    e, n = ProjectedCRS(UTM17N).to_projected(COLUMBUS_LAT, COLUMBUS_LON)
    return np.array([e, n, 221.7])


def make_scene(seed: int, n_points: int = 12, noise_px: float = 0.4, blunder_px: float = 40.0,
               n_blunders: int = 1, camera: CameraModel | None = None, heading_grid_deg: float | None = None,
               max_range_m: float = 50.0) -> Scene:
    """A camera on a vehicle (slightly pitched, rolled and misaligned) seeing `n_points` GCPs at 5..max_range m."""
    rng = np.random.default_rng(seed)
    camera = camera or pinhole_camera()
    heading = rng.uniform(0, 360) if heading_grid_deg is None else heading_grid_deg
    R_world_vehicle = vehicle_axes(heading, rng.uniform(-3, 3), rng.uniform(-2, 2))
    R_world_camera = R_world_vehicle @ boresight_axes(-rng.uniform(-3, 3), 0.0, 0.0)  # a small yaw misalignment
    C = camera_centre_utm() + rng.uniform(-50, 50, 3)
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


# --- a synthetic drive past surveyed points ---------------------------------------------------------------------
@dataclass
class Drive:
    """An analytic drive in UTM 17N: straight, a smooth 90-degree turn (heading rate rising and falling like
    1 - cos, as a steering wheel turns), straight; constant speed, a constant grade; 5 Hz GNSS.

    `pose(t)` is the true vehicle pose at true UTC t: antenna (E, N, h), grid heading (deg), pitch (deg).
    """

    t0: float
    duration_s: float
    speed_mps: float
    start_enh: np.ndarray
    heading0_grid_deg: float
    turn_deg: float       # + right, - left; 0: a straight drive
    turn_start_s: float
    turn_duration_s: float
    grade: float          # vertical slope (dh / ds)
    margin_s: float = 3.0
    arc: bool = False     # True: a circular arc (heading linear in time, curvature jumps at both ends)

    def __post_init__(self):
        # Dense integration of the heading (1 ms steps) gives the track; poses in between are interpolated.
        self._t = np.arange(-self.margin_s, self.duration_s + self.margin_s + 1e-9, 1e-3)
        self._heading = self._heading_at(self._t)
        psi = np.radians(self._heading)
        ve, vn = self.speed_mps * np.sin(psi), self.speed_mps * np.cos(psi)
        dt = np.diff(self._t)
        e = np.concatenate([[0.0], np.cumsum(0.5 * (ve[1:] + ve[:-1]) * dt)])
        n = np.concatenate([[0.0], np.cumsum(0.5 * (vn[1:] + vn[:-1]) * dt)])
        zero = np.searchsorted(self._t, 0.0)
        self._e = self.start_enh[0] + e - e[zero]
        self._n = self.start_enh[1] + n - n[zero]

    def _heading_at(self, rel_t):
        x = np.clip((rel_t - self.turn_start_s) / self.turn_duration_s, 0.0, 1.0)
        step = x if self.arc else x - np.sin(2 * np.pi * x) / (2 * np.pi)
        return self.heading0_grid_deg + self.turn_deg * step

    def pose(self, t):
        rel = np.atleast_1d(np.asarray(t, float)) - self.t0
        e = np.interp(rel, self._t, self._e)
        n = np.interp(rel, self._t, self._n)
        heading = self._heading_at(rel)
        height = self.start_enh[2] + self.grade * self.speed_mps * rel
        pitch = np.full_like(rel, np.degrees(np.arctan(self.grade)))
        return np.column_stack([e, n, height]), np.mod(heading, 360.0), pitch

    def trajectory(self, rate_hz: float = 5.0):
        from core.trajectory.model import Quality, Trajectory

        t = self.t0 - self.margin_s + 0.5 + np.arange(0, self.duration_s + 2 * self.margin_s - 1.0 + 1e-9,
                                                      1.0 / rate_hz)
        enh, _, _ = self.pose(t)
        lat, lon = ProjectedCRS(UTM17N).to_geographic(enh[:, 0], enh[:, 1])
        n = len(t)
        return Trajectory(t, np.asarray(lat), np.asarray(lon), enh[:, 2], np.full(n, int(Quality.FIX)),
                          np.full(n, 0.01), np.full(n, 0.02), format="synthetic", time_scale="UTC")


def make_drive(t0: float = 1_780_000_000.0, turn_deg: float = 90.0, arc: bool = False) -> Drive:
    e, n, h = camera_centre_utm()
    return Drive(t0=t0, duration_s=20.0, speed_mps=12.0, start_enh=np.array([e, n, h]), heading0_grid_deg=62.0,
                 turn_deg=turn_deg, turn_start_s=7.0, turn_duration_s=6.0, grade=0.01, arc=arc)


@dataclass
class RigScene:
    drive: Drive
    gcps: dict[str, np.ndarray]
    truth: dict          # camera name -> RigCamera (true)
    nominal: dict        # camera name -> RigCamera (the export's rig)
    frames: list[dict]   # frames.csv rows: image, camera, utc_s (nominal), true_t
    marks: dict          # image -> list of (id, u, v)
    camera: CameraModel
    offset_s: float      # true UTC = nominal + offset


def make_rig_scene(seed: int = 0, offset_s: float = 0.1, noise_px: float = 0.5, n_gcps: int = 40,
                   max_marks_per_frame: int = 6, drive: Drive | None = None, frame_step: int = 1,
                   camera_names=("front", "rear")) -> RigScene:
    from core.rig import RigCamera

    rng = np.random.default_rng(seed)
    drive = drive or make_drive()
    camera = pinhole_camera()
    truths = {
        "front": RigCamera("front", lever_arm_m=np.array([0.92, -0.04, -0.38]),
                           boresight_deg={"yaw": 2.1, "pitch": -1.4, "roll": 1.2}),
        "rear": RigCamera("rear", lever_arm_m=np.array([-2.25, 0.06, -0.62]),
                          boresight_deg={"yaw": -178.2, "pitch": 1.7, "roll": -0.9}),
        "left": RigCamera("left", lever_arm_m=np.array([0.4, 0.95, -0.7]),
                          boresight_deg={"yaw": -133.0, "pitch": -2.5, "roll": 1.5}),
    }
    nominals = {
        "front": RigCamera("front", lever_arm_m=np.array([0.8, 0.0, -0.3])),
        "rear": RigCamera("rear", lever_arm_m=np.array([-2.1, 0.0, -0.5]),
                          boresight_deg={"yaw": 180.0, "pitch": 0.0, "roll": 0.0}),
        "left": RigCamera("left", lever_arm_m=np.array([0.5, 0.9, -0.6]),
                          boresight_deg={"yaw": -135.0, "pitch": 0.0, "roll": 0.0}),
    }
    # GCPs along the route, 4..12 m either side of the road, 0..3 m above it.
    path_t = drive.t0 + rng.uniform(-1.0, drive.duration_s + 1.0, n_gcps)
    enh, heading, _ = drive.pose(path_t)
    side = rng.choice([-1.0, 1.0], n_gcps) * rng.uniform(4.0, 12.0, n_gcps)
    psi = np.radians(heading)
    right = np.column_stack([np.cos(psi), -np.sin(psi)])
    gcps = {}
    for k in range(n_gcps):
        xy = enh[k, :2] + side[k] * right[k]
        gcps[f"S{k + 1:02d}"] = np.array([xy[0], xy[1], enh[k, 2] - 1.5 + rng.uniform(0.0, 3.0)])
    ids = list(gcps)
    X = np.array([gcps[i] for i in ids])
    frames, marks = [], {}
    w, h = camera.image_size
    n_frames = int(round(drive.duration_s * 5))
    for name in camera_names:
        truth = truths[name]
        for k in range(0, n_frames, frame_step):
            t_true = drive.t0 + 0.2 * k + 0.013
            antenna, head, pitch = drive.pose(t_true)
            R_world_vehicle = vehicle_axes(head[0], pitch[0], 0.0)
            C = antenna[0] + R_world_vehicle @ truth.lever_arm_m
            R_world_camera = R_world_vehicle @ boresight_axes(truth.boresight_deg["yaw"], truth.boresight_deg["pitch"],
                                                              truth.boresight_deg["roll"])
            image = f"{name}/{name}_{k:04d}.jpg"
            frames.append({"image": image, "camera": name, "utc_s": t_true - offset_s, "true_t": t_true,
                           "frame_index": k})
            X_camera = (X - C) @ R_world_camera
            uv = project(camera.model, camera.K, camera.dist, X_camera)
            visible = np.flatnonzero((X_camera[:, 2] > 3.0) & (X_camera[:, 2] < 60.0) & (uv[:, 0] > 10)
                                     & (uv[:, 0] < w - 10) & (uv[:, 1] > 10) & (uv[:, 1] < h - 10))
            if visible.size > max_marks_per_frame:
                visible = rng.choice(visible, max_marks_per_frame, replace=False)
            if visible.size:
                noisy = uv[visible] + rng.normal(0.0, noise_px, (visible.size, 2))
                marks[image] = [(ids[v], float(p[0]), float(p[1])) for v, p in zip(visible, noisy)]
    return RigScene(drive, gcps, {n: truths[n] for n in camera_names}, {n: nominals[n] for n in camera_names},
                    frames, marks, camera, offset_s)


def frame_records(scene: RigScene):
    from core.records.frames_csv import FrameRecord

    return {f["image"]: FrameRecord(f["image"], f["camera"], utc_s=f["utc_s"], crs=UTM17N, time_offset_s=0.0,
                                    line=k + 2) for k, f in enumerate(scene.frames)}


def marks_by_image(marks: dict):
    from core.records.marks import Mark

    return {image: [Mark(image, *m) for m in items] for image, items in marks.items()}


def interpolator_for(drive: Drive):
    """The trajectory interpolator an export of this drive would use (the export's defaults, 1 s gaps)."""
    from core.georef.interpolate import TrajectoryInterpolator

    return TrajectoryInterpolator(drive.trajectory(), ProjectedCRS(UTM17N), max_gap_s=1.0)
