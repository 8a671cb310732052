"""Corner-noise board views with known truth (imported by the calibration tests; no conftest import).

The corners are the true projections (the truth camera's `project`, i.e. cv2.projectPoints) of a 9x6 board in
diverse poses (the renderer's pose generator, cycling the 9 zones) plus Gaussian noise of a known sigma (px): fast,
and the truth is exact and independent of the solver."""
from __future__ import annotations

import numpy as np

from calibration_truth import BOARD, SQUARE_M
from core.calibration.board import board_object_points
from core.calibration.detect import Detection
from core.camera.model import CameraModel
from core.synthetic.checkerboard import CheckerboardRenderer, diverse_poses


def pose_renderer(truth: CameraModel) -> CheckerboardRenderer:
    """A renderer for poses and true corners only (no ray map is built)."""
    renderer = CheckerboardRenderer.__new__(CheckerboardRenderer)
    renderer.camera, renderer.board_size, renderer.square_m = truth, BOARD, SQUARE_M
    renderer.object_points = board_object_points(BOARD, SQUARE_M)
    return renderer


def corner_detections(truth: CameraModel, n_views: int, pose_seed: int, noise_px: float,
                      noise_seed: int) -> list[Detection]:
    """`n_views` detections of the board seen by `truth`: poses from `pose_seed`, white corner noise of
    `noise_px` (px, per coordinate) from `noise_seed`."""
    renderer = pose_renderer(truth)
    poses = diverse_poses(renderer, n_views, np.random.default_rng(pose_seed), size_range=(0.3, 0.55))
    rng = np.random.default_rng(noise_seed)
    return [Detection(label=f"v{k:02d}", source="synthetic", frame_index=None, t_video_s=None,
                      image_size=truth.image_size, reason="", edge_width_px=2.0,
                      corners=renderer.corners_px(R, t) + rng.normal(0.0, noise_px, (len(renderer.object_points), 2)))
            for k, (R, t) in enumerate(poses)]
