"""Levenberg-Marquardt refinement of a calibration with any subset of the intrinsics free, and its covariance.

Why not `cv2.calibrateCamera` for this: parameter selection compares many nested models (each one parameter group
more or less) and cross-validation refits subsets of the views; each of those starts from a solution that is
already close, where a few Gauss-Newton steps with the poses eliminated (Schur complement) cost milliseconds,
against a full OpenCV solve from scratch per trial. The residuals and Jacobians are OpenCV's own
(`cv2.projectPoints`, `cv2.fisheye.projectPoints`), so the optimum is the one OpenCV's solver reaches.

Parameters, by name (`ALL_PARAMS[model]`): fx, fy, cx, cy (px), then the distortion coefficients in OpenCV order:
pinhole k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4 (Brown-Conrady with the rational and thin-prism terms);
fisheye k1..k4 (Kannala-Brandt). "f" stands for a common focal length when the aspect ratio is held: fy, with
fx = aspect * fy (aspect as it is in the starting K, normally 1).
Units: pixels for residuals and the focal/centre terms; the distortion terms are unitless.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

PINHOLE_DIST = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4")
FISHEYE_DIST = ("k1", "k2", "k3", "k4")
ALL_PARAMS = {"pinhole": ("fx", "fy", "cx", "cy") + PINHOLE_DIST, "fisheye": ("fx", "fy", "cx", "cy") + FISHEYE_DIST}
_K_INDEX = {"fx": (0, 0), "fy": (1, 1), "cx": (0, 2), "cy": (1, 2)}


@dataclass
class Fit:
    """A refined calibration: intrinsics, poses, the sum of squared residuals and the normal-equation blocks.

    `names` are the free intrinsics (with "f" for a held aspect ratio); `S` is the Schur complement of the
    normal matrix on them (poses eliminated), `V_inv[i]` (6, 6) and `W[i]` (n, 6) the pose blocks of view i, so
    that the joint covariance of intrinsics and poses follows (uncertainty.projection_sigma_at_distance)."""

    model: str
    K: np.ndarray
    dist: np.ndarray
    rvecs: list[np.ndarray]
    tvecs: list[np.ndarray]
    names: list[str]
    ssr: float
    n_obs: int
    S: np.ndarray
    V_inv: np.ndarray  # (N, 6, 6)
    W: np.ndarray      # (N, n, 6)

    @property
    def dof(self) -> int:
        return self.n_obs - len(self.names) - 6 * len(self.rvecs)

    @property
    def sigma2(self) -> float:
        """The corner noise variance (px^2 per coordinate) estimated from the residuals."""
        return self.ssr / max(self.dof, 1)

    def covariance(self) -> np.ndarray | None:
        """Covariance of the free intrinsics (order of `names`), or None when the views do not determine them."""
        if not self.names:
            return np.zeros((0, 0))
        if not np.all(np.isfinite(self.S)) or np.any(np.diag(self.S) <= 0):
            return None
        scale = np.sqrt(np.diag(self.S))  # conditioning of the correlation structure, not of the units
        normalised = self.S / np.outer(scale, scale)
        if np.linalg.cond(normalised) > 1e12:
            return None
        return np.linalg.inv(normalised) / np.outer(scale, scale) * self.sigma2


def full_dist(model: str, dist: np.ndarray) -> np.ndarray:
    """`dist` padded with zeros to the model's full coefficient count (12 pinhole, 4 fisheye)."""
    n = len(ALL_PARAMS[model]) - 4
    d = np.zeros(n)
    values = np.asarray(dist, dtype=np.float64).ravel()[:n]
    d[:len(values)] = values
    return d


def _skew(w: np.ndarray) -> np.ndarray:
    """Cross-product matrices (..., 3, 3) of vectors (..., 3)."""
    out = np.zeros(w.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
    return out


def rodrigues(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation matrices (N, 3, 3) of rotation vectors (N, 3) and their derivatives (N, 3, 3, 3), [n, k] = dR/dv_k
    (Gallego and Yezzi's closed form, dR/dv_k = (v_k [v]x + [v x (I - R) e_k]x) R / |v|^2; [e_k]x near zero):
    cv2.Rodrigues for all views at once, without a Python loop."""
    v = np.asarray(v, dtype=np.float64).reshape(-1, 3)
    theta = np.linalg.norm(v, axis=1)
    small = theta < 1e-9
    safe = np.where(small, 1.0, theta)
    axis_skew = _skew(v / safe[:, None])
    s, c = np.sin(theta)[:, None, None], np.cos(theta)[:, None, None]
    R = np.eye(3) + s * axis_skew + (1 - c) * axis_skew @ axis_skew
    eye = np.eye(3)
    V = _skew(v)
    dR = np.empty((len(v), 3, 3, 3))
    for k in range(3):
        w = np.cross(v, (eye - R)[:, :, k])
        dR[:, k] = (v[:, k, None, None] * V + _skew(w)) @ R / (safe ** 2)[:, None, None]
        dR[small, k] = _skew(eye[k])
    return R, dR


def _project_all(model, obj, rvecs, tvecs, K, dist, jacobian=True):
    """Residual-order projections (2N,) of every view's points, with the Jacobians on the intrinsics (2N, n_all)
    and on the poses (2N, 6; rows of view i belong to its pose): the points are moved into the camera frame here
    (one OpenCV call for all views instead of one per view); the chain rule through `rodrigues` gives the
    rotation columns."""
    R, dR = rodrigues(np.hstack(rvecs).T)
    counts = [len(o) for o in obj]
    points = np.vstack(obj)
    R_points = np.repeat(R, counts, axis=0)
    X = (np.einsum("pab,pb->pa", R_points, points) + np.repeat(np.hstack(tvecs).T, counts, axis=0)).reshape(-1, 1, 3)
    zero = np.zeros(3)
    if model == "pinhole":
        proj, J = cv2.projectPoints(X, zero, zero, K, dist)
        J_point, J_intr = J[:, 3:6], J[:, 6:6 + 4 + len(dist)]
    else:
        proj, J = cv2.fisheye.projectPoints(X, zero, zero, K, dist)
        J_point, J_intr = J[:, 11:14], J[:, :8]
    if not jacobian:
        return proj.reshape(-1), None, None
    dR_points = np.repeat(dR, counts, axis=0)                                     # (N, 3, 3, 3)
    dXc_dr = np.einsum("nkab,nb->nak", dR_points, points)                         # (N, 3 axes, 3 components)
    G = J_point.reshape(-1, 2, 3)
    B = np.concatenate([np.einsum("nua,nak->nuk", G, dXc_dr), G], axis=2).reshape(-1, 6)
    return proj.reshape(-1), J_intr, B


def point_jacobians(fit: Fit, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For camera-frame points X (P, 3): the pixels' Jacobian on the fit's free intrinsics (P, 2, n) and on the
    point itself (P, 2, 3)."""
    zero = np.zeros((3, 1))
    _, J_intr, B = _project_all(fit.model, [np.asarray(X, dtype=np.float64)], [zero], [zero], fit.K, fit.dist)
    A = _intrinsic_jacobian(J_intr, _columns(fit.model, fit.names, fit.K[0, 0] / fit.K[1, 1]))
    return A.reshape(len(X), 2, -1), B[:, 3:6].reshape(len(X), 2, 3)


def _columns(model: str, names: list[str], aspect: float) -> list:
    index = {name: k for k, name in enumerate(ALL_PARAMS[model])}
    return [("f", aspect) if name == "f" else (index[name], None) for name in names]


def _intrinsic_jacobian(J_all, columns):
    out = np.empty((J_all.shape[0], len(columns)))
    for k, (col, aspect) in enumerate(columns):
        out[:, k] = aspect * J_all[:, 0] + J_all[:, 1] if col == "f" else J_all[:, col]
    return out


def _apply(model, K, dist, names, delta, aspect):
    K, dist = K.copy(), dist.copy()
    offset = {name: k - 4 for k, name in enumerate(ALL_PARAMS[model])}
    for name, d in zip(names, delta):
        if name == "f":
            K[1, 1] += d
            K[0, 0] = aspect * K[1, 1]
        elif name in _K_INDEX:
            K[_K_INDEX[name]] += d
        else:
            dist[offset[name]] += d
    return K, dist


def _ssr(model, obj, img_flat, K, dist, rvecs, tvecs) -> float:
    proj, _, _ = _project_all(model, obj, rvecs, tvecs, K, dist, jacobian=False)
    e = proj - img_flat
    return float(e @ e)


def _normal_blocks(model, obj, img_flat, K, dist, rvecs, tvecs, columns, starts):
    """U, g (intrinsics), W (N, n, 6), V (N, 6, 6), gb (N, 6) (per view), SSR, observation count; `starts` are
    the first residual row of each view."""
    proj, J_intr, B_all = _project_all(model, obj, rvecs, tvecs, K, dist)
    e_all = proj - img_flat
    A_all = _intrinsic_jacobian(J_intr, columns)
    U, g = A_all.T @ A_all, A_all.T @ e_all
    W = np.add.reduceat(A_all[:, :, None] * B_all[:, None, :], starts, axis=0)
    V = np.add.reduceat(B_all[:, :, None] * B_all[:, None, :], starts, axis=0)
    gb = np.add.reduceat(B_all * e_all[:, None], starts, axis=0)
    return U, g, W, V, gb, float(e_all @ e_all), e_all.size


def _schur(U, W, V_inv):
    return U - np.einsum("inj,ijk,imk->nm", W, V_inv, W)


def refine(model: str, obj: list[np.ndarray], img: list[np.ndarray], K: np.ndarray, dist: np.ndarray,
           rvecs: list[np.ndarray], tvecs: list[np.ndarray], names: list[str], iterations: int = 30) -> Fit:
    """Minimise the squared reprojection error over the intrinsics in `names` and every view's pose.

    `obj` (M_i, 3) board points (m), `img` (M_i, 2) pixels; `K`, `dist` (any length, padded to the full set)
    and the poses start the iteration. Fixed intrinsics keep their starting values."""
    obj = [np.asarray(o, dtype=np.float64).reshape(-1, 3) for o in obj]
    img_flat = np.concatenate([np.asarray(i, dtype=np.float64).reshape(-1) for i in img])
    starts = np.concatenate([[0], np.cumsum([2 * len(o) for o in obj])[:-1]]).astype(int)
    K = np.asarray(K, dtype=np.float64).copy()
    dist = full_dist(model, dist)
    rvecs = [np.asarray(r, dtype=np.float64).reshape(3, 1).copy() for r in rvecs]
    tvecs = [np.asarray(t, dtype=np.float64).reshape(3, 1).copy() for t in tvecs]
    aspect = K[0, 0] / K[1, 1]
    columns = _columns(model, names, aspect)
    n = len(columns)
    lam = 1e-4
    blocks = _normal_blocks(model, obj, img_flat, K, dist, rvecs, tvecs, columns, starts)
    eye6 = np.eye(6)
    for _ in range(iterations):
        U, g, W, V, gb, ssr, _ = blocks
        V_inv = np.linalg.inv(V + lam * V * eye6)  # damped on the diagonal
        S = _schur(U + lam * U * np.eye(n), W, V_inv)
        rhs = g - np.einsum("inj,ijk,ik->n", W, V_inv, gb)
        try:
            delta_a = -np.linalg.solve(S, rhs) if n else np.zeros(0)
        except np.linalg.LinAlgError:
            break
        new_K, new_dist = _apply(model, K, dist, names, delta_a, aspect)
        delta_b = -np.einsum("ijk,ik->ij", V_inv, gb + np.einsum("inj,n->ij", W, delta_a))
        new_r = [r + d[:3, None] for r, d in zip(rvecs, delta_b)]
        new_t = [t + d[3:, None] for t, d in zip(tvecs, delta_b)]
        new_ssr = _ssr(model, obj, img_flat, new_K, new_dist, new_r, new_t)
        if np.isfinite(new_ssr) and new_ssr <= ssr:
            K, dist, rvecs, tvecs = new_K, new_dist, new_r, new_t
            blocks = _normal_blocks(model, obj, img_flat, K, dist, rvecs, tvecs, columns, starts)
            lam = max(lam / 10, 1e-9)
            if ssr - new_ssr < 1e-10 * ssr:
                break
        else:
            lam *= 10
            if lam > 1e6:
                break
    U, g, W, V, gb, ssr, n_obs = blocks
    V_inv = np.linalg.inv(V)
    return Fit(model, K, dist, rvecs, tvecs, list(names), ssr, n_obs, _schur(U, W, V_inv), V_inv, W)
