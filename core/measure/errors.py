"""What is assumed about the errors of a frame's pose and of a mark, and how they correlate between frames.

Error sources (all 1-sigma, zero mean, Gaussian):
- mark: each pixel coordinate of a mark, `sigma_mark_px` (distorted pixels), independent between marks; when the
  user gives none, `core.measure.measure` estimates it from the consistency of the rays (it then also absorbs
  any per-frame error the file does not state, such as attitude noise);
- GNSS: `sigma_h_m` is the horizontal RMS (sqrt(sigma_E^2 + sigma_N^2), as every trajectory reader and the export
  define it), so E and N each have variance `sigma_h_m^2 / 2`; U has `sigma_v_m`. Between frames the errors
  correlate as `exp(-|dt| / gnss_correlation_s)` (a first-order Gauss-Markov process); the default 0 treats
  them as independent, the way each frame's uncertainty is stated. PPK/RTK errors really drift over tens of
  seconds: give `gnss_correlation_s` (30 s is typical) to stop averaging frames a second apart from looking
  like more information than it is;
- time sync: `sigma_time_s` moves a frame along its own velocity vector (`C_error = velocity * dt`); independent
  per frame by default, or one clock offset per video (`common_clock`, what a file-time sync really has);
- attitude: a small rotation of each camera, `sigma_attitude_deg` about each camera axis, independent between
  frames (trajectory-derived heading, PnP);
- lever arm and boresight: one error per rig camera, common to all its frames: `sigma_lever_m` (3, vehicle axes
  x, y, z) and `sigma_boresight_deg` (3: yaw, pitch, roll), from a solved rig's `extra["std"]` when available.
Where frames.csv has no `sigma_attitude_deg` / `sigma_time_s`, the model's values apply (default 0: not stated,
so not assumed; the estimated mark noise takes up independent per-frame errors, common ones are the budget's).

`R_vehicle_camera` (per camera, optional) lets an anisotropic lever-arm / boresight sigma be turned into camera
axes; with isotropic sigmas the orientation does not matter and the camera's own axes are used.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from core.geo.rotations import R_vehicle_camera_from_boresight

from core.measure.defaults import (DEFAULT_GNSS_CORRELATION_S, DEFAULT_SIGMA_ATTITUDE_DEG,  # noqa: F401
                                   DEFAULT_SIGMA_MARK_PX, DEFAULT_SIGMA_TIME_S)


@lru_cache(maxsize=64)
def _boresight_cov_camera(sigma_deg: tuple[float, float, float], yaw: float, pitch: float, roll: float
                          ) -> np.ndarray:
    sigma = np.radians(np.asarray(sigma_deg, float))
    if not np.any(sigma > 0):
        return np.zeros((3, 3))
    base = np.array([yaw, pitch, roll], float)
    R0 = R_vehicle_camera_from_boresight(*base)
    M = np.zeros((3, 3))
    step_deg = 1e-4
    for axis in range(3):
        plus, minus = base.copy(), base.copy()
        plus[axis] += step_deg
        minus[axis] -= step_deg
        dR = (R_vehicle_camera_from_boresight(*plus) - R_vehicle_camera_from_boresight(*minus)) / (
            2.0 * math.radians(step_deg))
        Omega = R0.T @ dR  # skew-symmetric
        M[:, axis] = [Omega[2, 1], Omega[0, 2], Omega[1, 0]]
    cov = M @ np.diag(sigma ** 2) @ M.T
    cov.setflags(write=False)  # shared by the cache
    return cov


@dataclass
class CameraCommonErrors:
    """One rig camera's lever-arm and boresight 1-sigma (common to all its frames)."""

    sigma_lever_m: np.ndarray = field(default_factory=lambda: np.zeros(3))        # vehicle x, y, z
    sigma_boresight_deg: np.ndarray = field(default_factory=lambda: np.zeros(3))  # yaw, pitch, roll
    boresight_deg: dict[str, float] | None = None  # the camera's boresight (for anisotropic sigmas)
    sigma_time_s: float = math.nan   # the camera's clock-offset 1-sigma (a solved rig's), NaN: the model default

    def lever_cov_camera(self) -> np.ndarray:
        """3x3 covariance (m^2) of the lever-arm error in OpenCV camera axes."""
        cov_vehicle = np.diag(np.asarray(self.sigma_lever_m, float) ** 2)
        R_vehicle_camera = self._R_vehicle_camera()
        return R_vehicle_camera.T @ cov_vehicle @ R_vehicle_camera

    def boresight_cov_camera(self) -> np.ndarray:
        """3x3 covariance (rad^2) of the boresight error as a small rotation vector in camera axes.

        `R_world_camera' = R_world_camera @ Exp(theta)`; theta = M @ d(yaw, pitch, roll) with M from numerical
        differentiation of `R_vehicle_camera_from_boresight` at the camera's boresight.
        """
        b = self.boresight_deg or {"yaw": 0.0, "pitch": 0.0, "roll": 0.0}
        return _boresight_cov_camera(tuple(float(v) for v in np.asarray(self.sigma_boresight_deg, float)),
                                     float(b.get("yaw", 0.0)), float(b.get("pitch", 0.0)), float(b.get("roll", 0.0)))

    def _R_vehicle_camera(self) -> np.ndarray:
        if self.boresight_deg is None:
            return np.eye(3)
        b = self.boresight_deg
        return R_vehicle_camera_from_boresight(b.get("yaw", 0.0), b.get("pitch", 0.0), b.get("roll", 0.0))


@dataclass
class ErrorModel:
    sigma_mark_px: float = DEFAULT_SIGMA_MARK_PX
    sigma_attitude_deg: float = DEFAULT_SIGMA_ATTITUDE_DEG   # used where frames.csv has no sigma_attitude_deg
    sigma_time_s: float = DEFAULT_SIGMA_TIME_S               # used where frames.csv has no sigma_time_s
    gnss_correlation_s: float = DEFAULT_GNSS_CORRELATION_S   # 0: GNSS errors independent between frames
    common_clock: bool = False      # True: one clock offset per (video, camera) instead of independent frame times
    cameras: dict[str, CameraCommonErrors] = field(default_factory=dict)

    def camera(self, name: str) -> CameraCommonErrors:
        return self.cameras.get(name) or CameraCommonErrors()

    def attitude_sigma_deg(self, frame_value: float) -> float:
        return frame_value if np.isfinite(frame_value) else self.sigma_attitude_deg

    def time_sigma_s(self, frame_value: float, camera: str = "") -> float:
        """frames.csv's value, else the rig camera's solved clock sigma, else the default."""
        if np.isfinite(frame_value):
            return frame_value
        camera_value = self.camera(camera).sigma_time_s
        return camera_value if np.isfinite(camera_value) else self.sigma_time_s

    def gnss_correlation(self, t_a: float, t_b: float) -> float:
        """Correlation of the GNSS errors of two frames (1 for the same frame)."""
        if t_a == t_b:
            return 1.0
        if self.gnss_correlation_s <= 0 or not (np.isfinite(t_a) and np.isfinite(t_b)):
            return 0.0
        return math.exp(-abs(t_a - t_b) / self.gnss_correlation_s)

    def describe(self) -> str:
        """One line for outputs: the defaults used where frames.csv gives nothing."""
        return (f"sigma_mark_px={self.sigma_mark_px:.3g};sigma_attitude_deg={self.sigma_attitude_deg:g};"
                f"sigma_time_s={self.sigma_time_s:g};gnss_correlation_s={self.gnss_correlation_s:g};"
                f"clock={'common per video' if self.common_clock else 'per frame'}")


# Keys of a solved rig camera's `extra["std"]` (core.pose.rig_solve.PARAMETERS).
_RIG_STD_LEVER = ("lever_x_m", "lever_y_m", "lever_z_m")
_RIG_STD_BORESIGHT = ("yaw_deg", "pitch_deg", "roll_deg")


def camera_errors_from_rig(rig, default_lever_m: float = 0.0, default_boresight_deg: float = 0.0
                           ) -> dict[str, CameraCommonErrors]:
    """Per rig camera, the lever-arm / boresight / clock 1-sigma of a solved rig (`extra["std"]`).

    Components the rig does not give take the defaults (isotropic); `rig` is a `core.rig.Rig`.
    """
    out = {}
    for cam in rig.cameras:
        std = cam.extra.get("std") if isinstance(cam.extra.get("std"), dict) else {}

        def pick(keys, default):
            return np.array([float(std[k]) if k in std and std[k] is not None else default for k in keys])

        out[cam.name] = CameraCommonErrors(pick(_RIG_STD_LEVER, default_lever_m),
                                           pick(_RIG_STD_BORESIGHT, default_boresight_deg),
                                           dict(cam.boresight_deg),
                                           float(std["time_offset_s"]) if "time_offset_s" in std else math.nan)
    return out
