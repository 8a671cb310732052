"""Which exported frames to click control points in, and where each GCP should appear in them.

An export's `frames.csv` holds every frame's camera pose from the trajectory and the rig (`core.measure.frames`),
so the GCPs can be projected into each frame before any mark exists: a frame is worth clicking when GCPs
project inside it, in front of the camera and near enough to be seen (`max_range_m`). Pixels are distorted
image coordinates (origin at the centre of the top-left pixel); coordinates metres in the export's CRS.
"""
from __future__ import annotations

import numpy as np

from core.camera import CameraModel
from core.measure.frames import FramePose, FrameTable
from core.pose.gcps import GcpSet

MAX_RANGE_M = 50.0   # farther GCPs are a few pixels wide in a car camera: not worth a click
EDGE_MARGIN_PX = 8.0  # a GCP predicted this close to the edge may well be outside the frame


def predicted_pixels(frame: FramePose, camera: CameraModel, gcps: GcpSet,
                     max_range_m: float = MAX_RANGE_M) -> dict[str, np.ndarray]:
    """Where each GCP should appear in `frame` by its exported pose: {id: (u, v)} for those in front of the
    camera, nearer than `max_range_m` and inside the image (less `EDGE_MARGIN_PX`)."""
    ids = list(gcps.points)
    if not ids:
        return {}
    X = gcps.array(ids)
    X_camera = (X - frame.C_world) @ frame.R_world_camera
    uv = camera.project_world(X, frame.R_world_camera.T, frame.C_world)
    distance = np.linalg.norm(X - frame.C_world, axis=1)
    w, h = camera.image_size
    inside = ((X_camera[:, 2] > 0) & (distance < max_range_m) & np.all(np.isfinite(uv), axis=1)
              & (uv[:, 0] >= EDGE_MARGIN_PX) & (uv[:, 0] <= w - 1 - EDGE_MARGIN_PX)
              & (uv[:, 1] >= EDGE_MARGIN_PX) & (uv[:, 1] <= h - 1 - EDGE_MARGIN_PX))
    return {i: uv[k] for k, i in enumerate(ids) if inside[k]}


def every_nth(table: FrameTable, step: int) -> list[str]:
    """Every `step`-th exported frame, in the file's order (the first one included)."""
    if step < 1:
        raise ValueError("step must be at least 1")
    return [frame.image for frame in table.frames[::step]]


def frames_seeing_gcps(table: FrameTable, camera: CameraModel, gcps: GcpSet, min_points: int = 4,
                       max_range_m: float = MAX_RANGE_M, step: int = 1) -> list[str]:
    """Frames (every `step`-th of those that qualify) where at least `min_points` GCPs are predicted in view:
    enough for a pose of their own (PnP needs 4)."""
    chosen = [frame.image for frame in table.frames
              if len(predicted_pixels(frame, camera, gcps, max_range_m)) >= min_points]
    return chosen[::max(1, step)]


def frames_seeing(table: FrameTable, camera: CameraModel, gcps: GcpSet, gcp_id: str,
                  max_range_m: float = MAX_RANGE_M) -> list[tuple[str, np.ndarray]]:
    """(image, predicted (u, v)) of every frame that should see GCP `gcp_id`, in the file's order."""
    one = GcpSet(points={gcp_id: gcps.points[gcp_id]}, crs=gcps.crs, source=gcps.source)
    found = []
    for frame in table.frames:
        uv = predicted_pixels(frame, camera, one, max_range_m).get(gcp_id)
        if uv is not None:
            found.append((frame.image, uv))
    return found
