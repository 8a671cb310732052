"""Joint covariance of the poses of the frames that see one point, under `core.measure.errors.ErrorModel`.

For frames i, j (indices into the list given):
- centre `C` (m^2): `rho_ij diag(sh_i sh_j / 2, sh_i sh_j / 2, sv_i sv_j)` (GNSS, sh the horizontal RMS,
  Gauss-Markov correlation) `+ st_i st_j v_i v_j^T` for i = j, or for the same video and camera with a common clock
  `+ R_world_camera_i L R_world_camera_j^T` if both come from the same rig camera (its lever-arm error, camera axes);
- attitude `theta` (rad^2, camera axes): `sa_i^2 I` on the diagonal `+ Bcov` for frames of the same rig camera
  (its boresight error is one rotation in camera axes for all its frames).
A frame with its own `pose_cov6` (a PnP pose) takes that 6x6 block instead and correlates with no other frame.
"""
from __future__ import annotations

import math

import numpy as np

from core.measure.errors import ErrorModel
from core.measure.frames import FramePose


def centre_covariance(frames: list[FramePose], model: ErrorModel) -> np.ndarray:
    """(3n, 3n) covariance of the camera centres (m^2)."""
    n = len(frames)
    cov = np.zeros((3 * n, 3 * n))
    sigma_h = np.array([f.sigma_h_m for f in frames])
    sigma_v = np.array([f.sigma_v_m for f in frames])
    sigma_t = np.array([model.time_sigma_s(f.sigma_time_s, f.camera) for f in frames])
    lever = {f.camera: model.camera(f.camera).lever_cov_camera() for f in frames}
    for i, fi in enumerate(frames):
        if fi.pose_cov6 is not None:
            continue
        for j in range(i, n):
            fj = frames[j]
            if fj.pose_cov6 is not None:
                continue
            rho = model.gnss_correlation(fi.t_utc, fj.t_utc) if i != j else 1.0
            horizontal = 0.5 * sigma_h[i] * sigma_h[j]
            block = rho * np.diag([horizontal, horizontal, sigma_v[i] * sigma_v[j]])
            if i == j or (model.common_clock and fi.video == fj.video and fi.camera == fj.camera):
                block = block + sigma_t[i] * sigma_t[j] * np.outer(fi.velocity_world, fj.velocity_world)
            if fi.camera == fj.camera:
                block = block + fi.R_world_camera @ lever[fi.camera] @ fj.R_world_camera.T
            cov[3 * i:3 * i + 3, 3 * j:3 * j + 3] = block
            if i != j:
                cov[3 * j:3 * j + 3, 3 * i:3 * i + 3] = block.T
    return cov


def attitude_covariance(frames: list[FramePose], model: ErrorModel) -> np.ndarray:
    """(3n, 3n) covariance of the small camera rotations (rad^2, camera axes)."""
    n = len(frames)
    cov = np.zeros((3 * n, 3 * n))
    boresight = {f.camera: model.camera(f.camera).boresight_cov_camera() for f in frames}
    for i, fi in enumerate(frames):
        if fi.pose_cov6 is not None:
            continue
        sigma = math.radians(model.attitude_sigma_deg(fi.sigma_attitude_deg))
        cov[3 * i:3 * i + 3, 3 * i:3 * i + 3] += sigma ** 2 * np.eye(3)
        for j in range(n):
            if frames[j].camera == fi.camera and frames[j].pose_cov6 is None:
                cov[3 * i:3 * i + 3, 3 * j:3 * j + 3] += boresight[fi.camera]
    return cov


def pose_covariance(frames: list[FramePose], model: ErrorModel) -> np.ndarray:
    """(6n, 6n) joint covariance of [C_1 .. C_n, theta_1 .. theta_n] (m^2, rad^2 and m rad)."""
    n = len(frames)
    cov = np.zeros((6 * n, 6 * n))
    cov[:3 * n, :3 * n] = centre_covariance(frames, model)
    cov[3 * n:, 3 * n:] = attitude_covariance(frames, model)
    for i, frame in enumerate(frames):
        if frame.pose_cov6 is None:
            continue
        block = np.asarray(frame.pose_cov6, dtype=np.float64)
        c, t = slice(3 * i, 3 * i + 3), slice(3 * n + 3 * i, 3 * n + 3 * i + 3)
        cov[c, c], cov[t, t] = block[:3, :3], block[3:, 3:]
        cov[c, t], cov[t, c] = block[:3, 3:], block[3:, :3]
    return cov
