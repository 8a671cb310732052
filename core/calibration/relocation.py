"""Which views' corners are located again once the first solve knows the lens, and what that did.

rectified.py locates a corner in its ray's tangent plane; this module applies it to a calibration's detections:
`relocate_corners` (still images always, video views where `video_check` says the bias matters, against
`expected_sigma`, the 1-sigma the final solve can expect), `relocation_summary` (views, median move, the
detector's mean outward bias removed: the report's `corners` line and the JSON's `corner_relocation`). Units: px.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from core.calibration import diagnostics as diag
from core.calibration.detect import Detection
from core.calibration.rectified import CornerPatches, tangent_plane_corners, tangent_plane_corners_of_views
from core.calibration.solve import Solution
from core.calibration.uncertainty import projection_sigma
from core.camera.model import CameraModel


def relocate_corners(detections: list[Detection], views: list[int], search: Solution, image_size,
                     n_final: int) -> tuple[list[Detection] | None, dict]:
    """`detections` with the corners of `views` that kept their pixels located again in the tangent planes of the
    search solve's lens (rectified.py: a lens's curvature biases the detector outwards, the same way in every
    view), as new Detections marked `relocated` (None when nothing is relocated), and the video check
    (`video_check`, against the 1-sigma a final solve of `n_final` views can expect; {} for still images).
    Still images are always relocated (cheap, and the corners' error halves). Video frames are relocated only
    where the detector's bias matters: their corners carry the compressed frames' noise, which the relocation
    does not lower (with 188 views a clip, the pinhole bench clips' true error 0.044 -> 0.039 px RMS over 10
    clips, its stated 1-sigma as honest either way: `bench/calibrate_video.py --honesty-seeds 10 [--relocation
    always]`; with ~565, VIDEO_BIAS_FLOOR_PX), at 7 ms a view of 54 corners (on every core:
    `rectified.tangent_plane_corners_of_views`)."""
    camera = CameraModel(search.model, image_size, search.K, search.dist)
    kept = [k for k in views if detections[k].patches is not None]
    frames = [k for k in kept if detections[k].frame_index is not None]
    check = (video_check([detections[k] for k in frames], camera, expected_sigma(search, detections, image_size,
                                                                                  n_final)) if frames else {})
    if check and not check["relocated"]:
        kept = [k for k in kept if detections[k].frame_index is None]
    if not kept:
        return None, check
    out = list(detections)
    detected = [_detected(detections[k]) for k in kept]
    located = tangent_plane_corners_of_views([detections[k].patches for k in kept], detected, camera)
    for k, before, after in zip(kept, detected, located):
        out[k] = replace(detections[k], corners=after, relocated=True, detected=before)
    return out, check


def expected_sigma(search: Solution, detections: list[Detection], image_size, n_final: int) -> float | None:
    """The projection 1-sigma (px, RMS over the search views' data area, rotation absorbed) the final solve of
    `n_final` views can expect: the search solve's covariance figure scaled by sqrt(search views / final
    views). None when the search solve has no covariance."""
    if search.cov is None or not search.cov_names:
        return None
    corners = np.vstack([detections[v].corners for v in search.views])
    pixels = diag.data_pixels(diag.heat_map(corners, image_size), image_size, per_cell=1)
    camera = CameraModel(search.model, image_size, search.K, search.dist)
    sigma = projection_sigma(camera, search.cov_names, search.cov, pixels)
    return float(np.sqrt(np.nanmean(sigma ** 2)) * np.sqrt(len(search.views) / max(n_final, 1)))


def _detected(det: Detection) -> np.ndarray:
    """The detector's corners (a re-solve starts from them again, not from a relocation)."""
    return det.detected if det.relocated else det.corners


# The detector's mean outward bias is estimated on BIAS_SAMPLE_CORNERS corners spread over each of
# BIAS_SAMPLE_VIEWS video views spread through the video (each corner in its own window: a sample cut to one
# window size scattered 2-3x more between runs), and matters when it exceeds BIAS_MATTERS_FRACTION of the
# calibration's expected projection 1-sigma: a shared error of a quarter of it adds 3 % to the error in quadrature.
BIAS_SAMPLE_VIEWS = 16
BIAS_SAMPLE_CORNERS = 8
BIAS_MATTERS_FRACTION = 0.25
# ... and when it exceeds VIDEO_BIAS_FLOOR_PX: below it, relocating compressed video frames has not lowered the
# error however many views there were. Measured on 14 sets of ~565 views (three 20 s pinhole bench clips each,
# `bench/calibrate_video.py --long-sets 14`; the detector's bias 0.003-0.012 px, over the quarter-sigma limit,
# 0.006-0.009 px, in 6 sets): true RMS error over the sets 0.0287 px as detected, 0.0319 px all relocated (9 sets
# worse, 5 better), at 2.5-4.0 s against 0.4-0.9 s a solve. The fisheye clips' 0.032-0.039 px lies well above it
# (their error 0.087 -> 0.019 px relocated).
VIDEO_BIAS_FLOOR_PX = 0.02


def video_check(views: list[Detection], camera: CameraModel, sigma_px: float | None) -> dict:
    """Whether the video views are relocated: the detector's mean outward bias through `camera` estimated on a
    sample of their corners (`video_bias_px`: their relocation against the detector's corners), the limit it is
    held to (`limit_px`: BIAS_MATTERS_FRACTION x `sigma_px`, the projection 1-sigma the solve expects; None when
    that is unknown) and `floor_px` (VIDEO_BIAS_FLOOR_PX), and the verdict (`relocated`: the bias exceeds both).
    On the bench's clips at 10 views a second (`bench/calibrate_video.py --honesty-seeds 12 --sample-fps 10
    [--lens fisheye] [--relocation never]` prints it): the pinhole board videos 0.003-0.009 px against
    0.014-0.021 px, not relocated; the fisheye board videos 0.033-0.036 px
    against 0.004-0.005 px, relocated (over 4 clips true error 0.087 -> 0.019 px RMS, true / stated 4.1 -> 0.96)."""
    by_window: dict[int, list] = {}  # the sample's corners by half-window, each crop cut to its own window: one
    #                                  call per window size for the whole sample
    for k in np.unique(np.linspace(0, len(views) - 1, BIAS_SAMPLE_VIEWS).astype(int)):
        det = views[k]
        for c in np.unique(np.linspace(0, len(det.patches.images) - 1, BIAS_SAMPLE_CORNERS).astype(int)):
            h = int(det.patches.half_windows[c])
            by_window.setdefault(h, []).append((det.patches.subset([c]).trimmed(h), _detected(det)[c]))
    shifts = []
    for group in by_window.values():
        detected = np.array([corner for _, corner in group])
        moved = tangent_plane_corners(CornerPatches.joined([patch for patch, _ in group]), detected, camera)
        radial = detected - camera.K[:2, 2]
        direction = radial / np.maximum(np.linalg.norm(radial, axis=1, keepdims=True), 1e-9)
        shifts.append(np.sum((detected - moved) * direction, axis=1))
    bias = float(np.mean(np.concatenate(shifts))) if shifts else 0.0
    limit = None if sigma_px is None else BIAS_MATTERS_FRACTION * sigma_px
    return {"video_bias_px": round(bias, 4), "limit_px": None if limit is None else round(limit, 4),
            "floor_px": VIDEO_BIAS_FLOOR_PX,
            "relocated": bias > VIDEO_BIAS_FLOOR_PX and (limit is None or bias > limit)}


def why_as_detected(check: dict, short: bool = False) -> str:
    """Why `video_check` left the video views' corners as detected, for the report and (`short`) the app's
    summary: the bias "is under ..." the floor or a quarter of the expected 1-sigma."""
    bias, floor, limit = check["video_bias_px"], check.get("floor_px"), check.get("limit_px")
    if short:
        under = (f"the {floor:.3f} px floor" if floor is not None and bias <= floor
                 else "a quarter of the expected 1-sigma")
        return f"the detector's bias, {bias:+.3f} px, is under {under}"
    if floor is not None and bias <= floor:
        return (f"the detector's outward bias through the lens, {bias:+.3f} px on a sample, is under {floor:.3f} px, "
                "below which locating compressed video frames again has not lowered the error")
    return (f"the detector's outward bias through the lens, {bias:+.3f} px on a sample, is under a quarter of the "
            f"expected 1-sigma ({limit:.3f} px)")


def relocation_summary(detections: list[Detection], camera: CameraModel, check: dict | None = None) -> dict:
    """What the relocation did to the solved views' corners (rectified.py): how many views (`views`), the median
    move (px) and its mean component away from the principal point (`detector_outward_px`: the detector's
    outward bias through the lens; not known for corners read back from a calibration file, which keeps only the
    relocated ones), and for a video the check that decided (`video_check`); empty for views that were neither
    relocated nor checked."""
    relocated = [d for d in detections if d.relocated]
    out: dict = {"views": len(relocated)} if relocated or check else {}
    if check:
        out["video_check"] = dict(check)
    moved = [(d.corners - d.detected, d.detected) for d in relocated if d.detected is not None]
    if not moved:
        return out
    shift = np.vstack([m for m, _ in moved])
    radial = np.vstack([p for _, p in moved]) - camera.K[:2, 2]
    radius = np.linalg.norm(radial, axis=1)
    outward = np.sum(shift * radial, axis=1)[radius > 1.0] / radius[radius > 1.0]
    out.update(median_move_px=round(float(np.median(np.linalg.norm(shift, axis=1))), 4),
               detector_outward_px=round(float(-np.mean(outward)), 4))
    return out
