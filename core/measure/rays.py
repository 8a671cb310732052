"""A mark in a frame as an observed ray, its residual against a world point and the residual's Jacobians.

The residual of a world point X seen by a camera at `C` with `R_world_camera` is the predicted unit direction
`u = p / |p|`, `p = R_camera_world (X - C)`, expressed in an orthonormal basis `B` (3x2) of the plane perpendicular
to the observed ray `d` (camera axes): `r = B^T u` (2, radians for small values). It works for any field of
view (fisheye rays beyond 90 degrees included), unlike x/z, y/z.

Distortion is removed by `CameraModel.rays` (OpenCV's iterative undistortion); the Jacobian of the ray with
respect to the pixel is taken numerically through the same function, so the mark noise (pixels) is propagated
through the actual lens model.

Perturbations (their Jacobians below):
- the camera centre `C` (world, m);
- a small rotation `theta` of the camera in its own axes, `R_world_camera' = R_world_camera @ Exp(theta)` (rad);
- the mark's pixel coordinates (px).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.camera import CameraModel
from core.errors import GeorigInputError
from core.measure.frames import FramePose

_PIXEL_STEP = 0.25  # px, for the numerical Jacobian of the ray with respect to the mark


def skew(v: np.ndarray) -> np.ndarray:
    """[v]x, so that skew(v) @ w = cross(v, w)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def perpendicular_basis(d: np.ndarray) -> np.ndarray:
    """An orthonormal 3x2 basis of the plane perpendicular to the unit vector `d`."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    b1 = np.cross(d, helper)
    b1 /= np.linalg.norm(b1)
    b2 = np.cross(d, b1)
    return np.column_stack([b1, b2])


@dataclass
class RayObservation:
    """Point `point_id` marked at pixel `uv` (distorted) in `frame`, seen through `camera`."""

    point_id: str
    frame: FramePose
    camera: CameraModel
    uv: np.ndarray            # (2,) distorted pixels
    d_camera: np.ndarray         # (3,) unit ray, OpenCV camera axes
    basis: np.ndarray         # (3, 2) perpendicular to d_camera
    d_ray_d_uv: np.ndarray    # (3, 2) Jacobian of the unit ray with respect to the pixel (1/px)
    line: int = 0             # line of the mark in the marks CSV
    sigma_px: float = math.nan  # the mark's own 1-sigma per coordinate (px); NaN: the error model's applies

    @classmethod
    def from_mark(cls, point_id: str, frame: FramePose, camera: CameraModel, uv, line: int = 0,
                  source=None, sigma_px: float = math.nan) -> "RayObservation":
        uv = np.asarray(uv, dtype=np.float64).reshape(2)
        w, h = camera.image_size
        if not (-0.5 <= uv[0] <= w - 0.5 and -0.5 <= uv[1] <= h - 0.5):
            raise GeorigInputError(f"mark of {point_id!r} at ({uv[0]:.1f}, {uv[1]:.1f}) is outside the "
                                   f"{w}x{h} image {frame.image}", source, line=line or None)
        probes = np.array([uv, uv + [_PIXEL_STEP, 0.0], uv - [_PIXEL_STEP, 0.0], uv + [0.0, _PIXEL_STEP],
                           uv - [0.0, _PIXEL_STEP]])
        rays = camera.rays(probes)
        if not np.all(np.isfinite(rays)):
            raise GeorigInputError(f"mark of {point_id!r} in {frame.image} cannot be undistorted", source,
                                   line=line or None)
        d = rays[0]
        jac = np.column_stack([(rays[1] - rays[2]) / (2 * _PIXEL_STEP), (rays[3] - rays[4]) / (2 * _PIXEL_STEP)])
        return cls(point_id, frame, camera, uv, d, perpendicular_basis(d), jac, line, float(sigma_px))

    def mark_sigma_px(self, default_px: float) -> float:
        """The mark's own 1-sigma when it states one, else `default_px` (the error model's)."""
        return self.sigma_px if math.isfinite(self.sigma_px) else default_px

    @property
    def direction_world(self) -> np.ndarray:
        return self.frame.R_world_camera @ self.d_camera

    def residual(self, X: np.ndarray) -> np.ndarray:
        p = self.frame.R_world_camera.T @ (np.asarray(X) - self.frame.C_world)
        return self.basis.T @ (p / np.linalg.norm(p))

    def in_front(self, X: np.ndarray) -> bool:
        """True if X lies on the observed half-line, beyond the camera centre (not behind it, not at it)."""
        return float(self.direction_world @ (np.asarray(X) - self.frame.C_world)) > 1e-6

    def jacobians(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(dr/dX (2x3), dr/dtheta (2x3), dr/duv (2x2)) at X; dr/dC = -dr/dX."""
        R_camera_world = self.frame.R_world_camera.T
        p = R_camera_world @ (np.asarray(X) - self.frame.C_world)
        rng = np.linalg.norm(p)
        u = p / rng
        du_dp = (np.eye(3) - np.outer(u, u)) / rng
        dr_dp = self.basis.T @ du_dp
        return dr_dp @ R_camera_world, dr_dp @ skew(p), -self.basis.T @ self.d_ray_d_uv


def closest_point_to_rays(observations: list["RayObservation"]) -> np.ndarray:
    """The point nearest (least squares, unweighted) to the world lines of the rays: the starting value."""
    # sum over the rays of P = I - d d^T (the projection across ray d) and of P C, as matrix products
    D = np.array([obs.direction_world for obs in observations]).reshape(-1, 3)
    C = np.array([obs.frame.C_world for obs in observations], dtype=np.float64).reshape(-1, 3)
    A = len(D) * np.eye(3) - D.T @ D
    b = C.sum(axis=0) - D.T @ np.einsum("ij,ij->i", D, C)
    return np.linalg.lstsq(A, b, rcond=None)[0]
