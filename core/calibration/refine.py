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
    that the joint covariance of intrinsics and poses follows (uncertainty.projection_sigma_at_distance).
    Per view i, at the solution: `S_views[i]` (n, n), its share of S (U_i - W_i V_i^-1 W_i^T), `rhs_views[i]`
    (n,), its share of the pose-eliminated gradient, `ssr_views[i]` and `obs_views[i]`, so that the solution
    without some views follows in one Gauss-Newton step (`without_views`)."""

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
    S_views: np.ndarray | None = None    # (N, n, n)
    rhs_views: np.ndarray | None = None  # (N, n)
    ssr_views: np.ndarray | None = None  # (N,)
    obs_views: np.ndarray | None = None  # (N,)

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

    def without_views(self, held: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, int] | None:
        """The free intrinsics' change (order of `names`) when the views `held` (indices) are left out, by one
        Gauss-Newton step from this solution with the other views' poses re-optimised (the per-view blocks), the
        Schur complement of the remaining views, their SSR and observation count; None when the remaining views
        do not determine the intrinsics. The step is exact for a linear problem; from a converged fit the
        views left out move the solution by a fraction of its 1-sigma, where the problem is linear to well
        under a percent of the change (measured against iterated refits: `tests/calibration/test_refine.py`)."""
        keep = np.ones(len(self.rvecs), bool)
        keep[np.asarray(held, dtype=int)] = False
        S_keep = self.S_views[keep].sum(axis=0)
        rhs_keep = self.rhs_views[keep].sum(axis=0)
        rhs_all = self.rhs_views.sum(axis=0)
        try:
            # The full fit's own residual step (about 0 at convergence) is taken off, so only the views' share
            # of the change remains.
            delta = -np.linalg.solve(S_keep, rhs_keep) + np.linalg.solve(self.S, rhs_all)
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(delta)):
            return None
        return delta, S_keep, float(self.ssr_views[keep].sum()), int(self.obs_views[keep].sum())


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


class _Views:
    """The views' board points in a zero-padded (views, points of the largest view) layout, in which the
    per-view products are batched matrix products, and where each point and residual row of the stacked order
    (view after view) sits in it."""

    def __init__(self, obj: list[np.ndarray]):
        counts = np.array([len(o) for o in obj])
        self.n_views, self.size = len(obj), int(counts.max())
        self.point_index = np.concatenate([k * self.size + np.arange(c) for k, c in enumerate(counts)])
        self.row_index = (2 * self.point_index[:, None] + np.arange(2)).ravel()
        self.row_counts = 2 * counts  # residual rows per view
        self.points = self.padded(np.vstack(obj), self.point_index, self.size)  # (views, size, 3)

    def padded(self, X: np.ndarray, index: np.ndarray, length: int) -> np.ndarray:
        """Stacked rows X (len(index), ...) to (views, length, ...), zeros after a view's last row."""
        out = np.zeros((self.n_views * length,) + X.shape[1:])
        out[index] = X
        return out.reshape((self.n_views, length) + X.shape[1:])

    def padded_rows(self, X: np.ndarray) -> np.ndarray:
        """Residual-order rows (2M, ...) to (views, 2 x size, ...)."""
        return self.padded(X, self.row_index, 2 * self.size)


# OpenCV's pinhole coefficient counts: k1 k2 p1 p2 k3, + k4 k5 k6 (rational), + s1..s4 (thin prism).
_PINHOLE_LENGTHS = (5, 8, 12)


def _pinhole_length(dist: np.ndarray, columns) -> int:
    """The shortest OpenCV coefficient list that holds every nonzero coefficient of `dist` (12) and every free
    one in `columns`: `projectPoints` costs 3.6x less with 5 coefficients than with 12 (its Jacobian on all of
    them), with the same projections and Jacobian columns."""
    nonzero = np.flatnonzero(np.asarray(dist) != 0)
    needed = max([int(nonzero[-1]) + 1 if nonzero.size else 0]
                 + [col - 3 for col, _ in columns if col != "f" and col >= 4])
    return next(n for n in _PINHOLE_LENGTHS if n >= needed)


def _project_all(model, views: _Views, rvecs, tvecs, K, dist, columns=()):
    """Residual-order projections (2M,) of every view's points, with the Jacobians on the intrinsics (2M, n: the
    first n of ALL_PARAMS, at least those in `columns`) and on the poses (2M, 6; rows of view i belong to its
    pose): the points are moved into the camera frame here (one OpenCV call for all views instead of one
    per view); the chain rule through `rodrigues` gives the rotation columns."""
    R, dR = rodrigues(np.hstack(rvecs).T)
    P = views.points
    X = (np.matmul(P, R.transpose(0, 2, 1)) + np.hstack(tvecs).T[:, None, :]).reshape(-1, 3)[views.point_index]
    zero = np.zeros(3)
    if model == "pinhole":
        dist = dist[:_pinhole_length(dist, columns)]
        proj, J = cv2.projectPoints(X.reshape(-1, 1, 3), zero, zero, K, dist)
        J_point, J_intr = J[:, 3:6], J[:, 6:6 + 4 + len(dist)]
    else:
        proj, J = cv2.fisheye.projectPoints(X.reshape(-1, 1, 3), zero, zero, K, dist)
        J_point, J_intr = J[:, 11:14], J[:, :8]
    # d(R p)/d r_k = dR_k p for every point: (views, size, 3 k x 3 components), then in stacked order.
    dX_dr = np.matmul(P, dR.reshape(-1, 9, 3).transpose(0, 2, 1)).reshape(-1, 3, 3)[views.point_index]
    G = J_point.reshape(-1, 2, 3)                                   # d pixel / d camera-frame point
    B_rotation = np.matmul(G, dX_dr.transpose(0, 2, 1))             # (M, 2, 3 k)
    B = np.concatenate([B_rotation, G], axis=2).reshape(-1, 6)
    return proj.reshape(-1), J_intr, B


def point_jacobians(fit: Fit, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For camera-frame points X (P, 3): the pixels' Jacobian on the fit's free intrinsics (P, 2, n) and on the
    point itself (P, 2, 3)."""
    zero = np.zeros((3, 1))
    views = _Views([np.asarray(X, dtype=np.float64).reshape(-1, 3)])
    columns = _columns(fit.model, fit.names, fit.K[0, 0] / fit.K[1, 1])
    _, J_intr, B = _project_all(fit.model, views, [zero], [zero], fit.K, fit.dist, columns)
    A = _intrinsic_jacobian(J_intr, columns)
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


def _normal_blocks(model, views: _Views, img_flat, K, dist, rvecs, tvecs, columns):
    """U_views (N, n, n), g_views (N, n) (intrinsics), W (N, n, 6), V (N, 6, 6), gb (N, 6), per view; SSR and
    observation count per view (N,); U and g are the sums over the views.

    Every product is per view (small matrices), the sum of squares an einsum: OpenBLAS threads its dot product
    and matrix-vector product from about 10,000 elements, and on a busy machine waiting for its second thread
    costs 50x the arithmetic (measured: a 10,044-element dot 0.73 ms threaded, 0.013 ms not)."""
    proj, J_intr, B_all = _project_all(model, views, rvecs, tvecs, K, dist, columns)
    e_all = proj - img_flat
    A_all = _intrinsic_jacobian(J_intr, columns)
    A_views, B_views, e_views = views.padded_rows(A_all), views.padded_rows(B_all), views.padded_rows(e_all)
    A_views_T, B_views_T = A_views.transpose(0, 2, 1), B_views.transpose(0, 2, 1)
    U_views = np.matmul(A_views_T, A_views)
    g_views = np.matmul(A_views_T, e_views[:, :, None])[:, :, 0]
    W = np.matmul(A_views_T, B_views)
    V = np.matmul(B_views_T, B_views)
    gb = np.matmul(B_views_T, e_views[:, :, None])[:, :, 0]
    ssr_views = np.einsum("vr,vr->v", e_views, e_views)
    return U_views, g_views, W, V, gb, ssr_views, views.row_counts


def _schur(U, W, V_inv):
    """U - sum_i W_i V_i^-1 W_i^T: the intrinsics' normal matrix with the poses eliminated."""
    return U - np.matmul(np.matmul(W, V_inv), W.transpose(0, 2, 1)).sum(axis=0)


def refine(model: str, obj: list[np.ndarray], img: list[np.ndarray], K: np.ndarray, dist: np.ndarray,
           rvecs: list[np.ndarray], tvecs: list[np.ndarray], names: list[str], iterations: int = 30) -> Fit:
    """Minimise the squared reprojection error over the intrinsics in `names` and every view's pose.

    `obj` (M_i, 3) board points (m), `img` (M_i, 2) pixels; `K`, `dist` (any length, padded to the full set)
    and the poses start the iteration. Fixed intrinsics keep their starting values. Each iteration projects
    once: the normal blocks at the trial point also give its SSR, which decides whether the step is taken."""
    obj = [np.asarray(o, dtype=np.float64).reshape(-1, 3) for o in obj]
    img_flat = np.concatenate([np.asarray(i, dtype=np.float64).reshape(-1) for i in img])
    views = _Views(obj)
    K = np.asarray(K, dtype=np.float64).copy()
    dist = full_dist(model, dist)
    rvecs = [np.asarray(r, dtype=np.float64).reshape(3, 1).copy() for r in rvecs]
    tvecs = [np.asarray(t, dtype=np.float64).reshape(3, 1).copy() for t in tvecs]
    aspect = K[0, 0] / K[1, 1]
    columns = _columns(model, names, aspect)
    n = len(columns)
    lam = 1e-7  # Gauss-Newton from the start (every refinement starts near its optimum); raised when a step fails
    blocks = _normal_blocks(model, views, img_flat, K, dist, rvecs, tvecs, columns)
    eye6 = np.eye(6)
    for _ in range(iterations):
        U_views, g_views, W, V, gb, ssr_views, _ = blocks
        U, g, ssr = U_views.sum(axis=0), g_views.sum(axis=0), float(ssr_views.sum())
        V_inv = np.linalg.inv(V + lam * V * eye6)  # damped on the diagonal
        S = _schur(U + lam * U * np.eye(n), W, V_inv)
        rhs = g - np.matmul(np.matmul(W, V_inv), gb[:, :, None]).sum(axis=0)[:, 0]
        try:
            delta_a = -np.linalg.solve(S, rhs) if n else np.zeros(0)
        except np.linalg.LinAlgError:
            break
        new_K, new_dist = _apply(model, K, dist, names, delta_a, aspect)
        delta_b = -np.matmul(V_inv, (gb + np.matmul(delta_a, W))[:, :, None])[:, :, 0]
        new_r = [r + d[:3, None] for r, d in zip(rvecs, delta_b)]
        new_t = [t + d[3:, None] for t, d in zip(tvecs, delta_b)]
        trial = _normal_blocks(model, views, img_flat, new_K, new_dist, new_r, new_t, columns)
        new_ssr = float(trial[5].sum())
        if np.isfinite(new_ssr) and new_ssr <= ssr:
            K, dist, rvecs, tvecs, blocks = new_K, new_dist, new_r, new_t, trial
            lam = max(lam / 10, 1e-9)
            if ssr - new_ssr < 1e-10 * ssr:
                break
        elif np.isfinite(new_ssr) and new_ssr - ssr < 1e-10 * ssr:
            break  # the step changes the fit by rounding only: at the optimum (damping more would not help)
        else:
            lam *= 10
            if lam > 1e6:
                break
    U_views, g_views, W, V, gb, ssr_views, obs_views = blocks
    V_inv = np.linalg.inv(V)
    WV_inv = np.matmul(W, V_inv)
    S_views = U_views - np.matmul(WV_inv, W.transpose(0, 2, 1))
    rhs_views = g_views - np.matmul(WV_inv, gb[:, :, None])[:, :, 0]
    return Fit(model, K, dist, rvecs, tvecs, list(names), float(ssr_views.sum()), int(obs_views.sum()),
               S_views.sum(axis=0), V_inv, W, S_views, rhs_views, ssr_views, obs_views)
