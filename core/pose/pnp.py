"""Exterior orientation of one image from surveyed control points (PnP), robust to mis-clicked marks.

The paper's section 2.3, made robust:

1. object points are centred on their centroid (UTM eastings near 3e5 and northings near 4.4e6 ruin the
   conditioning otherwise) and their spread is checked: fewer than 4 points, or points near one point or one
   line (from the singular values of the centred coordinates), is a `GeorigInputError`;
2. image marks are undistorted through the `CameraModel` (pinhole or fisheye) and solved in normalized
   coordinates (K = I) with `cv2.solvePnPGeneric(..., SOLVEPNP_SQPNP)` on random 4-point subsets (MSAC, a few
   iterations suffice with one blunder in ten), keeping only solutions with every point in front of the camera;
3. Levenberg-Marquardt refinement of the reprojection error in **distorted pixels**;
4. blunder test (data snooping): each point's leave-one-out residual `(I - H_ii)^-1 e_i` against the noise
   estimated without it (externally studentized, F-test at `ALPHA`; the noise estimate is pooled with a prior
   of `NOISE_PRIOR_PX` on `NOISE_PRIOR_DOF` degrees of freedom and floored at `NOISE_FLOOR_PX`); the
   worst failing point is marked OUTLIER and the pose re-solved from the rest, until no point fails; flagged
   points that agree with the final pose are taken back;
5. the paper's rejection of a pose whose RMSE exceeds 100 px, and a chirality check of the final pose.

The pose's 1-sigma comes from the Jacobian, scaled by the a-posteriori noise of the points kept.
Frames: `R_world_camera` maps OpenCV camera vectors to world (E, N, U of the projected CRS); `position` is the
camera centre (E, N, h) in metres; omega/phi/kappa are Pix4D's (`core.geo.rotations.opk_from_R_world_camera`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Mapping

import cv2
import numpy as np
from scipy.stats import f as f_distribution

from core.camera import CameraModel
from core.errors import GeorigInputError
from core.geo.rotations import opk_from_R_world_camera

MIN_POINTS = 4
MAX_RMSE_PX = 100.0            # the paper's rejection of a failed solution
NOISE_FLOOR_PX = 0.3           # per-axis noise below which no mark is called a blunder
NOISE_PRIOR_PX = 0.5           # typical per-axis click noise, pooled with the measured noise ...
NOISE_PRIOR_DOF = 4            # ... with this weight (degrees of freedom), so that few points can be tested
ALPHA = 1e-4                   # false-alarm rate of the per-point blunder test
RANSAC_THRESHOLD_PX = 12.0     # MSAC inlier threshold for the initial solution only
RANSAC_CONFIDENCE = 0.999
RANSAC_MAX_ITERATIONS = 200
ONE_POINT_SPREAD_M = 0.01      # RMS spread below which the points are "one point"
LINE_RATIO = 0.02              # second / first principal spread below which the points are "one line"

STATUS_OK = "OK"
STATUS_OUTLIER = "OUTLIER"
POSE_OK = "OK"
POSE_REJECTED = "REJECTED"
POSE_PARAMETERS = ("E_m", "N_m", "H_m", "omega_deg", "phi_deg", "kappa_deg")


@dataclass
class PointResult:
    """One mark after the solution. `residual_px`: distance between the mark and the reprojected GCP (for an
    OUTLIER, against the pose solved without it); `test`: its blunder statistic / the threshold (> 1 fails)."""

    id: str
    u: float
    v: float
    residual_px: float
    status: str
    residual_uv: tuple[float, float] = (math.nan, math.nan)
    test: float = math.nan

    def to_dict(self) -> dict:
        return {"id": self.id, "u": self.u, "v": self.v, "residual_px": _round(self.residual_px, 4),
                "residual_u_px": _round(self.residual_uv[0], 4), "residual_v_px": _round(self.residual_uv[1], 4),
                "test": _round(self.test, 4), "status": self.status}


@dataclass
class ImagePose:
    """The exterior orientation of one image.

    `R_world_camera`: OpenCV camera axes to world axes; `position`: camera centre (E, N, h) in metres.
    `rmse_px`: RMS of the residual norms of the OK points; `sigma_px`: a-posteriori per-axis noise.
    `std`: 1-sigma of E, N, H (m) and omega, phi, kappa (deg); `covariance`: 6x6 in that order.
    """

    image: str
    R_world_camera: np.ndarray
    position: np.ndarray
    rmse_px: float
    sigma_px: float
    std: dict[str, float]
    covariance: np.ndarray
    points: list[PointResult]
    status: str = POSE_OK
    message: str = ""
    warnings: list[str] = field(default_factory=list)

    @property
    def R_camera_world(self) -> np.ndarray:
        return self.R_world_camera.T

    @property
    def C_world(self) -> np.ndarray:
        """The camera centre (E, N, h), metres: the same as `position`."""
        return self.position

    @property
    def opk_deg(self) -> tuple[float, float, float]:
        """(omega, phi, kappa) in degrees, Pix4D's convention in the projected CRS."""
        return opk_from_R_world_camera(self.R_world_camera)

    @property
    def omega_deg(self) -> float:
        return self.opk_deg[0]

    @property
    def phi_deg(self) -> float:
        return self.opk_deg[1]

    @property
    def kappa_deg(self) -> float:
        return self.opk_deg[2]

    @property
    def outliers(self) -> list[PointResult]:
        return [p for p in self.points if p.status == STATUS_OUTLIER]

    @property
    def n_used(self) -> int:
        return sum(p.status == STATUS_OK for p in self.points)

    def to_dict(self) -> dict:
        omega, phi, kappa = self.opk_deg
        return {"image": self.image, "position": [float(v) for v in self.position],
                "omega_deg": omega, "phi_deg": phi, "kappa_deg": kappa,
                "R_world_camera": self.R_world_camera.tolist(), "rmse_px": _round(self.rmse_px, 4),
                "sigma_px": _round(self.sigma_px, 4), "std": {k: _round(v, 6) for k, v in self.std.items()},
                "status": self.status, "message": self.message,
                "points": [p.to_dict() for p in self.points]}


def _round(value: float, digits: int):
    return round(float(value), digits) if math.isfinite(value) else None


# --- geometry checks --------------------------------------------------------------------------------------------
def check_geometry(points_world: np.ndarray, where: str = "") -> None:
    """Refuse point sets that cannot fix a pose: fewer than 4, near one point, or near one line.

    Judged from the singular values of the centred coordinates (RMS spread along the principal axes, metres).
    """
    prefix = f"{where}: " if where else ""
    X = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
    if len(X) < MIN_POINTS:
        raise GeorigInputError(f"{prefix}only {len(X)} marked control point(s); PnP needs at least {MIN_POINTS} "
                               "(mark more points in this image)")
    spread = np.linalg.svd(X - X.mean(axis=0), compute_uv=False) / math.sqrt(len(X))
    if spread[0] < ONE_POINT_SPREAD_M:
        raise GeorigInputError(f"{prefix}the {len(X)} control points are all at one place (spread "
                               f"{spread[0] * 100:.1f} cm): degenerate geometry, mark points spread over the image")
    if spread[1] < LINE_RATIO * spread[0]:
        raise GeorigInputError(f"{prefix}the {len(X)} control points lie on one line (off-line spread "
                               f"{spread[1]:.3f} m over {spread[0]:.2f} m): degenerate geometry, the rotation about "
                               "that line is undetermined; mark points off the line")


def _degenerate(points_world: np.ndarray) -> bool:
    try:
        check_geometry(points_world)
    except GeorigInputError:
        return True
    return False


# --- projection and refinement -----------------------------------------------------------------------------------
def project_with_jacobian(camera: CameraModel, X: np.ndarray, rvec: np.ndarray, tvec: np.ndarray):
    """Distorted pixels (N, 2) of points X (N, 3) with `X_camera = R(rvec) X + tvec`, and d(pixels)/d(rvec, tvec)
    as (2N, 6), rows interleaved u0, v0, u1, v1, ..."""
    pts = np.ascontiguousarray(X, dtype=np.float64).reshape(-1, 1, 3)
    rvec = np.asarray(rvec, dtype=np.float64).reshape(3, 1)
    tvec = np.asarray(tvec, dtype=np.float64).reshape(3, 1)
    if camera.model == "fisheye":
        uv, jac = cv2.fisheye.projectPoints(pts, rvec, tvec, camera.K, camera.dist)
        J = jac[:, 8:14]  # [fx, fy, cx, cy, k1..k4, rvec(3), tvec(3), alpha]
    else:
        uv, jac = cv2.projectPoints(pts, rvec, tvec, camera.K, camera.dist)
        J = jac[:, 0:6]   # [rvec(3), tvec(3), fx, fy, cx, cy, dist...]
    return uv.reshape(-1, 2), np.asarray(J, dtype=np.float64)


def refine_pose_lm(camera: CameraModel, X: np.ndarray, uv: np.ndarray, rvec: np.ndarray, tvec: np.ndarray,
                   max_iterations: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """Levenberg-Marquardt on the reprojection error in distorted pixels; returns (rvec, tvec)."""
    p = np.concatenate([np.ravel(rvec), np.ravel(tvec)]).astype(np.float64)
    target = np.asarray(uv, dtype=np.float64).reshape(-1)

    def evaluate(params):
        pred, J = project_with_jacobian(camera, X, params[:3], params[3:])
        return pred.reshape(-1) - target, J

    r, J = evaluate(p)
    cost = float(r @ r)
    damping = 1e-3
    for _ in range(max_iterations):
        A = J.T @ J
        g = J.T @ r
        diag = np.diag(np.diag(A) + 1e-12)
        try:
            step = np.linalg.solve(A + damping * diag, -g)
        except np.linalg.LinAlgError:
            break
        p_new = p + step
        r_new, J_new = evaluate(p_new)
        cost_new = float(r_new @ r_new)
        if np.isfinite(cost_new) and cost_new <= cost:
            converged = cost - cost_new <= 1e-12 * max(cost, 1e-30) or np.linalg.norm(step) < 1e-12
            p, r, J, cost = p_new, r_new, J_new, cost_new
            damping = max(damping / 10.0, 1e-9)
            if converged:
                break
        else:
            damping *= 10.0
            if damping > 1e8:
                break
    return p[:3].copy(), p[3:].copy()


def _camera_depths(X: np.ndarray, rvec: np.ndarray, tvec: np.ndarray) -> np.ndarray:
    R, _ = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64).reshape(3, 1))
    return (X @ R.T + np.ravel(tvec))[:, 2]


def _sqpnp(X: np.ndarray, xy: np.ndarray, in_front_only: bool = True):
    """SQPnP solutions (rvec, tvec) in normalized coordinates (by default only those with every point in front
    of the camera)."""
    try:
        count, rvecs, tvecs, _ = cv2.solvePnPGeneric(
            np.ascontiguousarray(X, dtype=np.float64), np.ascontiguousarray(xy, dtype=np.float64),
            np.eye(3), None, flags=cv2.SOLVEPNP_SQPNP)
    except cv2.error:
        return []
    solutions = []
    for rvec, tvec in zip(rvecs[:count], tvecs[:count]):
        if not in_front_only or np.all(_camera_depths(X, rvec, tvec) > 0):
            solutions.append((np.ravel(rvec), np.ravel(tvec)))
    return solutions


def _normalized_residuals(X: np.ndarray, xy: np.ndarray, rvec, tvec) -> np.ndarray:
    R, _ = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64).reshape(3, 1))
    Xc = X @ R.T + np.ravel(tvec)
    with np.errstate(divide="ignore", invalid="ignore"):
        proj = Xc[:, :2] / Xc[:, 2:3]
    d = np.linalg.norm(proj - xy, axis=1)
    d[~(Xc[:, 2] > 0)] = np.inf
    return d


def _initial_inliers(camera: CameraModel, X: np.ndarray, xy: np.ndarray, rng: np.random.Generator):
    """MSAC over 4-point SQPnP solutions in normalized coordinates: (rvec, tvec, inlier mask) or None."""
    n = len(X)
    threshold = RANSAC_THRESHOLD_PX / math.sqrt(camera.fx * camera.fy)
    best = None
    candidates = [np.arange(n)]  # the all-points solution first: exact with no blunder
    iterations, needed = 0, RANSAC_MAX_ITERATIONS
    while candidates or iterations < needed:
        subset = candidates.pop() if candidates else rng.choice(n, size=MIN_POINTS, replace=False)
        iterations += 1
        if len(subset) < n and _degenerate(X[subset]):
            continue
        for rvec, tvec in _sqpnp(X[subset], xy[subset]):
            d = _normalized_residuals(X, xy, rvec, tvec)
            score = float(np.sum(np.minimum(d, threshold) ** 2))
            if best is None or score < best[0]:
                inliers = d < threshold
                best = (score, rvec, tvec, inliers)
                w = inliers.mean()
                if w >= 1.0:
                    needed = 0
                elif w > 0:
                    needed = min(RANSAC_MAX_ITERATIONS,
                                 int(math.ceil(math.log(1 - RANSAC_CONFIDENCE) / math.log(1 - w ** MIN_POINTS))))
        if iterations >= RANSAC_MAX_ITERATIONS:
            break
    if best is None:  # no solution with the points in front: keep one so that the chirality check reports it
        solutions = _sqpnp(X, xy, in_front_only=False)
        if not solutions:
            return None
        return solutions[0][0], solutions[0][1], np.ones(n, dtype=bool)
    _, rvec, tvec, inliers = best
    if inliers.sum() < MIN_POINTS or _degenerate(X[inliers]):
        inliers = np.ones(n, dtype=bool)
    return rvec, tvec, inliers


# --- blunder test ------------------------------------------------------------------------------------------------
@dataclass
class _Fit:
    rvec: np.ndarray
    tvec: np.ndarray
    residuals: np.ndarray      # (N, 2) predicted - marked, pixels, every point
    jacobian: np.ndarray       # (2N, 6)
    normal_inverse: np.ndarray  # (6, 6) inverse of J^T J over the inliers
    sse: float                 # sum of squared residuals of the inliers
    dof: int                   # 2 * n_inliers - 6


def _fit(camera, X, uv, inliers, rvec, tvec) -> _Fit:
    rvec, tvec = refine_pose_lm(camera, X[inliers], uv[inliers], rvec, tvec)
    pred, J = project_with_jacobian(camera, X, rvec, tvec)
    residuals = pred - uv
    rows = np.repeat(inliers, 2)
    J_in = J[rows]
    try:
        normal_inverse = np.linalg.inv(J_in.T @ J_in)
    except np.linalg.LinAlgError:
        normal_inverse = np.linalg.pinv(J_in.T @ J_in)
    sse = float(np.sum(residuals[inliers] ** 2))
    return _Fit(rvec, tvec, residuals, J, normal_inverse, sse, 2 * int(inliers.sum()) - 6)


def _threshold(dof: int) -> float:
    """Critical value of e^T S^-1 e / s^2 for a 2-D residual, with s estimated on `dof` degrees of freedom."""
    if dof <= 0:
        return math.inf
    return 2.0 * float(f_distribution.ppf(1.0 - ALPHA, 2, dof))


def _point_statistics(fit: _Fit, inliers: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per point: the blunder statistic / its threshold (> 1 fails), the leave-one-out residual (N, 2).

    Inliers: the deleted residual `(I - H_ii)^-1 e_i` tested against the noise estimated without the point
    (externally studentized). Others: the prediction residual against the inliers' fit, variance
    `s^2 (I + H_ii)`.
    """
    n = len(inliers)
    ratio = np.zeros(n)
    loo = fit.residuals.copy()
    for i in range(n):
        J_i = fit.jacobian[2 * i:2 * i + 2]
        H_ii = J_i @ fit.normal_inverse @ J_i.T
        e = fit.residuals[i]
        if inliers[i]:
            M = np.eye(2) - H_ii
            try:
                M_inv = np.linalg.inv(M)
            except np.linalg.LinAlgError:
                ratio[i] = 0.0
                continue
            q = float(e @ M_inv @ e)
            loo[i] = M_inv @ e
            dof = fit.dof - 2
            if dof <= 0:
                ratio[i] = 0.0  # the point is needed to fix the pose: nothing to test it against
                continue
            sse = max(fit.sse - q, 0.0)
        else:
            q = float(e @ np.linalg.inv(np.eye(2) + H_ii) @ e)
            dof, sse = max(fit.dof, 0), fit.sse
        s2 = max((sse + NOISE_PRIOR_DOF * NOISE_PRIOR_PX ** 2) / (dof + NOISE_PRIOR_DOF), NOISE_FLOOR_PX ** 2)
        ratio[i] = (q / s2) / _threshold(dof + NOISE_PRIOR_DOF)
    return ratio, loo, np.linalg.norm(loo, axis=1)


# --- pose uncertainty --------------------------------------------------------------------------------------------
def _pose_vector(rvec: np.ndarray, tvec: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """(E, N, H, omega, phi, kappa) from the centred-frame (rvec, tvec)."""
    R_camera_world, _ = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64).reshape(3, 1))
    C = origin - R_camera_world.T @ np.ravel(tvec)
    return np.concatenate([C, opk_from_R_world_camera(R_camera_world.T)])


def _pose_covariance(fit: _Fit, sigma_px: float) -> np.ndarray:
    """6x6 covariance of (E, N, H, omega, phi, kappa) by propagating sigma^2 (J^T J)^-1 through the pose map."""
    p0 = np.concatenate([fit.rvec, fit.tvec])
    zero = np.zeros(3)
    f0 = _pose_vector(p0[:3], p0[3:], zero)
    D = np.zeros((6, 6))
    for k in range(6):
        h = 1e-7 if k < 3 else 1e-6 * max(1.0, float(np.linalg.norm(fit.tvec)))
        p = p0.copy()
        p[k] += h
        df = _pose_vector(p[:3], p[3:], zero) - f0
        df[3:] = (df[3:] + 180.0) % 360.0 - 180.0
        D[:, k] = df / h
    return D @ (sigma_px ** 2 * fit.normal_inverse) @ D.T


# --- public ------------------------------------------------------------------------------------------------------
def solve_image_pose(camera_model: CameraModel, gcps: Mapping[str, np.ndarray],
                     marks: Iterable, image: str = "", seed: int = 0) -> ImagePose:
    """The pose of one image from its marks: `marks` is a sequence of (id, u, v) or of `Mark`s.

    Marks naming an unknown GCP are left out with a warning (in `ImagePose.warnings`); a GCP marked twice keeps
    its first mark. Fewer than 4 usable points or degenerate geometry raise `GeorigInputError`. A solution
    with RMSE > 100 px or a kept point behind the camera comes back with status REJECTED and a message.
    Fast enough to call as marks change (a few ms for 20 points).
    """
    where = f"image {image}" if image else "image"
    warnings: list[str] = []
    ids, uv_list = [], []
    for mark in marks:
        point_id, u, v = (mark.point_id, mark.u, mark.v) if hasattr(mark, "point_id") else mark
        point_id = str(point_id)
        if point_id not in gcps:
            warnings.append(f"{where}: mark names unknown control point {point_id!r} (not in the GCP file); ignored")
            continue
        if point_id in ids:
            warnings.append(f"{where}: control point {point_id!r} is marked twice; the first mark is used")
            continue
        if not (math.isfinite(float(u)) and math.isfinite(float(v))):
            raise GeorigInputError(f"{where}: mark of {point_id!r} has a non-finite pixel position")
        ids.append(point_id)
        uv_list.append((float(u), float(v)))
    X_world = np.array([np.asarray(gcps[i], dtype=np.float64) for i in ids]).reshape(-1, 3)
    check_geometry(X_world, where)
    uv = np.array(uv_list, dtype=np.float64).reshape(-1, 2)
    origin = X_world.mean(axis=0)
    X = X_world - origin
    xy = camera_model.normalized(uv)
    if not np.all(np.isfinite(xy)):
        raise GeorigInputError(f"{where}: some marks cannot be undistorted (outside the calibrated image?)")

    start = _initial_inliers(camera_model, X, xy, np.random.default_rng(seed))
    if start is None:
        raise GeorigInputError(f"{where}: PnP found no pose for these marks; check the GCP coordinates, their "
                               "CRS and the point ids of the marks")
    rvec, tvec, inliers = start
    fit = _fit(camera_model, X, uv, inliers, rvec, tvec)
    seen = {inliers.tobytes()}
    for _ in range(4 * len(X)):
        ratio, _, _ = _point_statistics(fit, inliers)
        new = inliers.copy()
        failing = np.flatnonzero(inliers & (ratio > 1.0))
        if failing.size and inliers.sum() > MIN_POINTS:
            worst = failing[np.argmax(ratio[failing])]
            candidate = new.copy()
            candidate[worst] = False
            if not _degenerate(X[candidate]):
                new = candidate
        if np.array_equal(new, inliers):
            returning = np.flatnonzero(~inliers & (ratio < 1.0))
            if returning.size:
                new[returning[np.argmin(ratio[returning])]] = True
        if np.array_equal(new, inliers) or new.tobytes() in seen:
            break
        seen.add(new.tobytes())
        inliers = new
        fit = _fit(camera_model, X, uv, inliers, fit.rvec, fit.tvec)
    ratio, _, _ = _point_statistics(fit, inliers)

    residual_norm = np.linalg.norm(fit.residuals, axis=1)
    rmse = float(np.sqrt(np.mean(residual_norm[inliers] ** 2)))
    sigma = math.sqrt(fit.sse / fit.dof) if fit.dof > 0 else math.nan
    sigma_for_std = sigma if math.isfinite(sigma) else NOISE_FLOOR_PX
    covariance = _pose_covariance(fit, sigma_for_std)
    std = {name: float(math.sqrt(max(covariance[k, k], 0.0))) for k, name in enumerate(POSE_PARAMETERS)}
    R_camera_world, _ = cv2.Rodrigues(fit.rvec.reshape(3, 1))
    position = origin - R_camera_world.T @ fit.tvec
    points = [PointResult(i, float(uv[k, 0]), float(uv[k, 1]), float(residual_norm[k]),
                          STATUS_OK if inliers[k] else STATUS_OUTLIER,
                          (float(fit.residuals[k, 0]), float(fit.residuals[k, 1])), float(ratio[k]))
              for k, i in enumerate(ids)]
    status, message = POSE_OK, ""
    behind = [ids[k] for k in np.flatnonzero(inliers & ~(_camera_depths(X, fit.rvec, fit.tvec) > 0))]
    if behind:
        status, message = POSE_REJECTED, (f"points {', '.join(behind)} are behind the camera (chirality check): "
                                          "check the GCP coordinates and the point ids of the marks")
    elif rmse > MAX_RMSE_PX:
        status, message = POSE_REJECTED, f"RMSE {rmse:.1f} px > {MAX_RMSE_PX:.0f} px: no consistent pose"
    for p in points:
        if p.status == STATUS_OUTLIER:
            warnings.append(f"{where}: mark of {p.id!r} is a blunder ({p.residual_px:.1f} px from the pose of the "
                            "other points); left out")
    return ImagePose(image=image, R_world_camera=R_camera_world.T.copy(), position=position, rmse_px=rmse, sigma_px=sigma,
                     std=std, covariance=covariance, points=points, status=status, message=message,
                     warnings=warnings)
