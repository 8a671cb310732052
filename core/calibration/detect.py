"""Checkerboard corner detection: find on a downscaled copy, refine at full resolution, reject bad views.

Pipeline for one gray image (`detect_board`):
1. `findChessboardCorners` on a copy downscaled so that its longer side is at most `find_max_side` px, with
   `CALIB_CB_FAST_CHECK` (empty frames are rejected in milliseconds), a global threshold and, where that finds
   no board, adaptive thresholding. Downscaling bounds
   the detector's time per frame (its quad search is what runs for minutes on large dark frames; measured worst
   case here: 0.8 s for a 1920x1080 frame of random blocks), and `frame_timeout_s` skips a frame that still
   hangs. Still images
   where the small copy shows no board are searched once more at `retry_max_side` (a small board in a photo).
2. A first `cornerSubPix` on the small copy, then the corners are mapped to full resolution
   (pixel centres: `u_full = (u_small + 0.5) / scale - 0.5`).
3. Full-resolution `cornerSubPix` with a half-window that follows the local corner spacing:
   `half = clip(floor(WINDOW_FRACTION * spacing), 2, max_half_window)` per corner, where spacing is the distance to
   the nearest grid neighbour. A fixed `winSize=(11, 11)` (a 23x23 px window) reaches the next corner on small or
   strongly distorted boards and snaps to it; a window under 0.4 spacing cannot, even at 45 degrees of roll.
4. Rejections, each with a reason: no board; a corner within `border_px` of the image edge; blur (OpenCV's
   `estimateChessboardSharpness`, the mean black-to-white edge width in px, above `max_edge_width_px`: a hard
   limit; views blurred relative to the others are set aside later, by `pipeline.blur_limit_px`);
   low contrast; a refined corner that moved more than a quarter of its spacing (a mis-snap).

`findChessboardCornersSB` (`use_sb=True`) was measured on rendered 1280x960 views with known corners: 2.3 s per
frame at full resolution and 0.12 px RMS corner error from its own refinement, against about 15 ms and 0.03-0.08
px for the pipeline above; it stays an option, not the default.

`track.detect_many` runs `detect_board` (and the tracker between searched video frames) on a thread pool.
Pixel coordinates: origin at the centre of the top-left pixel (OpenCV).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from core.calibration.rectified import CornerPatches, crop_patches

WINDOW_FRACTION = 0.4
# The board is searched with one global threshold first, then (only where that finds none) with adaptive
# thresholding, which uneven light needs: measured on the 100 candidates of the bench's board video, both find the
# same 93 boards and the global threshold costs 0.26 s against 0.37 s; the corners are refined at full resolution
# afterwards either way.
_FIND_FLAGS_GLOBAL = cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK
_FIND_FLAGS_ADAPTIVE = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK
_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 40, 0.001)


@dataclass(frozen=True)
class DetectorSettings:
    """Detection parameters (pixels of the full-resolution image unless stated)."""

    find_max_side: int = 640           # longer side of the copy the board is searched in
    retry_max_side: int | None = 1600  # stills only: search again at this size when the small copy fails
    max_half_window: int = 18          # cap of the cornerSubPix half-window
    fixed_half_window: int | None = None  # force a fixed half-window (e.g. 11, OpenCV's classic) instead
    border_px: float = 3.0             # corners closer than this to the edge reject the view
    max_edge_width_px: float = 12.0    # hopelessly blurred (estimateChessboardSharpness mean edge width); the
    #                                    relative test against the other views is `pipeline.blur_limit_px`
    min_contrast: float = 20.0         # gray levels between the board's dark and light squares (of the image
    #                                    searched: full-range gray for images, a video's luma as decoded, in most
    #                                    clips 16-235, for video frames)
    use_sb: bool = False               # findChessboardCornersSB instead of the classic detector
    frame_timeout_s: float = 10.0      # a frame still being searched after this is reported and skipped


@dataclass
class Detection:
    """The outcome for one frame. `corners` (M, 2) float64 full-resolution pixels in OpenCV's order, or None."""

    label: str                      # "left01.jpg" or "clip.mp4#123"
    source: str                     # file path
    frame_index: int | None         # video frame (presentation order); None for images
    t_video_s: float | None
    image_size: tuple[int, int]     # (width, height)
    corners: np.ndarray | None = None
    reason: str = ""                # why no usable corners ("" when found)
    edge_width_px: float = float("nan")
    half_windows: np.ndarray | None = None  # (M,) cornerSubPix half-window used per corner
    seconds: float = 0.0            # detection time
    extra: dict = field(default_factory=dict)
    located: np.ndarray | None = None  # the refined corners even when the view is rejected (blur, border,
    #                                    contrast): where the board is, for tracking into the next frame
    tracked: bool = False           # found by tracking from the previous frame (track.py), not by a search
    patches: CornerPatches | None = None  # the frame's pixels about each corner of a view (relocation.py
    #                                      locates the corners again once a first calibration knows the lens)
    relocated: bool = False         # `corners` are rectified.py's (tangent planes), not the detector's
    detected: np.ndarray | None = None  # the detector's corners, where `corners` are relocated

    @property
    def found(self) -> bool:
        return self.corners is not None


def corner_spacing(corners: np.ndarray, board_size: tuple[int, int]) -> np.ndarray:
    """Distance (px) from each corner to its nearest grid neighbour, (M,)."""
    cols, rows = board_size
    grid = corners.reshape(rows, cols, 2)
    spacing = np.full((rows, cols), np.inf)
    dx = np.linalg.norm(np.diff(grid, axis=1), axis=2)
    dy = np.linalg.norm(np.diff(grid, axis=0), axis=2)
    spacing[:, :-1] = np.minimum(spacing[:, :-1], dx)
    spacing[:, 1:] = np.minimum(spacing[:, 1:], dx)
    spacing[:-1, :] = np.minimum(spacing[:-1, :], dy)
    spacing[1:, :] = np.minimum(spacing[1:, :], dy)
    return spacing.ravel()


def refine_corners(gray: np.ndarray, corners: np.ndarray, half_windows: np.ndarray,
                   criteria: tuple = _SUBPIX_CRITERIA) -> np.ndarray:
    """`cornerSubPix` with a per-corner half-window (corners grouped by window size). Returns (M, 2) float64."""
    out = np.asarray(corners, dtype=np.float32).reshape(-1, 1, 2).copy()
    for half in np.unique(half_windows):
        sel = np.flatnonzero(half_windows == half)
        out[sel] = cv2.cornerSubPix(gray, out[sel].copy(), (int(half), int(half)), (-1, -1), criteria)
    return out.reshape(-1, 2).astype(np.float64)


def detect_board(gray: np.ndarray, board_size: tuple[int, int], settings: DetectorSettings = DetectorSettings(),
                 label: str = "", source: str = "", frame_index: int | None = None,
                 t_video_s: float | None = None) -> Detection:
    """Find and refine the inner corners of a `board_size = (cols, rows)` board in one gray uint8 image."""
    start = time.perf_counter()
    h, w = gray.shape[:2]
    det = Detection(label=label, source=source, frame_index=frame_index, t_video_s=t_video_s, image_size=(w, h))
    try:
        det.reason = _detect_into(det, gray, tuple(board_size), settings)
    finally:
        det.seconds = time.perf_counter() - start
    if det.reason:
        det.corners = None
    return det


def _detect_into(det: Detection, gray: np.ndarray, board_size: tuple[int, int], s: DetectorSettings) -> str:
    h, w = gray.shape[:2]
    scale = min(1.0, s.find_max_side / max(h, w))
    small = gray if scale == 1.0 else cv2.resize(gray, (round(w * scale), round(h * scale)),
                                                 interpolation=cv2.INTER_AREA)
    ok, found = _find(small, board_size, s)
    if not ok and det.frame_index is None and s.retry_max_side and scale < 1.0:
        # A still photo is worth a second, larger search (a small board in a large image); video frames are not.
        scale = min(1.0, s.retry_max_side / max(h, w))
        small = gray if scale == 1.0 else cv2.resize(gray, (round(w * scale), round(h * scale)),
                                                     interpolation=cv2.INTER_AREA)
        ok, found = _find(small, board_size, s)
    if not ok or found is None:
        return "no board found"
    found = found.reshape(-1, 2).astype(np.float64)
    if scale < 1.0:
        small_spacing = corner_spacing(found, board_size)
        half_small = np.clip(np.floor(WINDOW_FRACTION * small_spacing), 2, s.max_half_window).astype(int)
        found = refine_corners(small, found, half_small)
        found = (found + 0.5) / scale - 0.5
    spacing = corner_spacing(found, board_size)
    half = half_windows(found, board_size, s)
    det.half_windows = half
    refined = refine_corners(gray, found, half)
    moved = np.linalg.norm(refined - found, axis=1)
    det.extra["max_refine_shift_px"] = float(moved.max())
    if s.fixed_half_window is None and np.any(moved > 0.25 * spacing + 1.0 / scale):
        worst = int(np.argmax(moved - 0.25 * spacing))
        return f"corner {worst} jumped {moved[worst]:.1f} px in refinement (mis-snap)"
    det.located = refined
    return check_view(det, gray, refined, board_size, s)


def half_windows(corners: np.ndarray, board_size: tuple[int, int], s: DetectorSettings) -> np.ndarray:
    """The cornerSubPix half-window per corner (px): WINDOW_FRACTION of the local spacing, clipped to
    [2, max_half_window], or the fixed one the settings force."""
    if s.fixed_half_window is not None:
        return np.full(len(corners), int(s.fixed_half_window))
    spacing = corner_spacing(corners, board_size)
    return np.clip(np.floor(WINDOW_FRACTION * spacing), 2, s.max_half_window).astype(int)


def check_view(det: Detection, gray: np.ndarray, refined: np.ndarray, board_size: tuple[int, int],
               s: DetectorSettings) -> str:
    """The rejections every found or tracked board goes through (border, contrast, blur); "" keeps it and sets
    `det.corners` and `det.patches` (the frame's pixels about them, for relocation.py; 0.05 ms), and
    `det.edge_width_px` is measured on the way."""
    h, w = gray.shape[:2]
    margin = s.border_px
    if (np.any(refined < margin) or np.any(refined[:, 0] > w - 1 - margin)
            or np.any(refined[:, 1] > h - 1 - margin)):
        return "corners touch the image border"
    sharp, _ = cv2.estimateChessboardSharpness(gray, board_size, refined.astype(np.float32).reshape(-1, 1, 2))
    edge_width, dark, light = float(sharp[0]), float(sharp[1]), float(sharp[2])
    det.edge_width_px = edge_width
    if light - dark < s.min_contrast:
        return f"low contrast ({light - dark:.0f} gray levels)"
    if edge_width > s.max_edge_width_px:
        return f"blurred (edges {edge_width:.1f} px wide, limit {s.max_edge_width_px:.1f})"
    det.corners = refined
    det.patches = crop_patches(gray, refined, det.half_windows)
    return ""


def _find(small: np.ndarray, board_size: tuple[int, int], s: DetectorSettings):
    if s.use_sb:
        return cv2.findChessboardCornersSB(small, board_size, flags=cv2.CALIB_CB_NORMALIZE_IMAGE)
    ok, found = cv2.findChessboardCorners(small, board_size, flags=_FIND_FLAGS_GLOBAL)
    if ok:
        return ok, found
    return cv2.findChessboardCorners(small, board_size, flags=_FIND_FLAGS_ADAPTIVE)


FrameItem = tuple[dict, "np.ndarray | None"]  # (frame description for Detection, gray image or None if unreadable)
