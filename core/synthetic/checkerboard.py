"""Checkerboard views rendered through a known `CameraModel`: test and demo data with exact truth.

Geometry. A board of `board_size = (cols, rows)` inner corners and squares of `square_m` metres has its corners at
board coordinates `(i * square_m, j * square_m, 0)`, i = 0..cols-1 fastest, j = 0..rows-1 (OpenCV's order). The
checker pattern has (cols + 1) x (rows + 1) squares; a white margin of one square surrounds it. A view is a pose
`R_camera_board, t_camera_board`: `X_camera = R_camera_board @ X_board + t_camera_board` (OpenCV camera axes).

Rendering. Every pixel's ray (from the camera model, computed once per camera) meets the board plane through a
homography; the pattern is evaluated analytically with exact box-filter coverage of each edge (the pixel footprint
comes from the local derivative of board coordinates), so edges are antialiased and every corner stays at its
true sub-pixel position (the filter is point-symmetric about the saddle). Only the board's bounding box is
evaluated, which makes a 1280x960 frame cost a few tens of milliseconds. Gaussian blur and noise are optional.
Pixel coordinates: origin at the centre of the top-left pixel (OpenCV).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from core.calibration.board import board_object_points
from core.calibration.rays import unit_rays
from core.camera.model import CameraModel
from core.prefetch import prefetched
from core.progress import check_cancel

BLACK = 0.12
WHITE = 0.88
BACKGROUND = 0.45


# --- per-camera ray map -------------------------------------------------------------------------------------------
RAY_GRID_STEP = 4  # the ray map is computed exactly every 4 px and interpolated bicubically in between


def pixel_rays(camera: CameraModel, step: int = RAY_GRID_STEP) -> tuple[np.ndarray, np.ndarray]:
    """Ray direction (H, W, 3) float32 of every pixel centre, camera frame, and a validity mask (H, W).

    Rays are exact on a grid every `step` px (plus a margin) and bicubic in between: rays vary smoothly, the
    interpolation error is far below 1e-3 px, and it is 16 times cheaper than unprojecting every pixel."""
    w, h = camera.image_size
    margin = 2  # grid nodes beyond each edge, so that the cubic kernel never extrapolates
    cols, rows = -(-w // step) + 2 * margin + 1, -(-h // step) + 2 * margin + 1
    gx = step * (np.arange(cols) - margin)   # node i at pixel x = step * (i - margin)
    gy = step * (np.arange(rows) - margin)
    mesh_x, mesh_y = np.meshgrid(gx.astype(np.float64), gy.astype(np.float64))
    rays, valid = unit_rays(camera, np.column_stack([mesh_x.ravel(), mesh_y.ravel()]))
    rays[~valid] = 0.0
    grid = rays.reshape(rows, cols, 3)
    full = _upsample_cubic(_upsample_cubic(grid, step, axis=1), step, axis=0)
    full = np.ascontiguousarray(full[step * margin:step * margin + h, step * margin:step * margin + w], np.float32)
    # A pixel is valid when every grid node its cubic kernel touches is valid.
    invalid = cv2.dilate((~valid).reshape(rows, cols).astype(np.uint8), np.ones((5, 5), np.uint8))
    big_invalid = np.repeat(np.repeat(invalid, step, axis=0), step, axis=1)
    full_valid = big_invalid[step * margin:step * margin + h, step * margin:step * margin + w] == 0
    full[~full_valid] = 0.0
    return full, full_valid


def _upsample_cubic(grid: np.ndarray, step: int, axis: int) -> np.ndarray:
    """Keys cubic (a = -0.5) interpolation of `grid` at `step` points per node interval along `axis`: output
    index step * i + p is node i plus p / step. Exact positions (OpenCV's resize and remap quantise them)."""
    g = np.moveaxis(grid, axis, 0)
    n = g.shape[0]
    out = np.zeros(((n - 3) * step,) + g.shape[1:])
    for p in range(step):
        t = p / step
        weights = (((-0.5 * t + 1.0) * t - 0.5) * t, (1.5 * t - 2.5) * t * t + 1.0,
                   ((-1.5 * t + 2.0) * t + 0.5) * t, (0.5 * t - 0.5) * t * t)
        # Output for node intervals 1..n-3: neighbours i-1, i, i+1, i+2.
        out[p::step] = sum(wk * g[k:n - 3 + k] for k, wk in enumerate(weights))
    # The first output sample is node 1 (node 0 only feeds the kernel): shift back by one interval.
    pad = np.zeros((step,) + g.shape[1:])
    return np.moveaxis(np.concatenate([pad, out]), 0, axis)


# --- rendering ----------------------------------------------------------------------------------------------------
def _step_coverage(p: np.ndarray, edge: float, footprint: np.ndarray) -> np.ndarray:
    """Fraction of a pixel (footprint width, same units as p) lying at p >= edge: exact box filter of a step."""
    return np.clip((p - edge) / footprint + 0.5, 0.0, 1.0)


def _square_wave(p: np.ndarray, footprint: np.ndarray) -> np.ndarray:
    """Box-filtered square wave (+1 on even unit intervals, -1 on odd) of p in square units; footprint < 1."""
    nearest = np.rint(p)
    delta = np.abs(p - nearest)
    sign = np.where(np.floor(p).astype(np.int64) % 2 == 0, 1.0, -1.0).astype(np.float32)
    return sign * np.minimum(1.0, 2.0 * delta / footprint)


class CheckerboardRenderer:
    """Renders views of one board through one camera; the ray map is computed once."""

    def __init__(self, camera: CameraModel, board_size: tuple[int, int], square_m: float):
        self.camera = camera
        self.board_size = (int(board_size[0]), int(board_size[1]))
        self.square_m = float(square_m)
        self.rays, self.valid = pixel_rays(camera)
        self.object_points = board_object_points(self.board_size, self.square_m)

    def corners_px(self, R_camera_board: np.ndarray, t_camera_board: np.ndarray) -> np.ndarray:
        """True inner-corner pixels (M, 2) of a view (NaN behind the camera)."""
        X = self.object_points @ np.asarray(R_camera_board).T + np.asarray(t_camera_board).ravel()
        return self.camera.project(X)

    def outline_board(self, margin_squares: float = 2.0, per_edge: int = 40) -> np.ndarray:
        """Points (N, 3) along a rectangle around the pattern, `margin_squares` beyond the inner corners."""
        cols, rows = self.board_size
        s = self.square_m
        x0, x1 = -margin_squares * s, (cols - 1 + margin_squares) * s
        y0, y1 = -margin_squares * s, (rows - 1 + margin_squares) * s
        a = np.linspace(0, 1, per_edge)
        xs = np.concatenate([x0 + a * (x1 - x0), np.full_like(a, x1), x1 - a * (x1 - x0), np.full_like(a, x0)])
        ys = np.concatenate([np.full_like(a, y0), y0 + a * (y1 - y0), np.full_like(a, y1), y1 - a * (y1 - y0)])
        return np.column_stack([xs, ys, np.zeros_like(xs)])

    def render(self, R_camera_board: np.ndarray, t_camera_board: np.ndarray, rng: np.random.Generator | None = None,
               noise_sigma: float = 0.0, blur_sigma: float = 0.0, gain: float = 1.0,
               background: np.ndarray | None = None) -> np.ndarray:
        """One gray uint8 view (H, W). `noise_sigma` in gray levels (0-255), `blur_sigma` in pixels.

        `background` (H, W) float32 in [0, 1] replaces the flat grey. Only the board's bounding box (plus the
        blur's reach) is evaluated and blurred; the rest is the background. Noise is drawn per frame.
        """
        w, h = self.camera.image_size
        R = np.asarray(R_camera_board, dtype=np.float64)
        t = np.asarray(t_camera_board, dtype=np.float64).ravel()
        if background is None:
            base = np.full((h, w), BACKGROUND, np.float32)
            image = np.full((h, w), min(255, int(BACKGROUND * gain * 255.0 + 0.5)), np.uint8)
        else:
            base = background.astype(np.float32)
            image = np.clip(base * gain * 255.0 + 0.5, 0, 255).astype(np.uint8)
        outline = self.outline_board(margin_squares=2.2) @ R.T + t
        uv = self.camera.project(outline)
        pad = 2 + int(np.ceil(4 * blur_sigma))
        if np.all(np.isfinite(uv)) and np.all(outline[:, 2] > 0):
            x0, y0 = np.floor(np.min(uv, axis=0)).astype(int) - pad
            x1, y1 = np.ceil(np.max(uv, axis=0)).astype(int) + pad + 1
            x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
        else:
            x0, y0, x1, y1 = 0, 0, w, h
        if x1 - x0 > 2 and y1 - y0 > 2:
            patch = self._render_patch(R, t, base[y0:y1, x0:x1], (x0, y0, x1, y1)) * gain
            if blur_sigma > 0:
                patch = cv2.GaussianBlur(patch, (0, 0), blur_sigma)
            image[y0:y1, x0:x1] = np.clip(patch * 255.0 + 0.5, 0, 255).astype(np.uint8)
        if noise_sigma > 0:
            rng = rng if rng is not None else np.random.default_rng()
            image = cv2.add(image, self._noise(rng, noise_sigma), dtype=cv2.CV_8U)
        return image

    def _noise(self, rng: np.random.Generator, sigma: float) -> np.ndarray:
        """A (H, W) float32 field of N(0, sigma^2) noise: a random window of a larger field drawn once per
        renderer (drawing 1.2 million normals per frame would cost more than the rendering)."""
        w, h = self.camera.image_size
        margin = 97
        if getattr(self, "_noise_bank", None) is None:
            self._noise_bank = rng.standard_normal((h + margin, w + margin), dtype=np.float32)
        dx, dy = rng.integers(0, margin, 2)
        field = self._noise_bank[dy:dy + h, dx:dx + w]
        return field * np.float32(sigma)

    def _render_patch(self, R, t, under: np.ndarray, box) -> np.ndarray:
        x0, y0, x1, y1 = box
        H_board_to_ray = np.column_stack([R[:, 0], R[:, 1], t])
        H_ray_to_board = np.linalg.inv(H_board_to_ray).astype(np.float32)
        d = self.rays[y0:y1, x0:x1]
        q = d @ H_ray_to_board.T
        inv_depth = q[..., 2]
        front = (inv_depth > 1e-9) & self.valid[y0:y1, x0:x1]
        safe = np.where(front, inv_depth, 1.0)
        s = self.square_m
        pu = q[..., 0] / safe / s   # board x in square units
        pv = q[..., 1] / safe / s
        du_dy, du_dx = np.gradient(pu)
        dv_dy, dv_dx = np.gradient(pv)
        foot_u = np.clip(np.abs(du_dx) + np.abs(du_dy), 1e-4, 0.95).astype(np.float32)
        foot_v = np.clip(np.abs(dv_dx) + np.abs(dv_dy), 1e-4, 0.95).astype(np.float32)
        cols, rows = self.board_size
        # Squares span [-1, cols] x [-1, rows] in square units (inner corners at 0..cols-1); the shift by one makes
        # the top-left square (index -1, -1) even, i.e. black.
        # The square wave is evaluated inside the pattern only (clamped half a footprint from its outline), so the
        # outline itself is antialiased once, by `in_pattern`, and does not show a grey seam.
        pu_in = np.clip(pu, -1.0 + 0.5 * foot_u, cols - 0.5 * foot_u)
        pv_in = np.clip(pv, -1.0 + 0.5 * foot_v, rows - 0.5 * foot_v)
        checker = _square_wave(pu_in + 1.0, foot_u) * _square_wave(pv_in + 1.0, foot_v)
        black_fraction = 0.5 * (1.0 + checker)
        in_pattern = (_step_coverage(pu, -1.0, foot_u) * (1 - _step_coverage(pu, float(cols), foot_u))
                      * _step_coverage(pv, -1.0, foot_v) * (1 - _step_coverage(pv, float(rows), foot_v)))
        on_board = (_step_coverage(pu, -2.0, foot_u) * (1 - _step_coverage(pu, cols + 1.0, foot_u))
                    * _step_coverage(pv, -2.0, foot_v) * (1 - _step_coverage(pv, rows + 1.0, foot_v)))
        pattern = WHITE + (BLACK - WHITE) * black_fraction
        board = in_pattern * pattern + (1 - in_pattern) * WHITE
        out = on_board * board + (1 - on_board) * under
        return np.where(front, out, under).astype(np.float32)


# --- poses --------------------------------------------------------------------------------------------------------
def _ray_through(camera: CameraModel, pixel: np.ndarray) -> np.ndarray:
    return unit_rays(camera, pixel[None])[0][0]


def view_is_usable(renderer: CheckerboardRenderer, R_camera_board, t_camera_board, margin_px: float = 8.0) -> bool:
    """All of the pattern (one square beyond the inner corners) projects inside the image, in front."""
    w, h = renderer.camera.image_size
    outline = renderer.outline_board(margin_squares=1.0, per_edge=12) @ np.asarray(R_camera_board).T + t_camera_board
    if np.any(outline[:, 2] <= 0):
        return False
    uv = np.vstack([renderer.camera.project(outline), renderer.corners_px(R_camera_board, t_camera_board)])
    if not np.all(np.isfinite(uv)):
        return False
    return bool(np.all(uv[:, 0] > margin_px) and np.all(uv[:, 0] < w - 1 - margin_px)
                and np.all(uv[:, 1] > margin_px) and np.all(uv[:, 1] < h - 1 - margin_px))


ZONE_CENTRES = [(fx, fy) for fy in (1 / 6, 0.5, 5 / 6) for fx in (1 / 6, 0.5, 5 / 6)]


def random_board_pose(renderer: CheckerboardRenderer, rng: np.random.Generator, zone: tuple[float, float],
                      size_fraction: float = 0.4, tilt_deg: float = 35.0, roll_deg: float = 0.0,
                      tries: int = 60) -> tuple[np.ndarray, np.ndarray] | None:
    """A pose whose board is centred near `zone` (fractions of width, height), about `size_fraction` of the image
    width across, tilted up to `tilt_deg` about both board axes and turned `roll_deg` in the image plane; shrinks
    the board until the whole pattern is in view. None when no such pose is found."""
    camera = renderer.camera
    w, h = camera.image_size
    cols, rows = renderer.board_size
    s = renderer.square_m
    centre_board = np.array([(cols - 1) * s / 2, (rows - 1) * s / 2, 0.0])
    board_width_m = (cols + 1) * s
    fx = camera.fx
    size = size_fraction
    for attempt in range(tries):
        jitter = rng.uniform(-0.06, 0.06, 2)
        target = np.array([(zone[0] + jitter[0]) * (w - 1), (zone[1] + jitter[1]) * (h - 1)])
        ray = _ray_through(camera, target)
        ray = ray / np.linalg.norm(ray)
        distance = fx * board_width_m / (size * w)
        a, b = rng.uniform(-tilt_deg, tilt_deg, 2)
        c = roll_deg + rng.uniform(-12, 12)
        # Face the camera along the ray first, then tilt about the board axes and roll in its plane.
        R_face = _rotation_aligning_z(ray)
        R = R_face @ Rotation.from_euler("xyz", [a, b, c], degrees=True).as_matrix()
        t = ray * distance - R @ centre_board
        if view_is_usable(renderer, R, t):
            return R, t
        if attempt % 6 == 5:
            size *= 0.85
    return None


def _rotation_aligning_z(direction: np.ndarray) -> np.ndarray:
    """A rotation taking +z to `direction` with the smallest turn (the board keeps its image-aligned axes)."""
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, direction)
    sin = np.linalg.norm(axis)
    cos = float(np.dot(z, direction))
    if sin < 1e-12:
        return np.eye(3)
    return Rotation.from_rotvec(axis / sin * np.arctan2(sin, cos)).as_matrix()


def diverse_poses(renderer: CheckerboardRenderer, n: int, rng: np.random.Generator, max_tilt_deg: float = 40.0,
                  size_range: tuple[float, float] = (0.3, 0.6)) -> list[tuple[np.ndarray, np.ndarray]]:
    """`n` poses cycling through the 9 zones, with sizes in `size_range`, every third view rotated 90 degrees and
    tilts up to `max_tilt_deg` (oblique views)."""
    poses = []
    k = 0
    while len(poses) < n and k < 10 * n:
        zone = ZONE_CENTRES[k % 9]
        roll = 90.0 if (k // 9 + k) % 3 == 2 else 0.0
        size = rng.uniform(*size_range)
        pose = random_board_pose(renderer, rng, zone, size_fraction=size, tilt_deg=max_tilt_deg, roll_deg=roll)
        if pose is not None:
            poses.append(pose)
        k += 1
    return poses


@dataclass
class SyntheticViews:
    """Rendered still views with their truth."""

    camera: CameraModel
    board_size: tuple[int, int]
    square_m: float
    images: list[np.ndarray]
    R_camera_board: list[np.ndarray]
    t_camera_board: list[np.ndarray]
    corners_px: list[np.ndarray]   # (M, 2) true inner-corner pixels, OpenCV order


def render_views(camera: CameraModel, board_size: tuple[int, int], square_m: float, n: int, seed: int = 0,
                 noise_sigma: float = 1.0, blur_sigma: float = 0.6, max_tilt_deg: float = 40.0,
                 size_range: tuple[float, float] = (0.3, 0.6)) -> SyntheticViews:
    """`n` still views in diverse poses (9 zones, rotated, oblique), rendered with noise and blur."""
    rng = np.random.default_rng(seed)
    renderer = CheckerboardRenderer(camera, board_size, square_m)
    poses = diverse_poses(renderer, n, rng, max_tilt_deg=max_tilt_deg, size_range=size_range)
    images, corners = [], []
    for R, t in poses:
        images.append(renderer.render(R, t, rng, noise_sigma=noise_sigma, blur_sigma=blur_sigma,
                                      gain=rng.uniform(0.85, 1.1)))
        corners.append(renderer.corners_px(R, t))
    return SyntheticViews(camera, renderer.board_size, square_m, images, [p[0] for p in poses],
                          [p[1] for p in poses], corners)


# --- video --------------------------------------------------------------------------------------------------------
@dataclass
class CalibrationVideoTruth:
    """Truth of a rendered calibration clip: per frame PTS, pose and true corners (NaN when not in front)."""

    path: Path
    camera: CameraModel
    board_size: tuple[int, int]
    square_m: float
    frame_times_s: np.ndarray    # (N,)
    R_camera_board: np.ndarray      # (N, 3, 3)
    t_camera_board: np.ndarray      # (N, 3)
    corners_px: np.ndarray       # (N, M, 2)
    fully_visible: np.ndarray    # (N,) bool: the whole pattern is inside the image


def render_calibration_video(path: str | Path, camera: CameraModel, board_size: tuple[int, int], square_m: float,
                             duration_s: float = 20.0, fps: float = 15.0, seed: int = 0,
                             noise_sigma: float = 1.0, blur_sigma: float = 0.7,
                             crf: int = 23, progress=None) -> CalibrationVideoTruth:
    """Write an H.264 clip of a board moving through the 9 zones, with rotated and oblique views; return truth.

    The board pauses near each keyframe pose (ease in/out) and moves between them, like a hand-held board.
    """
    from core.video.writer import write_video

    path = Path(path)
    rng = np.random.default_rng(seed)
    renderer = CheckerboardRenderer(camera, board_size, square_m)
    n_frames = max(2, int(round(duration_s * fps)))
    n_keys = max(2, int(round(duration_s / 1.2)))
    keys = diverse_poses(renderer, n_keys, rng)
    key_times = np.linspace(0, (n_frames - 1) / fps, len(keys))
    rotations = Rotation.from_matrix(np.stack([R for R, _ in keys]))
    slerp = Slerp(key_times, rotations)
    translations = np.stack([t for _, t in keys])
    times = np.arange(n_frames) / fps
    seg = np.clip(np.searchsorted(key_times, times, side="right") - 1, 0, len(keys) - 2)
    local = (times - key_times[seg]) / (key_times[seg + 1] - key_times[seg])
    eased = local * local * (3 - 2 * local)  # smoothstep: slow near keyframes
    eased_times = key_times[seg] + eased * (key_times[seg + 1] - key_times[seg])
    R_all = slerp(eased_times).as_matrix()
    t_all = translations[seg] * (1 - eased)[:, None] + translations[seg + 1] * eased[:, None]
    corners = np.stack([renderer.corners_px(R, t) for R, t in zip(R_all, t_all)])
    visible = np.array([view_is_usable(renderer, R, t, margin_px=2.0) for R, t in zip(R_all, t_all)])
    gains = rng.uniform(0.9, 1.05, n_frames)

    def frames():
        for R, t, gain in zip(R_all, t_all, gains):
            check_cancel(progress)   # a cancel stops the clip between frames
            yield renderer.render(R, t, rng, noise_sigma=noise_sigma, blur_sigma=blur_sigma, gain=gain)

    write_video(path, prefetched(frames()), times_s=times, fps=fps, crf=crf)
    return CalibrationVideoTruth(path, camera, renderer.board_size, float(square_m), times, R_all, t_all, corners,
                                 visible)
