"""One ray to one world point: intersection with a ground plane (seed 003, eq. 12-20, done in 3D).

The ray comes from the distorted mark through `CameraModel.rays` (iterative undistortion, not the first-order
inverse), so lens distortion is removed properly. The plane is `h = a + b (E - E0) + c (N - N0)`: horizontal at a
given height (b = c = 0), or fitted by least squares to the known points nearest to the ray's footprint
(re-selected and re-fitted until the footprint settles). Its parameters carry a covariance (the user's sigma for
a given height; the fit's covariance for fitted planes) that is propagated with the mark, centre and attitude
errors through a numerical Jacobian of the intersection.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.errors import GeorigInputError
from core.measure.covariance import pose_covariance
from core.measure.errors import ErrorModel
from core.measure.rays import RayObservation, skew

PLANE_NEIGHBOURS = 6
PLANE_REFITS = 4
_MIN_INCIDENCE_SIN = 1e-3


@dataclass
class GroundPlane:
    """`h = a + b (E - E0) + c (N - N0)`; `cov` is the 3x3 covariance of (a, b, c)."""

    a: float
    b: float = 0.0
    c: float = 0.0
    E0: float = 0.0
    N0: float = 0.0
    cov: np.ndarray | None = None
    source: str = "horizontal"     # "horizontal" or "fitted to N points"

    def params(self) -> np.ndarray:
        return np.array([self.a, self.b, self.c])

    def param_cov(self) -> np.ndarray:
        return np.zeros((3, 3)) if self.cov is None else np.asarray(self.cov, float)

    def recentred(self, E: float, N: float) -> "GroundPlane":
        """The same plane (and its uncertainty) with its origin moved to (E, N): `a` becomes the height there."""
        T = np.array([[1.0, E - self.E0, N - self.N0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
        a, b, c = T @ self.params()
        return GroundPlane(float(a), float(b), float(c), E, N, T @ self.param_cov() @ T.T, self.source)


def horizontal_plane(height_m: float, sigma_m: float = 0.0) -> GroundPlane:
    return GroundPlane(a=float(height_m), cov=np.diag([sigma_m ** 2, 0.0, 0.0]), source="horizontal")


def fit_local_plane(ground_points: np.ndarray, E: float, N: float, neighbours: int = PLANE_NEIGHBOURS,
                    point_sigma_m: float = 0.0) -> GroundPlane:
    """Plane through the `neighbours` known points nearest (in plan) to (E, N), centred at (E, N).

    With fewer than three points (or collinear ones) the plane is horizontal at their mean height.
    The residual variance of the fit (or `point_sigma_m^2`, whichever is larger) scales the parameter covariance.
    """
    pts = np.asarray(ground_points, dtype=np.float64).reshape(-1, 3)
    order = np.argsort(np.hypot(pts[:, 0] - E, pts[:, 1] - N))
    near = pts[order[:neighbours]]
    A = np.column_stack([np.ones(len(near)), near[:, 0] - E, near[:, 1] - N])
    if len(near) >= 3 and np.linalg.matrix_rank(A, tol=1e-6 * max(1.0, np.abs(A).max())) == 3:
        params, *_ = np.linalg.lstsq(A, near[:, 2], rcond=None)
        rss = float(np.sum((A @ params - near[:, 2]) ** 2))
        variance = max(rss / (len(near) - 3) if len(near) > 3 else 0.0, point_sigma_m ** 2)
        cov = variance * np.linalg.inv(A.T @ A)
        return GroundPlane(*params, E0=E, N0=N, cov=cov, source=f"fitted to {len(near)} points")
    spread = float(np.std(near[:, 2], ddof=1)) if len(near) > 1 else 0.0
    sigma = max(spread, point_sigma_m)
    return GroundPlane(float(np.mean(near[:, 2])), E0=E, N0=N, cov=np.diag([sigma ** 2, 0.0, 0.0]),
                       source=f"horizontal at the mean of {len(near)} points")


def _intersect(C: np.ndarray, D: np.ndarray, plane_params: np.ndarray, E0: float, N0: float) -> np.ndarray:
    a, b, c = plane_params
    denom = D[2] - b * D[0] - c * D[1]
    if abs(denom) < _MIN_INCIDENCE_SIN:
        return np.full(3, np.nan)
    s = (a + b * (C[0] - E0) + c * (C[1] - N0) - C[2]) / denom
    if s <= 0:
        return np.full(3, np.nan)
    return C + s * D


def _point(obs: RayObservation, plane: GroundPlane, delta: np.ndarray) -> np.ndarray:
    """The intersection with perturbations delta = (duv 2, dC 3, dtheta 3, dplane 3)."""
    frame = obs.frame
    d_camera = obs.d_camera + obs.d_ray_d_uv @ delta[0:2]
    d_camera = d_camera / np.linalg.norm(d_camera)
    theta = delta[5:8]
    R_world_camera = frame.R_world_camera @ (np.eye(3) + skew(theta))
    return _intersect(frame.C_world + delta[2:5], R_world_camera @ d_camera, plane.params() + delta[8:11],
                      plane.E0, plane.N0)


def intersect_plane(obs: RayObservation, plane: GroundPlane, model: ErrorModel) -> tuple[np.ndarray, np.ndarray]:
    """(X (3,), cov (3, 3)) of the ray of `obs` meeting `plane`; NaN if it misses (parallel or behind)."""
    zero = np.zeros(11)
    X = _point(obs, plane, zero)
    if not np.all(np.isfinite(X)):
        return X, np.full((3, 3), np.nan)
    plane = plane.recentred(float(X[0]), float(X[1]))  # small parameter steps stay small displacements
    steps = np.array([0.1, 0.1, 1e-3, 1e-3, 1e-3, 1e-6, 1e-6, 1e-6, 1e-3, 1e-5, 1e-5])
    J = np.zeros((3, 11))
    for i, h in enumerate(steps):
        e = np.zeros(11)
        e[i] = h
        J[:, i] = (_point(obs, plane, e) - _point(obs, plane, -e)) / (2 * h)
    cov_in = np.zeros((11, 11))
    cov_in[0:2, 0:2] = obs.mark_sigma_px(model.sigma_mark_px) ** 2 * np.eye(2)
    cov_in[2:8, 2:8] = pose_covariance([obs.frame], model)
    cov_in[8:11, 8:11] = plane.param_cov()
    return X, J @ cov_in @ J.T


def intersect_ground(obs: RayObservation, ground_points: np.ndarray, model: ErrorModel,
                     point_sigma_m: float = 0.0) -> tuple[np.ndarray, np.ndarray, GroundPlane]:
    """Single ray against a plane fitted to the known points around where the ray meets the ground."""
    pts = np.asarray(ground_points, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0:
        raise GeorigInputError("no ground points to fit a plane to")
    plane = horizontal_plane(float(np.median(pts[:, 2])))
    X, cov = intersect_plane(obs, plane, model)
    for _ in range(PLANE_REFITS):
        if not np.all(np.isfinite(X)):
            break
        plane = fit_local_plane(pts, float(X[0]), float(X[1]), point_sigma_m=point_sigma_m)
        X_new, cov = intersect_plane(obs, plane, model)
        moved = float(np.linalg.norm(X_new - X)) if np.all(np.isfinite(X_new)) else math.inf
        X = X_new
        if moved < 1e-4:
            break
    return X, cov, plane
