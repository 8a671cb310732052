"""Truth for synthetic scenes, built apart from the code the solvers use.

The vehicle and camera axes are built here from unit vectors (forward, left, up; image right, image down,
optical axis) and the lens models are written out as formulas, instead of calling `core.geo.rotations` (Rz/Ry/Rx
products) and `core.camera.CameraModel.project` (OpenCV). Scenes made with these and solved with those must agree;
a convention error in either then shows as a failing test instead of cancelling out (as the Tesla simulator's
own pyproj.Geod integration does for the car's track). `tests/core/test_rotations.py` checks both against each
other.

Frames (CONVENTIONS.md): world = E, N, U of a projected CRS; vehicle x forward, y left, z up; OpenCV camera x
image right, y image down, z the optical axis. Angles in degrees.
"""
from __future__ import annotations

import numpy as np


def vehicle_axes(heading_grid_deg: float, pitch_deg: float = 0.0, roll_deg: float = 0.0) -> np.ndarray:
    """R_world_vehicle: columns are the vehicle's forward, left and up axes in world E, N, U.

    Heading: grid azimuth of the forward axis (clockwise from north); pitch: nose up; roll: right side down."""
    psi, theta, phi = np.radians([heading_grid_deg, pitch_deg, roll_deg])
    forward = np.array([np.sin(psi) * np.cos(theta), np.cos(psi) * np.cos(theta), np.sin(theta)])
    level_left = np.array([-np.cos(psi), np.sin(psi), 0.0])          # the horizontal direction 90 deg left
    level_up = np.cross(forward, level_left)                          # x forward, y left: z = x cross y
    left = np.cos(phi) * level_left + np.sin(phi) * level_up         # right side down: the left side rises
    up = np.cos(phi) * level_up - np.sin(phi) * level_left
    return np.column_stack([forward, left, up])


def boresight_axes(yaw_deg: float, pitch_deg: float, roll_deg: float) -> np.ndarray:
    """R_vehicle_camera: columns are the camera's image right, image down and optical axis in vehicle axes.

    Yaw turns the optical axis to the right, pitch tilts it up, roll turns the camera clockwise seen from
    behind (the image's right edge goes down)."""
    yaw, pitch, roll = np.radians([yaw_deg, pitch_deg, roll_deg])
    axis = np.array([np.cos(pitch) * np.cos(yaw), -np.cos(pitch) * np.sin(yaw), np.sin(pitch)])
    level_right = np.array([-np.sin(yaw), -np.cos(yaw), 0.0])        # horizontal, 90 deg right of the axis
    level_down = np.cross(axis, level_right)                          # x right, y down, z axis: y = z cross x
    right = np.cos(roll) * level_right + np.sin(roll) * level_down
    down = np.cos(roll) * level_down - np.sin(roll) * level_right
    return np.column_stack([right, down, axis])


def project(model: str, K: np.ndarray, dist, X_camera: np.ndarray) -> np.ndarray:
    """Camera-frame points (N, 3) to distorted pixels (N, 2); NaN behind the camera.

    pinhole: Brown-Conrady with OpenCV's coefficient order (k1, k2, p1, p2, k3); fisheye: Kannala-Brandt
    theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8), as OpenCV's fisheye model."""
    X = np.asarray(X_camera, dtype=np.float64).reshape(-1, 3)
    K = np.asarray(K, dtype=np.float64)
    d = np.zeros(8)
    given = np.asarray(dist, dtype=np.float64).ravel()
    d[:given.size] = given
    out = np.full((X.shape[0], 2), np.nan)
    front = X[:, 2] > 1e-12
    x, y = X[front, 0] / X[front, 2], X[front, 1] / X[front, 2]
    if model == "fisheye":
        r = np.hypot(x, y)
        theta = np.arctan(r)
        t2 = theta ** 2
        theta_d = theta * (1 + d[0] * t2 + d[1] * t2 ** 2 + d[2] * t2 ** 3 + d[3] * t2 ** 4)
        scale = np.where(r > 1e-12, theta_d / np.maximum(r, 1e-12), 1.0)
        xd, yd = x * scale, y * scale
    else:
        k1, k2, p1, p2, k3 = d[:5]
        r2 = x * x + y * y
        radial = 1 + k1 * r2 + k2 * r2 ** 2 + k3 * r2 ** 3
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    out[front, 0] = K[0, 0] * xd + K[0, 1] * yd + K[0, 2]
    out[front, 1] = K[1, 1] * yd + K[1, 2]
    return out


def project_world(camera, X_world: np.ndarray, R_world_camera: np.ndarray, C_world: np.ndarray) -> np.ndarray:
    """World points (N, 3) to the pixels of `camera` (its model, K, dist) at centre C with R_world_camera."""
    X_camera = (np.asarray(X_world, dtype=np.float64).reshape(-1, 3) - C_world) @ R_world_camera
    return project(camera.model, camera.K, camera.dist, X_camera)
