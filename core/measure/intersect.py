"""Least-squares intersection of two or more rays to one world point, weighted by everything that moves them.

The residuals of all rays (see `core.measure.rays`) are stacked, r (2m). Their covariance is not diagonal:
`Sigma_r = blockdiag(P_k sigma_px^2 P_k^T) + A Sigma_C A^T + T Sigma_theta T^T`, where `Sigma_C` and
`Sigma_theta` are the joint covariances of the frames' centres and attitudes (`core.measure.covariance`):
a GNSS, clock or lever-arm error shared by several frames moves all their rays together, which averaging over
rays cannot remove. The point minimises `r^T Sigma_r^-1 r` (Gauss-Newton, Sigma_r re-linearised each step);
its covariance is `(J^T Sigma_r^-1 J)^-1`.

Robustness: with three or more rays whose joint chi-square exceeds its `SUSPECT_PROBABILITY` quantile, each ray in
turn is left out and the point solved from the others. The suspect is the ray whose removal leaves the most
consistent rest; it is dropped if its residual fails the test against its predicted covariance (chi-square, 2 dof,
`REJECT_PROBABILITY`), and the test repeats while three or more rays remain. (The gate keeps the leave-one-out
solves for suspect points.)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import chi2

from core.measure.covariance import pose_covariance
from core.measure.errors import ErrorModel
from core.measure.frames import FramePose
from core.measure.rays import RayObservation, closest_point_to_rays

REJECT_PROBABILITY = 0.999
MIN_RAY_ANGLE_DEG = 1e-3
SUSPECT_PROBABILITY = 0.95
_MAX_ITERATIONS = 15
_STEP_TOL_M = 1e-7
_MAX_HALVINGS = 12


@dataclass
class Intersection:
    X: np.ndarray                  # (3,) E, N, h (m), NaN if it failed
    cov: np.ndarray                # (3, 3) m^2
    used: list[RayObservation]
    rejected: list[RayObservation] = field(default_factory=list)
    chi2: float = math.nan         # r^T Sigma_r^-1 r of the used rays
    dof: int = 0                   # 2 m - 3
    angle_spread_deg: float = math.nan
    failure: str = ""

    @property
    def ok(self) -> bool:
        return not self.failure


def angle_spread_deg(observations: list[RayObservation], X: np.ndarray) -> float:
    """Largest angle (degrees) between two of the lines of sight from the cameras to X."""
    dirs = np.array([X - o.frame.C_world for o in observations], dtype=np.float64)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    cosines = np.clip(dirs @ dirs.T, -1.0, 1.0)
    return float(np.degrees(np.arccos(cosines.min()))) if len(dirs) > 1 else 0.0


def _distinct_frames(observations: list[RayObservation]) -> tuple[list[FramePose], list[int]]:
    frames: list[FramePose] = []
    index_of: dict[int, int] = {}
    slots = []
    for obs in observations:
        key = id(obs.frame)
        if key not in index_of:
            index_of[key] = len(frames)
            frames.append(obs.frame)
        slots.append(index_of[key])
    return frames, slots


def linearise(observations: list[RayObservation], X: np.ndarray, model: ErrorModel,
              frame_cov: np.ndarray | None = None):
    """Residuals r (2m), Jacobian J = dr/dX (2m x 3) and covariance Sigma_r (2m x 2m) at X.

    `frame_cov`: `pose_covariance` of the observations' distinct frames, if already computed (it does not depend
    on X).
    """
    r, J, pixel_unit, pose = linearise_parts(observations, X, model, frame_cov)
    sigma = np.repeat([o.mark_sigma_px(model.sigma_mark_px) for o in observations], 2)
    return r, J, pixel_unit * np.outer(sigma, sigma) + pose


def frame_covariance(observations: list[RayObservation], model: ErrorModel) -> np.ndarray:
    """`pose_covariance` of the distinct frames of `observations`, in their order of first appearance."""
    return pose_covariance(_distinct_frames(observations)[0], model)


def linearise_parts(observations: list[RayObservation], X: np.ndarray, model: ErrorModel,
                    frame_cov: np.ndarray | None = None):
    """(r, J, the mark part of Sigma_r for a 1 px mark sigma, the pose part of Sigma_r) at X."""
    frames, slots = _distinct_frames(observations)
    m, n = len(observations), len(frames)
    r = np.zeros(2 * m)
    J = np.zeros((2 * m, 3))
    A = np.zeros((2 * m, 3 * n))
    T = np.zeros((2 * m, 3 * n))
    pixel = np.zeros((2 * m, 2 * m))
    for k, obs in enumerate(observations):
        rows = slice(2 * k, 2 * k + 2)
        dX, dtheta, duv = obs.jacobians(X)
        r[rows] = obs.residual(X)
        J[rows] = dX
        A[rows, 3 * slots[k]:3 * slots[k] + 3] = -dX
        T[rows, 3 * slots[k]:3 * slots[k] + 3] = dtheta
        pixel[rows, rows] = duv @ duv.T
    G = np.hstack([A, T])
    if frame_cov is None:
        frame_cov = pose_covariance(frames, model)
    return r, J, pixel, G @ frame_cov @ G.T


def _cost(observations: list[RayObservation], X: np.ndarray, model: ErrorModel, frame_cov: np.ndarray) -> float:
    if any(not o.in_front(X) for o in observations):
        return math.inf
    r, _, cov = linearise(observations, X, model, frame_cov)
    return float(r @ np.linalg.solve(cov, r))


def _solve(observations: list[RayObservation], model: ErrorModel, X0: np.ndarray):
    """Gauss-Newton with step halving (a step must lower the cost and keep the point in front of every camera)."""
    X = np.asarray(X0, dtype=np.float64).copy()
    if any(not o.in_front(X) for o in observations):
        raise np.linalg.LinAlgError("the starting point is behind a camera")
    frame_cov = frame_covariance(observations, model)
    cost = _cost(observations, X, model, frame_cov)
    for _ in range(_MAX_ITERATIONS):
        r, J, cov = linearise(observations, X, model, frame_cov)
        W = np.linalg.inv(cov)
        step = np.linalg.solve(J.T @ W @ J, J.T @ W @ r)
        if np.linalg.norm(step) < _STEP_TOL_M:
            X = X - step
            break
        for _ in range(_MAX_HALVINGS):
            trial = X - step
            trial_cost = _cost(observations, trial, model, frame_cov)
            if trial_cost <= cost + 1e-9 * max(cost, 1.0):
                break
            step = 0.5 * step
        else:
            break  # no step lowers the cost: X is the minimum to working precision
        X, cost = trial, trial_cost
    r, J, cov = linearise(observations, X, model, frame_cov)
    W = np.linalg.inv(cov)
    H = J.T @ W @ J
    return X, np.linalg.inv(H), float(r @ W @ r)


def _leave_out(observations: list[RayObservation], k: int, model: ErrorModel, X0: np.ndarray
               ) -> tuple[float, float]:
    """(chi-square of the others, test statistic of ray k against the point solved from the others)."""
    others = observations[:k] + observations[k + 1:]
    X, cov_X, chi2_others = _solve(others, model, X0)
    r, J, cov = linearise([observations[k]], X, model)
    predicted = cov + J @ cov_X @ J.T
    return chi2_others, float(r @ np.linalg.solve(predicted, r))


def intersect_rays(observations: list[RayObservation], model: ErrorModel, reject_outliers: bool = True
                   ) -> Intersection:
    """Intersect two or more rays of one point (see the module docstring)."""
    used = list(observations)
    nan3 = np.full(3, np.nan)
    if len(used) < 2:
        return Intersection(nan3, np.full((3, 3), np.nan), used, failure="fewer than two rays")
    directions = np.array([o.direction_world for o in used])
    if float(np.degrees(np.arccos(np.clip(directions @ directions.T, -1.0, 1.0))).max()) < MIN_RAY_ANGLE_DEG:
        return Intersection(nan3, np.full((3, 3), np.nan), used,
                            failure="the rays are parallel (same viewpoint and direction): mark the point in frames "
                                    "further apart")
    X0 = closest_point_to_rays(used)
    behind = [o.frame.image for o in used if not o.in_front(X0)]
    if behind:
        return Intersection(nan3, np.full((3, 3), np.nan), used,
                            failure=f"the rays meet at or behind the camera of {', '.join(behind)}")
    rejected: list[RayObservation] = []
    limit = chi2.ppf(REJECT_PROBABILITY, 2)
    try:
        X, cov_X, chi2_value = _solve(used, model, X0)
        while reject_outliers and len(used) >= 3 and chi2_value > chi2.ppf(SUSPECT_PROBABILITY, 2 * len(used) - 3):
            # The suspect is the ray whose removal leaves the most consistent set (the smallest chi-square of the
            # others); it goes if it fails its own test. Choosing by the largest test statistic instead blames a
            # good ray when the two others are close together and the blunder lies along their epipolar line.
            trials = [_leave_out(used, k, model, X) for k in range(len(used))]
            worst = int(np.argmin([chi2_others for chi2_others, _ in trials]))
            if trials[worst][1] <= limit:
                break
            rejected.append(used.pop(worst))
            X, cov_X, chi2_value = _solve(used, model, closest_point_to_rays(used))
    except np.linalg.LinAlgError:
        return Intersection(nan3, np.full((3, 3), np.nan), used, rejected,
                            failure="the rays do not meet in front of the cameras (parallel or diverging)")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(cov_X))):
        return Intersection(nan3, np.full((3, 3), np.nan), used, rejected,
                            failure="the rays do not determine a point (nearly parallel)")
    behind = [o.frame.image for o in used if not o.in_front(X)]
    if behind:
        return Intersection(nan3, np.full((3, 3), np.nan), used, rejected,
                            failure=f"intersection lies behind the camera of {', '.join(behind)}")
    return Intersection(X, cov_X, used, rejected, chi2_value, 2 * len(used) - 3, angle_spread_deg(used, X))
