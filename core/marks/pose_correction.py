"""The prediction's own error, measured: one pose correction per video fitted to the marks of known points.

What moves every prediction of one video alike is a clock offset (the camera displaced along its path), a
lever-arm error (displaced in the camera's axes) and a boresight error (rotated in the camera's axes). The
correction is a small translation `dt_cam` (m) and rotation `dtheta_cam` (rad) in the camera's own axes, common to
all frames of the video: `C' = C + R_world_camera dt_cam`, `R_world_camera' = R_world_camera Exp(dtheta_cam)`. It is fitted
to the marks (seed marks first, then every accepted mark) of the points with coordinates by Gauss-Newton with a
weak prior (`PRIOR_TRANSLATION_M`, `PRIOR_ROTATION_DEG`) so that one seed fixes what it can and no more.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from core.camera import CameraModel

PRIOR_TRANSLATION_M = 1.0
PRIOR_ROTATION_DEG = 1.0
MARK_SIGMA_PX = 1.0


def _exp_so3(theta: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(theta))
    if angle < 1e-12:
        return np.eye(3)
    k = theta / angle
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


@dataclass(frozen=True)
class PoseCorrection:
    dt_cam: np.ndarray = field(default_factory=lambda: np.zeros(3))      # m, camera axes
    dtheta_cam: np.ndarray = field(default_factory=lambda: np.zeros(3))  # rad, camera axes
    n_marks: int = 0
    rms_px: float = math.nan              # residual RMS after the correction

    def __post_init__(self):
        object.__setattr__(self, "_rotation", _exp_so3(np.asarray(self.dtheta_cam, dtype=np.float64)))

    def apply(self, C_world: np.ndarray, R_world_camera: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        R = np.asarray(R_world_camera)
        return np.asarray(C_world) + R @ self.dt_cam, R @ self._rotation

    def describe(self) -> str:
        if self.n_marks == 0:
            return "no pose correction (no marks of known points)"
        t = self.dt_cam
        return (f"pose correction from {self.n_marks} mark(s): {100 * t[0]:.1f}/{100 * t[1]:.1f}/{100 * t[2]:.1f} cm "
                f"(camera x/y/z), {math.degrees(float(np.linalg.norm(self.dtheta_cam))):.2f} deg; residual RMS "
                f"{self.rms_px:.2f} px")


def _residuals(params, observations, camera: CameraModel) -> np.ndarray:
    correction = PoseCorrection(params[:3], params[3:])
    out = []
    for C, R, X, uv in observations:
        C2, R2 = correction.apply(C, R)
        out.append(camera.project_world(X[None], R2.T, C2)[0] - uv)
    return np.concatenate(out) if out else np.zeros(0)


def fit_pose_correction(observations, camera: CameraModel) -> PoseCorrection:
    """`observations`: (C_world, R_world_camera, X_world, uv) of marks of known points in frames of one video."""
    observations = [o for o in observations if np.all(np.isfinite(o[3]))]
    if not observations:
        return PoseCorrection()
    prior = np.array([PRIOR_TRANSLATION_M] * 3 + [math.radians(PRIOR_ROTATION_DEG)] * 3)
    params = np.zeros(6)
    for _ in range(6):
        r = _residuals(params, observations, camera) / MARK_SIGMA_PX
        if not np.all(np.isfinite(r)):
            return PoseCorrection()
        J = np.zeros((len(r), 6))
        for j in range(6):
            step = np.zeros(6)
            step[j] = 1e-4 if j < 3 else 1e-6
            J[:, j] = (_residuals(params + step, observations, camera) / MARK_SIGMA_PX - r) / step[j]
        H = J.T @ J + np.diag(1.0 / prior ** 2)
        delta = -np.linalg.solve(H, J.T @ r + params / prior ** 2)
        params = params + delta
        if np.linalg.norm(delta[:3]) < 1e-5 and np.linalg.norm(delta[3:]) < 1e-7:
            break
    r = _residuals(params, observations, camera)
    rms = float(np.sqrt(np.mean(r ** 2))) if len(r) else math.nan
    return PoseCorrection(params[:3].copy(), params[3:].copy(), len(observations), rms)
