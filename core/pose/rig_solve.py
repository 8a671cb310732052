"""Rig calibration from control points: boresight, lever arm and clock offset of each camera (a small bundle
adjustment with the GCPs and the GNSS trajectory fixed).

Model, for a mark of GCP X at distorted pixel uv in a frame with nominal UTC t (frames.csv `utc`):

    vehicle pose at t + dt:  antenna A, R_world_vehicle    (the trajectory interpolator)
    C_world    = A + R_world_vehicle @ lever_arm_m
    R_world_camera = R_world_vehicle @ R_vehicle_camera,   R_vehicle_camera = exp([delta]x) @ R_vehicle_camera_0
    uv_pred    = camera.project(R_world_camera.T @ (X - C_world))

Unknowns per camera: delta (3, rad, a small rotation in the vehicle frame on top of the initial boresight), the
lever arm (3, m; fixed with `fix_lever`) and dt (s, added to the nominal frame UTC). The initial boresight and
lever arm come from per-frame PnP (`core.pose.pnp`): R_vehicle_camera ~ chordal mean of
R_world_vehicle^T R_world_camera, lever ~ median of R_world_vehicle^T (C_pnp - A). The joint solve is robust
(`scipy.optimize.least_squares`, soft-L1 loss, then marks beyond the chi-square limit of the robust noise are
left out and the rest re-solved by plain least squares). Each mark is weighted by its a-priori 1-sigma: the
click noise plus the trajectory's own pose error in turns (`mark_sigmas_px`); when the marks cover a turn, one
more unknown models the smoothed tangent heading's error (see `_Model`), which would otherwise leak into dt.
The 1-sigma and the correlation matrix come from the Jacobian scaled by the a-posteriori noise (or the
frame-clustered sandwich covariance where larger); the verdict names the unknowns the data cannot separate
(for example lever x and the clock offset on a straight drive at constant speed).

Cameras share no unknowns (the trajectory is fixed), so each one is solved on its own.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import cv2
import numpy as np
from scipy.optimize import least_squares

from core.camera import CameraModel
from core.errors import GeorigInputError
from core.geo.rotations import boresight_from_R_vehicle_camera
from core.numbers import signed
from core.pose.pnp import POSE_OK, STATUS_OUTLIER, solve_image_pose
from core.progress import Progress, ensure_progress
from core.rig import Rig, RigCamera

PARAMETERS = ("yaw_deg", "pitch_deg", "roll_deg", "lever_x_m", "lever_y_m", "lever_z_m", "time_offset_s")
CORRELATION_LIMIT = 0.95        # above this |correlation| two unknowns are called inseparable
OUTLIER_CHI2_2DOF = 18.42       # chi-square (2 dof) at 1e-4: a mark's squared residual / noise^2 beyond this
LOSS_SCALE_SIGMA = 3.0          # soft-L1 scale of the robust passes, in a-priori sigmas
NOISE_FLOOR = 1.0               # floor of the noise factor (a-posteriori / a-priori sigma): marks are never
                                # assumed better than MARK_SIGMA_PX
# 1-sigma beyond which an unknown counts as not determined by the data (the verdict).
TOLERANCES = {"yaw_deg": 0.05, "pitch_deg": 0.05, "roll_deg": 0.05, "lever_x_m": 0.02, "lever_y_m": 0.02,
              "lever_z_m": 0.02, "time_offset_s": 0.005}
MAX_OFFSET_CHANGE_S = 1.0       # the clock offset is searched within +/- this of the export's offset
BEHIND_CAMERA_RESIDUAL_PX = 1000.0
# Weights. A mark's 1-sigma (pixels) is sqrt(s_mark^2 + (f * s_attitude)^2 + (f * s_position / depth)^2):
# the click noise, plus the error of the vehicle pose that a GNSS trajectory gives in turns. A heading taken
# from the track's tangent is smoothed over a few epochs, so it errs in proportion to the heading acceleration
# (about 0.35 deg at 16 deg/s^2 with 5 Hz epochs); linear interpolation cuts the arc by v^2 dt^2 / (8 r).
MARK_SIGMA_PX = 0.5
HEADING_ACCELERATION_ERROR_S2 = 0.025   # deg of heading error per deg/s^2 of heading acceleration
HEADING_DIFFERENCE_S = 0.2              # time step of the heading derivatives
MIN_TURN_ACCELERATION_DEG_S2 = 2.0      # frames beyond this heading acceleration count as "in a turn"

VehiclePoseFunction = Callable[[np.ndarray], object]  # t_utc (N,) -> object with position, R_world_vehicle, valid


@dataclass
class CameraObservations:
    """The marks of one camera: per mark its frame (index into the frame arrays), GCP and pixel."""

    frame_images: list[str]
    frame_times_s: np.ndarray    # (F,) nominal UTC, POSIX s
    frame_of_mark: np.ndarray    # (M,) int
    X_world: np.ndarray          # (M, 3) GCP E, N, h
    uv: np.ndarray               # (M, 2) distorted pixels
    ids: list[str]               # (M,) GCP ids

    def select_frames(self, keep: np.ndarray) -> "CameraObservations":
        keep = np.asarray(keep, dtype=bool)
        new_index = np.cumsum(keep) - 1
        marks = keep[self.frame_of_mark]
        return CameraObservations([img for img, k in zip(self.frame_images, keep) if k], self.frame_times_s[keep],
                                  new_index[self.frame_of_mark[marks]], self.X_world[marks], self.uv[marks],
                                  [i for i, m in zip(self.ids, marks) if m])


@dataclass
class RigCameraSolution:
    """The solved rig camera. Angles in degrees, lengths in metres, times in seconds."""

    name: str
    R_vehicle_camera: np.ndarray
    boresight_deg: dict[str, float]
    lever_arm_m: np.ndarray
    time_offset_change_s: float       # dt: added to the frames.csv UTC
    time_offset_s: float              # the rig's new time_offset_s (the export's offset + dt)
    std: dict[str, float]
    correlation: np.ndarray           # over `parameters`
    parameters: list[str]
    condition_number: float
    separable: bool
    verdict: str
    residuals: dict
    outliers: list[dict]
    frames: list[dict]
    initial: dict
    fixed_lever: bool
    heading_smoothing_s2: float | None = None  # the trajectory's fitted heading error per heading acceleration
    warnings: list[str] = field(default_factory=list)

    def extra(self) -> dict:
        """What goes into the rig camera's `extra` (rig.json): 1-sigma, residuals, correlation, verdict."""
        return {"std": {k: round(float(v), 6) for k, v in self.std.items()},
                "rig_solve": {"verdict": self.verdict, "separable": self.separable,
                              "condition_number": round(float(self.condition_number), 3),
                              "correlation": {"parameters": self.parameters,
                                              "matrix": np.round(self.correlation, 4).tolist()},
                              "time_offset_change_s": round(self.time_offset_change_s, 6),
                              "fixed_lever": self.fixed_lever, "residuals": self.residuals,
                              "outliers": self.outliers, "frames": self.frames, "initial": self.initial,
                              "trajectory_heading_smoothing_s2": (None if self.heading_smoothing_s2 is None
                                                                  else round(self.heading_smoothing_s2, 5)),
                              "warnings": self.warnings}}


# --- helpers -----------------------------------------------------------------------------------------------------
def _rotation(rotvec: np.ndarray) -> np.ndarray:
    R, _ = cv2.Rodrigues(np.asarray(rotvec, dtype=np.float64).reshape(3, 1))
    return R


def mean_rotation(rotations: np.ndarray) -> np.ndarray:
    """Chordal L2 mean of rotations (K, 3, 3): the rotation nearest to their sum."""
    U, _, Vt = np.linalg.svd(np.sum(rotations, axis=0))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return U @ D @ Vt


def robust_mean_rotation(rotations: np.ndarray, inlier_deg: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """(mean, inlier mask) of rotations (K, 3, 3) with gross outliers (a PnP that flipped) left out: the
    medoid (the rotation with the least summed chordal distance to the others), then the chordal mean of
    those within `inlier_deg` of it."""
    flat = rotations.reshape(len(rotations), 9)
    distances = np.linalg.norm(flat[:, None, :] - flat[None, :, :], axis=2)
    medoid = rotations[int(np.argmin(distances.sum(axis=1)))]
    chord_limit = 2.0 * math.sqrt(2.0) * math.sin(math.radians(inlier_deg) / 2.0)
    inliers = np.linalg.norm(flat - medoid.reshape(9), axis=1) <= chord_limit
    return mean_rotation(rotations[inliers]), inliers


def _robust_sigma(norms: np.ndarray) -> float:
    """Per-axis noise from the median of 2-D residual norms (Rayleigh: median = 1.1774 sigma), floored."""
    if norms.size == 0:
        return NOISE_FLOOR
    return max(float(np.median(norms)) / math.sqrt(2.0 * math.log(2.0)), NOISE_FLOOR)


def _heading_acceleration_deg_s2(vehicle_poses: VehiclePoseFunction, t: np.ndarray) -> np.ndarray | None:
    """d2(heading)/dt2 (deg/s^2) of the trajectory at times t, by central differences (None: no headings)."""
    h = HEADING_DIFFERENCE_S
    poses = [vehicle_poses(t + shift) for shift in (-h, 0.0, h)]
    if not all(hasattr(vp, "heading_grid_deg") for vp in poses):
        return None
    heading = np.unwrap(np.radians(np.array([vp.heading_grid_deg for vp in poses], dtype=np.float64)), axis=0)
    return np.nan_to_num(np.degrees(heading[2] - 2 * heading[1] + heading[0]) / h ** 2)


def _Rz_stack(angles_deg: np.ndarray) -> np.ndarray:
    """Right-handed rotations about the world up axis, (N, 3, 3)."""
    a = np.radians(angles_deg)
    c, s = np.cos(a), np.sin(a)
    R = np.zeros((len(a), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1.0
    return R


class _Model:
    """Reprojection residuals of one camera's marks as a function of the unknowns.

    Parameter vector: delta (3, rad), lever arm (3, m; absent when fixed), dt (s), and, when the marks cover a
    turn, `c` (s^2): the trajectory's heading error per unit heading acceleration. Any symmetric smoothing of
    the track (moving averages, chord windows) makes the tangent heading err by about c * d2(heading)/dt2,
    opposite in sign at the entry and exit of a turn; left unmodelled it leaks into dt, which the turn's heading
    change is what separates from the lever arm at constant speed. The vehicle heading used is
    heading_trajectory - c * d2(heading)/dt2.
    """

    def __init__(self, camera: CameraModel, obs: CameraObservations, vehicle_poses: VehiclePoseFunction,
                 R_vehicle_camera_0: np.ndarray, lever_fixed: np.ndarray | None, fit_heading_smoothing: bool):
        self.camera, self.obs, self.vehicle_poses = camera, obs, vehicle_poses
        self.R0 = R_vehicle_camera_0
        self.lever_fixed = lever_fixed
        self.fit_heading_smoothing = fit_heading_smoothing
        self._cache: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray | None]] = {}

    @property
    def names(self) -> list[str]:
        """Internal parameter names, in vector order."""
        names = ["delta_x", "delta_y", "delta_z"]
        if self.lever_fixed is None:
            names += ["lever_x_m", "lever_y_m", "lever_z_m"]
        names.append("time_offset_s")
        if self.fit_heading_smoothing:
            names.append("heading_smoothing_s2")
        return names

    @property
    def n_params(self) -> int:
        return len(self.names)

    def unpack(self, p: np.ndarray):
        """(delta, lever, dt, c) from the parameter vector."""
        delta = p[:3]
        lever = self.lever_fixed if self.lever_fixed is not None else p[3:6]
        k = 3 if self.lever_fixed is not None else 6
        c = float(p[k + 1]) if self.fit_heading_smoothing else 0.0
        return delta, np.asarray(lever, dtype=np.float64), float(p[k]), c

    def pack(self, delta, lever, dt, c=0.0) -> np.ndarray:
        parts = [np.asarray(delta, float)]
        if self.lever_fixed is None:
            parts.append(np.asarray(lever, float))
        parts.append([dt])
        if self.fit_heading_smoothing:
            parts.append([c])
        return np.concatenate(parts)

    def frame_poses(self, dt: float):
        """(antenna (F, 3), R_world_vehicle (F, 3, 3), heading acceleration (F,) or None) at nominal + dt."""
        key = float(dt)
        if key not in self._cache:
            if len(self._cache) > 64:
                self._cache.clear()
            t = self.obs.frame_times_s + key
            if self.fit_heading_smoothing:  # one interpolation for t and t +/- h
                h = HEADING_DIFFERENCE_S
                vp = self.vehicle_poses(np.concatenate([t, t - h, t + h]))
                n = len(t)
                heading = np.unwrap(np.radians(np.asarray(vp.heading_grid_deg, float).reshape(3, n)), axis=0)
                acceleration = np.nan_to_num(np.degrees(heading[2] - 2 * heading[0] + heading[1]) / h ** 2)
                position, R = np.asarray(vp.position, float)[:n], np.asarray(vp.R_world_vehicle, float)[:n]
            else:
                vp = self.vehicle_poses(t)
                position, R, acceleration = np.asarray(vp.position, float), np.asarray(vp.R_world_vehicle, float), None
            self._cache[key] = (position, R, acceleration)
        return self._cache[key]

    def steps(self) -> np.ndarray:
        """Central-difference steps: 1e-6 rad, 0.1 mm, 1 ms, 1e-4 s^2. The time step must stay far above the
        float64 resolution of POSIX seconds (2.4e-7 s), which scipy's default relative step (1.5e-8) is not."""
        table = {"delta_x": 1e-6, "delta_y": 1e-6, "delta_z": 1e-6, "lever_x_m": 1e-4, "lever_y_m": 1e-4,
                 "lever_z_m": 1e-4, "time_offset_s": 1e-3, "heading_smoothing_s2": 1e-4}
        return np.array([table[name] for name in self.names])

    def jacobian(self, p: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """d(residuals[mask].ravel())/dp by central differences."""
        columns = []
        for k, h in enumerate(self.steps()):
            plus, minus = p.copy(), p.copy()
            plus[k] += h
            minus[k] -= h
            columns.append((self.residuals_px(plus)[mask].ravel() - self.residuals_px(minus)[mask].ravel())
                           / (2 * h))
        return np.column_stack(columns)

    def R_vehicle_camera(self, delta) -> np.ndarray:
        return _rotation(delta) @ self.R0

    def residuals_px(self, p: np.ndarray) -> np.ndarray:
        """(M, 2) predicted minus marked pixels; marks behind the camera get a large constant residual."""
        delta, lever, dt, c = self.unpack(p)
        antenna, R_world_vehicle, acceleration = self.frame_poses(dt)
        if acceleration is not None and c != 0.0:
            # heading_true = heading - c * acc; R_world_vehicle = Rz(90 - heading) ..., so Rz(+c * acc) first.
            R_world_vehicle = _Rz_stack(c * acceleration) @ R_world_vehicle
        f = self.obs.frame_of_mark
        R_world_vehicle_of_mark = R_world_vehicle[f]
        C = antenna[f] + R_world_vehicle_of_mark @ lever
        R_world_camera = R_world_vehicle_of_mark @ self.R_vehicle_camera(delta)
        X_camera = np.einsum("mji,mj->mi", R_world_camera, self.obs.X_world - C)  # R_world_camera^T (X - C)
        pred = self.camera.project(X_camera)
        out = pred - self.obs.uv
        bad = ~np.all(np.isfinite(out), axis=1)
        out[bad] = BEHIND_CAMERA_RESIDUAL_PX
        return out


def mark_sigmas_px(camera: CameraModel, obs: CameraObservations, vehicle_poses: VehiclePoseFunction,
                   gnss_interval_s: float) -> np.ndarray:
    """A-priori 1-sigma (pixels) of each mark: click noise plus the trajectory's pose error in turns (see the
    constants above). Without heading information in the vehicle poses, the click noise alone."""
    h = HEADING_DIFFERENCE_S
    t = obs.frame_times_s
    poses = [vehicle_poses(t + shift) for shift in (-h, 0.0, h)]
    if not all(hasattr(vp, "heading_grid_deg") and hasattr(vp, "speed_mps") for vp in poses):
        return np.full(len(obs.ids), MARK_SIGMA_PX)
    heading = np.unwrap(np.radians(np.array([vp.heading_grid_deg for vp in poses])), axis=0)
    rate = (heading[2] - heading[0]) / (2 * h)                          # rad/s
    acceleration = np.degrees(heading[2] - 2 * heading[1] + heading[0]) / h ** 2  # deg/s^2
    attitude_rad = np.radians(HEADING_ACCELERATION_ERROR_S2 * np.abs(acceleration))
    speed = np.asarray(poses[1].speed_mps, dtype=np.float64)
    chord_m = speed * np.abs(rate) * gnss_interval_s ** 2 / 8.0  # v^2 dt^2 / (8 r), with r = v / rate
    f = math.sqrt(camera.fx * camera.fy)
    antenna = np.asarray(poses[1].position, dtype=np.float64)[obs.frame_of_mark]
    depth = np.maximum(np.linalg.norm(obs.X_world - antenna, axis=1), 1.0)
    fm = obs.frame_of_mark
    sigma2 = MARK_SIGMA_PX ** 2 + (f * attitude_rad[fm]) ** 2 + (f * chord_m[fm] / depth) ** 2
    return np.sqrt(np.nan_to_num(sigma2, nan=MARK_SIGMA_PX ** 2))


def _initial_from_pnp(camera: CameraModel, obs: CameraObservations, vehicle_poses: VehiclePoseFunction,
                      nominal: RigCamera, warnings: list[str]):
    """(R_vehicle_camera, lever, PnP outlier mask, summary) from per-frame PnP; the nominal rig if none solves."""
    antenna, R_world_vehicle = (np.asarray(a, float) for a in _positions(vehicle_poses, obs.frame_times_s))
    rotations, levers, skipped = [], [], []
    outlier = np.zeros(len(obs.ids), dtype=bool)
    for k, image in enumerate(obs.frame_images):
        rows = np.flatnonzero(obs.frame_of_mark == k)
        if rows.size < 5:  # 4 points fix a pose but cannot test a blunder
            continue
        gcps = {obs.ids[r]: obs.X_world[r] for r in rows}
        marks = [(obs.ids[r], obs.uv[r, 0], obs.uv[r, 1]) for r in rows]
        try:
            pose = solve_image_pose(camera, gcps, marks, image=image)
        except GeorigInputError as exc:  # degenerate in this frame: the joint solve still uses its marks
            skipped.append(exc.message)
            continue
        if pose.status != POSE_OK:
            skipped.append(f"{image}: {pose.message}")
            continue
        for r, point in zip(rows, pose.points):
            outlier[r] = point.status == STATUS_OUTLIER
        rotations.append(R_world_vehicle[k].T @ pose.R_world_camera)
        levers.append(R_world_vehicle[k].T @ (pose.position - antenna[k]))
    if skipped:
        warnings.append(f"initial PnP failed in {len(skipped)} frame(s) (their marks still count in the joint "
                        f"solve), e.g. {skipped[0]}")
    if not rotations:
        warnings.append("no frame gave an initial PnP (5 or more marks needed): starting from the nominal rig")
        return nominal.R_vehicle_camera, np.asarray(nominal.lever_arm_m, float), outlier, {"pnp_frames": 0}
    R0, consistent = robust_mean_rotation(np.array(rotations))
    spread = max(math.degrees(np.linalg.norm(cv2.Rodrigues(R @ R0.T)[0])) for R in np.array(rotations)[consistent])
    lever0 = np.median(np.array(levers)[consistent], axis=0)
    if not consistent.all():
        warnings.append(f"initial PnP: {int((~consistent).sum())} of {len(rotations)} frame(s) disagree with the "
                        "others by more than 3 deg and were left out of the initial guess")
    summary = {"pnp_frames": len(rotations), "pnp_frames_used": int(consistent.sum()),
               "boresight_deg": boresight_from_R_vehicle_camera(R0),
               "lever_arm_m": [round(float(v), 4) for v in lever0], "max_boresight_spread_deg": round(spread, 4)}
    return R0, lever0, outlier, summary


def _positions(vehicle_poses: VehiclePoseFunction, t: np.ndarray):
    vp = vehicle_poses(t)
    return vp.position, vp.R_world_vehicle


def _usable_frames(obs: CameraObservations, vehicle_poses: VehiclePoseFunction, warnings: list[str]):
    """Frames whose vehicle pose is valid for every offset change within +/- MAX_OFFSET_CHANGE_S."""
    keep = np.ones(len(obs.frame_images), dtype=bool)
    reasons = {}
    for shift in (-MAX_OFFSET_CHANGE_S, 0.0, MAX_OFFSET_CHANGE_S):
        vp = vehicle_poses(obs.frame_times_s + shift)
        valid = np.asarray(vp.valid, dtype=bool)
        for k in np.flatnonzero(~valid & keep):
            reasons[obs.frame_images[k]] = getattr(vp, "reason", [""] * len(valid))[k] or "no vehicle pose"
        keep &= valid
    if reasons:
        sample = ", ".join(f"{img} ({why})" for img, why in list(reasons.items())[:3])
        warnings.append(f"{len(reasons)} marked frame(s) left out: no vehicle pose within "
                        f"{MAX_OFFSET_CHANGE_S:.0f} s of their time, e.g. {sample}")
    return keep


def _angle_jacobian(R0: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """d(yaw, pitch, roll)/d(delta) in degrees per radian (3x3), by central differences."""
    J = np.zeros((3, 3))
    h = 1e-6
    for k in range(3):
        d = np.zeros(3)
        d[k] = h
        plus = boresight_from_R_vehicle_camera(_rotation(delta + d) @ R0)
        minus = boresight_from_R_vehicle_camera(_rotation(delta - d) @ R0)
        for row, name in enumerate(("yaw", "pitch", "roll")):
            diff = (plus[name] - minus[name] + 180.0) % 360.0 - 180.0
            J[row, k] = diff / (2 * h)
    return J


def _inverse_normal(J: np.ndarray) -> np.ndarray:
    """(J^T J)^-1, computed on the unit-diagonal scaled matrix (pseudo-inverse if singular)."""
    N = J.T @ J
    d = np.sqrt(np.clip(np.diag(N), 1e-300, None))
    scaled = N / np.outer(d, d)
    try:
        inverse = np.linalg.inv(scaled)
    except np.linalg.LinAlgError:
        inverse = np.linalg.pinv(scaled)
    return inverse / np.outer(d, d)


def _frame_clustered_covariance(J: np.ndarray, r: np.ndarray, frame_of_mark: np.ndarray,
                                normal_inverse: np.ndarray) -> np.ndarray | None:
    """Cluster-robust (sandwich) covariance with the marks of each frame as one cluster:
    (J^T J)^-1 (sum_f J_f^T r_f r_f^T J_f) (J^T J)^-1 * F / (F - p). None with too few frames."""
    frames = np.repeat(frame_of_mark, 2)  # two residual rows per mark
    unique = np.unique(frames)
    n_params = J.shape[1]
    if len(unique) <= n_params + 1:
        return None
    meat = np.zeros((n_params, n_params))
    for f in unique:
        rows = frames == f
        score = J[rows].T @ r[rows]
        meat += np.outer(score, score)
    return normal_inverse @ meat @ normal_inverse * len(unique) / (len(unique) - n_params)


def _camera_centre_sigma_m(model: "_Model", p: np.ndarray, cov_internal: np.ndarray) -> float:
    """Worst 1-sigma (m, root of the covariance trace) of the camera centre over the marked frames.

    C = A(t + dt) + R_world_vehicle(t + dt) @ lever: what places the frames, and what stays well fixed even when
    the lever arm and the clock offset are not separately (their effects along the track cancel)."""
    delta, lever, dt, c = model.unpack(p)
    h = model.steps()[model.names.index("time_offset_s")]
    centres = []
    for shift in (-h, h):
        antenna, R_world_vehicle, _ = model.frame_poses(dt + shift)
        centres.append(antenna + R_world_vehicle @ lever)
    _, R_world_vehicle, _ = model.frame_poses(dt)
    G = np.zeros((len(R_world_vehicle), 3, model.n_params))  # dC/dp per frame; rotations do not move C
    G[:, :, model.names.index("time_offset_s")] = (centres[1] - centres[0]) / (2 * h)
    if model.lever_fixed is None:
        k = model.names.index("lever_x_m")
        G[:, :, k:k + 3] = R_world_vehicle
    variance = np.einsum("fik,kl,fil->f", G, cov_internal, G)
    return float(np.sqrt(np.max(np.clip(variance, 0.0, None))))


def _format_std(name: str, value: float) -> str:
    if name.endswith("_deg"):
        return f"{value:.3f} deg"
    if name.endswith("_m"):
        return f"{value * 100:.1f} cm"
    if name == "time_offset_s":
        return f"{value * 1000:.1f} ms"
    return f"{value:.3g}"


def _verdict(names: list[str], correlation: np.ndarray, std: dict[str, float], fixed_lever: bool):
    """(separable, one-line verdict): which unknowns the data fix to `TOLERANCES`, which pairs it cannot tell
    apart (|correlation| > CORRELATION_LIMIT with one of them poorly fixed)."""
    poor = [n for n in names if n in TOLERANCES and not std[n] <= TOLERANCES[n]]
    pairs = []
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            rho = correlation[i, j]
            if abs(rho) > CORRELATION_LIMIT and (names[i] in poor or names[j] in poor):
                pairs.append((abs(rho), names[i], names[j], rho))
    pairs.sort(reverse=True)
    if pairs:
        texts = [f"{a} and {b} (correlation {signed(rho, 3)}, 1-sigma {_format_std(a, std[a])} and "
                 f"{_format_std(b, std[b])})" for _, a, b, rho in pairs[:3]]
        advice = "mark frames in a turn or at another speed"
        if not fixed_lever and any("lever" in a or "lever" in b for _, a, b, _ in pairs):
            advice += ", or fix a measured lever arm with --fix-lever"
        return False, (f"the data cannot separate {'; '.join(texts)}: only a combination of them is fixed; "
                       f"{advice}")
    if poor:
        return False, ("poorly determined: " + ", ".join(f"{n} (1-sigma {_format_std(n, std[n])})" for n in poor)
                       + "; mark more frames, with points spread across the image and at several distances")
    off = np.abs(correlation - np.eye(len(names)))
    i, j = np.unravel_index(np.argmax(off), off.shape)
    return True, (f"all unknowns determined by the data (largest correlation {names[i]} / {names[j]} "
                  f"{signed(correlation[i, j], 3)})")


# --- public ------------------------------------------------------------------------------------------------------
def solve_rig_camera(camera: CameraModel, nominal: RigCamera, obs: CameraObservations,
                     vehicle_poses: VehiclePoseFunction, fix_lever: bool = False, gnss_interval_s: float = 0.2,
                     progress: Progress | None = None) -> RigCameraSolution:
    """Boresight, lever arm (unless `fix_lever`: the nominal one is kept) and clock offset of one camera.

    `obs.frame_times_s` are the nominal frame UTC of frames.csv, exported with `nominal` (its `time_offset_s`
    plus any --time-offset of the export); the returned `time_offset_s` is the nominal rig's plus the solved
    change, so that a re-export with the same --time-offset and the solved rig adds exactly that change.
    `vehicle_poses(t)` returns the vehicle poses at UTC times t (`TrajectoryInterpolator.vehicle_poses`);
    `gnss_interval_s` is the trajectory's epoch interval (for the weights in turns).
    """
    progress = ensure_progress(progress)
    warnings: list[str] = []
    where = f"camera {nominal.name}"
    keep = _usable_frames(obs, vehicle_poses, warnings)
    obs = obs.select_frames(keep)
    n_marks = len(obs.ids)
    n_params = 4 if fix_lever else 7
    if 2 * n_marks < n_params + 4:
        raise GeorigInputError(f"{where}: only {n_marks} usable mark(s) in frames with a vehicle pose; the rig "
                               f"solve needs at least {(n_params + 4 + 1) // 2} (mark more frames)")
    progress.set_label(f"rig solve {nominal.name}")
    R0, lever0, outlier, initial = _initial_from_pnp(camera, obs, vehicle_poses, nominal, warnings)
    lever_fixed = np.asarray(nominal.lever_arm_m, float) if fix_lever else None
    sigma_px = mark_sigmas_px(camera, obs, vehicle_poses, gnss_interval_s)
    acceleration = _heading_acceleration_deg_s2(vehicle_poses, obs.frame_times_s)
    turning = acceleration is not None and np.sum(np.abs(acceleration) > MIN_TURN_ACCELERATION_DEG_S2) >= 3
    model = _Model(camera, obs, vehicle_poses, R0, lever_fixed, fit_heading_smoothing=turning)
    n_params = model.n_params
    p = model.pack(np.zeros(3), lever0, 0.0, 0.0)
    lower = np.full(model.n_params, -np.inf)
    upper = np.full(model.n_params, np.inf)
    k_dt = model.names.index("time_offset_s")
    lower[k_dt], upper[k_dt] = -MAX_OFFSET_CHANGE_S, MAX_OFFSET_CHANGE_S
    inliers = ~outlier

    weights = np.repeat(1.0 / sigma_px[:, None], 2, axis=1)  # (M, 2)

    def scaled(params, mask):
        return (model.residuals_px(params) * weights)[mask].ravel()

    def jacobian(params, mask):
        return model.jacobian(params, mask) * weights[mask].ravel()[:, None]

    for _ in range(6):
        progress.check()
        if inliers.sum() * 2 < n_params + 4:
            raise GeorigInputError(f"{where}: too few consistent marks left ({int(inliers.sum())}); check the "
                                   "marks, the GCP coordinates and the nominal rig")
        fit = least_squares(scaled, p, jac=jacobian, args=(inliers,), loss="soft_l1", f_scale=LOSS_SCALE_SIGMA,
                            x_scale="jac", bounds=(lower, upper), method="trf", max_nfev=200 * n_params)
        p = fit.x
        normalized = np.linalg.norm(model.residuals_px(p), axis=1) / sigma_px
        factor = _robust_sigma(normalized[inliers])
        new_inliers = normalized ** 2 < OUTLIER_CHI2_2DOF * factor ** 2
        if np.array_equal(new_inliers, inliers):
            break
        inliers = new_inliers
    fit = least_squares(scaled, p, jac=jacobian, args=(inliers,), loss="linear", x_scale="jac", bounds=(lower, upper),
                        method="trf", max_nfev=200 * n_params)
    p = fit.x
    residuals = model.residuals_px(p)
    norms = np.linalg.norm(residuals, axis=1)
    m_in = int(inliers.sum())
    dof = 2 * m_in - n_params
    sse = float(np.sum(residuals[inliers] ** 2))
    sigma0 = math.sqrt(sse / dof) if dof > 0 else math.nan            # pixels, unweighted
    variance_factor = float(np.sum(fit.fun ** 2)) / dof if dof > 0 else 1.0  # weighted: (a-posteriori/a-priori)^2
    normal_inverse = _inverse_normal(fit.jac)
    cov_internal = max(variance_factor, NOISE_FLOOR ** 2) * normal_inverse
    cov_clustered = _frame_clustered_covariance(fit.jac, fit.fun, obs.frame_of_mark[inliers], normal_inverse)
    # Marks of one frame share that frame's trajectory error (a smoothed heading in a turn, interpolation):
    # their residuals are correlated, which the textbook covariance ignores. Report the larger of the two.
    if cov_clustered is not None:
        grow = np.sqrt(np.clip(np.diag(cov_clustered), 0, None) / np.clip(np.diag(cov_internal), 1e-300, None))
        scale = np.maximum(grow, 1.0)
        cov_internal = cov_internal * np.outer(scale, scale)

    delta, lever, dt, c = model.unpack(p)
    R_vehicle_camera = model.R_vehicle_camera(delta)
    names = [n for n in PARAMETERS if not (fix_lever and n.startswith("lever"))]
    if model.fit_heading_smoothing:
        names.append("heading_smoothing_s2")
    D = np.zeros((len(names), n_params))  # output parameters from internal ones
    D[0:3, 0:3] = _angle_jacobian(R0, delta)
    for row, name in enumerate(names[3:], start=3):
        D[row, model.names.index(name)] = 1.0
    cov = D @ cov_internal @ D.T
    std = {name: float(math.sqrt(max(cov[k, k], 0.0))) for k, name in enumerate(names)}
    if fix_lever:
        std.update({"lever_x_m": 0.0, "lever_y_m": 0.0, "lever_z_m": 0.0})
    scale = np.sqrt(np.clip(np.diag(cov), 1e-300, None))
    correlation = cov / np.outer(scale, scale)
    eigenvalues = np.linalg.eigvalsh(correlation)
    condition = float(eigenvalues[-1] / max(eigenvalues[0], 1e-300))
    separable, verdict = _verdict(names, correlation, std, fix_lever)
    centre_sigma_m = _camera_centre_sigma_m(model, p, cov_internal)
    verdict += f"; camera centres fixed to {centre_sigma_m * 100:.1f} cm (1-sigma, worst marked frame)"

    base_offset = float(nominal.time_offset_s)
    frames = []
    for k, image in enumerate(obs.frame_images):
        rows = (obs.frame_of_mark == k) & inliers
        if rows.any():
            frames.append({"image": image, "marks": int(rows.sum()),
                           "rms_px": round(float(np.sqrt(np.mean(norms[rows] ** 2))), 4)})
    outliers = [{"image": obs.frame_images[obs.frame_of_mark[r]], "id": obs.ids[r],
                 "residual_px": round(float(norms[r]), 3)} for r in np.flatnonzero(~inliers)]
    for item in outliers:
        warnings.append(f"{where}: mark of {item['id']!r} in {item['image']} left out as a blunder "
                        f"({item['residual_px']:.1f} px)")
    summary = {"marks": n_marks, "used": m_in, "outliers": n_marks - m_in, "frames": len(frames),
               "rms_px": round(float(np.sqrt(np.mean(norms[inliers] ** 2))), 4),
               "median_px": round(float(np.median(norms[inliers])), 4),
               "max_px": round(float(np.max(norms[inliers])), 4), "sigma0_px": round(sigma0, 4),
               "noise_factor": round(math.sqrt(variance_factor), 4),
               "max_mark_sigma_px": round(float(np.max(sigma_px)), 3),
               "camera_centre_sigma_m": round(centre_sigma_m, 5)}
    return RigCameraSolution(
        name=nominal.name, R_vehicle_camera=R_vehicle_camera,
        boresight_deg=boresight_from_R_vehicle_camera(R_vehicle_camera), lever_arm_m=lever,
        time_offset_change_s=dt, time_offset_s=base_offset + dt, std=std, correlation=correlation,
        parameters=names, condition_number=condition, separable=separable, verdict=verdict, residuals=summary,
        outliers=outliers, frames=frames, initial=initial, fixed_lever=fix_lever,
        heading_smoothing_s2=c if model.fit_heading_smoothing else None, warnings=warnings)


def collect_observations(frames: dict, marks_by_image: dict, gcps: dict[str, np.ndarray],
                         cameras: list[str] | None = None) -> tuple[dict[str, CameraObservations], list[str]]:
    """Group marks by rig camera through frames.csv. Returns (observations per camera, warnings).

    Marks in images that frames.csv does not list, or naming unknown GCPs, are left out with a warning.
    """
    from core.records.frames_csv import match_image

    warnings: list[str] = []
    grouped: dict[str, dict[str, list]] = {}
    unknown_images, unknown_ids = [], set()
    for image, marks in marks_by_image.items():
        record = match_image(image, frames)
        if record is None:
            unknown_images.append(image)
            continue
        if cameras and record.camera not in cameras:
            continue
        per_camera = grouped.setdefault(record.camera, {})
        entry = per_camera.setdefault(record.image, {"t": record.utc_s, "marks": []})
        seen = {m[0] for m in entry["marks"]}
        for mark in marks:
            if mark.point_id not in gcps:
                unknown_ids.add(mark.point_id)
            elif mark.point_id not in seen:
                entry["marks"].append((mark.point_id, mark.u, mark.v))
                seen.add(mark.point_id)
    if unknown_images:
        warnings.append(f"{len(unknown_images)} marked image(s) not in frames.csv, left out: "
                        f"{', '.join(unknown_images[:5])}")
    if unknown_ids:
        warnings.append(f"marks name unknown control point(s) {', '.join(sorted(unknown_ids)[:10])} "
                        "(not in the GCP file); left out")
    observations = {}
    for camera, images in grouped.items():
        names = sorted(images, key=lambda name: images[name]["t"])
        frame_of_mark, ids, uv = [], [], []
        for k, name in enumerate(names):
            for point_id, u, v in images[name]["marks"]:
                frame_of_mark.append(k)
                ids.append(point_id)
                uv.append((u, v))
        if not ids:
            continue
        observations[camera] = CameraObservations(
            frame_images=names, frame_times_s=np.array([images[n]["t"] for n in names], dtype=np.float64),
            frame_of_mark=np.array(frame_of_mark, dtype=np.int64),
            X_world=np.array([gcps[i] for i in ids], dtype=np.float64).reshape(-1, 3),
            uv=np.array(uv, dtype=np.float64).reshape(-1, 2), ids=ids)
    return observations, warnings


def solved_rig_camera(nominal: RigCamera, solution: RigCameraSolution) -> RigCamera:
    """The nominal rig camera with the solved boresight, lever arm, offset and their 1-sigma in `extra`."""
    extra = dict(nominal.extra)
    extra.update(solution.extra())
    return RigCamera(name=nominal.name, calibration=nominal.calibration,
                     lever_arm_m=np.asarray(solution.lever_arm_m, float).copy(),
                     boresight_deg={k: float(v) for k, v in solution.boresight_deg.items()},
                     time_offset_s=float(solution.time_offset_s), extra=extra)


@dataclass
class RigSolution:
    """The solved rig (`rig`: a copy of the input with the solved cameras) and the per-camera details."""

    rig: Rig
    cameras: dict[str, RigCameraSolution]
    crs: str
    warnings: list[str] = field(default_factory=list)


FRAMES_NEEDED = ("image", "camera", "utc")  # the frames.csv columns the rig solve reads
MAX_GCP_DISTANCE_M = 5000.0  # GCPs further than this from the trajectory: wrong CRS or another site


def check_gcps_near_trajectory(gcps, trajectory, crs, path=None) -> None:
    """Refuse control points that are far from the drive (a wrong CRS, or the GCPs of another site)."""
    e, n = crs.to_projected(trajectory.lat, trajectory.lon)
    track = np.column_stack([np.asarray(e, float), np.asarray(n, float)])
    centre = gcps.array(list(gcps.points))[:, :2].mean(axis=0)
    distance = float(np.min(np.linalg.norm(track - centre, axis=1)))
    if not np.isfinite(distance) or distance > MAX_GCP_DISTANCE_M:
        raise GeorigInputError(f"the control points are {distance / 1000:.1f} km from the trajectory in {crs.name}: "
                               "wrong --crs, or GCPs of another site", path or gcps.source)


def _no_observations(frames: dict, frames_path, marks_by_image: dict, gcps, camera: str | None) -> GeorigInputError:
    """Why no camera has a usable mark, blamed on the file that does not match."""
    from core.records.frames_csv import match_image

    images = sorted(marks_by_image)
    in_frames = [image for image in images if match_image(image, frames) is not None]
    if not in_frames:
        shown = ", ".join(images[:3]) + (", ..." if len(images) > 3 else "")
        return GeorigInputError(f"none of the {len(images)} marked image(s) ({shown}) is a frame of this export: "
                                "mark frames listed here", frames_path)
    ids = {mark.point_id for image in in_frames for mark in marks_by_image[image]}
    if not ids & set(gcps.points):
        return GeorigInputError(f"the marks name no point of this file ({', '.join(sorted(ids)[:5])} are not in "
                                "it)", gcps.source)
    which = f"camera {camera}" if camera else "any camera"
    return GeorigInputError(f"no usable marks in frames of {which}", frames_path)


def solve_rig(rig, trajectory, frames, gcps, marks_by_image: dict, crs=None, camera: str | None = None,
              fix_lever: bool = False, progress: Progress | None = None, frames_path=None) -> RigSolution:
    """Solve every marked camera of `rig` (or only `camera`) from an export and the marks in its frames.

    `frames`: the export's frames.csv (a path, or its records by image: `index_by_image(read_frames_csv(..))`); `gcps`: a `GcpSet`; `crs`: the
    projected CRS (a name or `ProjectedCRS`; default: the GCPs', else the export's, else the trajectory's UTM
    zone). The export's clock offset per camera comes from frames.csv's `time_offset_s` when present.
    """
    from core.geo.crs import ProjectedCRS
    from core.georef.interpolate import TrajectoryInterpolator
    from core.records.frames_csv import index_by_image, read_frames_csv

    progress = ensure_progress(progress)
    if camera:
        rig.camera(camera)  # an unknown name is an error before any work
    if not isinstance(frames, dict):
        frames_path = frames_path or frames
        frames = index_by_image(read_frames_csv(frames, required=FRAMES_NEEDED))
    export_crs = sorted({f.crs for f in frames.values() if f.crs})
    if crs is None:
        crs = gcps.crs or (export_crs[0] if len(export_crs) == 1 else None)
    projection = crs if isinstance(crs, ProjectedCRS) else (
        ProjectedCRS(crs) if crs else ProjectedCRS.for_points(trajectory.lat, trajectory.lon))
    if gcps.crs and gcps.crs != projection.name:
        raise GeorigInputError(f"the control points are in {gcps.crs} but the solve runs in {projection.name}; "
                               "read them with the same --crs", gcps.source)
    check_gcps_near_trajectory(gcps, trajectory, projection)
    interpolator = TrajectoryInterpolator(trajectory, projection, max_gap_s=1.0)
    observations, warnings = collect_observations(frames, marks_by_image, gcps.points, [camera] if camera else None)
    if not observations:  # one error naming the file that does not match (no warnings before it)
        raise _no_observations(frames, frames_path, marks_by_image, gcps, camera)
    for text in warnings:
        progress.warn(text)
    gnss_interval = float(np.median(np.diff(trajectory.t_utc))) if len(trajectory) > 1 else 0.2
    solved_cameras = list(rig.cameras)
    solutions: dict[str, RigCameraSolution] = {}
    progress.start(len(observations), "rig solve")
    for name, obs in observations.items():
        nominal = rig.camera(name)
        offsets = [f.time_offset_s for f in frames.values() if f.camera == name and math.isfinite(f.time_offset_s)]
        export_offset = float(np.median(offsets)) if offsets else None
        if export_offset is not None and abs(export_offset - nominal.time_offset_s) > 1e-6:
            text = (f"camera {name}: the export applied a clock offset of {signed(export_offset, 3)} s, the rig "
                    f"{signed(nominal.time_offset_s, 3)} s; re-export with the same --time-offset "
                    f"({signed(export_offset - nominal.time_offset_s, 3)} s) and the solved rig")
            warnings.append(text)
            progress.warn(text)
        solution = solve_rig_camera(nominal.camera_model(), nominal, obs, interpolator.vehicle_poses,
                                    fix_lever=fix_lever, gnss_interval_s=gnss_interval, progress=progress)
        for text in solution.warnings:
            progress.warn(text)
        warnings.extend(solution.warnings)
        solutions[name] = solution
        solved_cameras[rig.names.index(name)] = solved_rig_camera(nominal, solution)
        progress.advance()
    return RigSolution(rig=Rig(cameras=solved_cameras, path=None), cameras=solutions, crs=projection.name,
                       warnings=warnings)
