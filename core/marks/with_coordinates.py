"""Propagation of a point with known coordinates (GCP, check point) through the exported frames.

From the seed mark outwards in time, in each frame:
1. predict: the point's projection through the frame's pose (frames.csv) and the calibration, corrected by the
   offset (found minus projected) of the nearest frame already found. That offset is the prediction's own
   error (pose, rig, clock); it is measured on every accepted mark and reported, not assumed. The search radius
   is four times the measured frame-to-frame spread of the offset (plus 2 px), within `[4, initial]` px;
2. search: the template of the last accepted frame (the seed at first) warped into this frame through the plane
   of the target (ground: normal up; board: facing the reference camera; the better of the two), NCC;
3. refine: an X-corner fit (`core.marks.corner`) when the seed is an X-corner, else the NCC peak;
4. judge: accepted, needs_review or rejected with a reason (see `judge`).
Frames where the point projects outside the image (with a margin), behind the camera, farther than `max_range_m`
or smaller than a corner window are not visible and get no mark.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from core.marks.corner import refine_corner
from core.marks.records import ACCEPTED, NEEDS_REVIEW, REJECTED, ProposedMark
from core.marks.template import View, ecc_refine, search, warp_template

NCC_SIGMA_PX = 0.3   # the 1-sigma given to a mark placed by template alignment (no corner to fit)


@dataclass
class PropagationOptions:
    template_half_px: int = 10
    initial_radius_px: int = 16       # search radius before the prediction's error has been measured
    accept_score: float = 0.75
    reject_score: float = 0.5
    ambiguity_margin: float = 0.08    # a second peak within this NCC of the best is a rival
    max_range_m: float = 60.0
    edge_margin_px: float = 6.0       # tracking: a track this close to the image edge (beyond its patch) ends
    corner_radii_px: tuple[int, ...] = (4, 3, 2)
    max_corner_shift_px: float = 2.5  # the corner must lie this close to the NCC peak
    fb_max_px: float = 0.7            # tracking: forward-backward disagreement that ends a track
    lk_window_px: int = 11            # tracking: Lucas-Kanade window (px)


# A point seen at less than 0.4 times its size in the seed frame is not marked: a small target's corner fit draws
# in its background and the pole (biases of 0.5-1 px on the rendered drive below 10 px). With the seed's corner
# window of 4 px, that is a window below 1.6 px.
MIN_CORNER_RADIUS_PX = 1.6
MIN_TEMPLATE_SCALE = 0.4


@dataclass
class Reference:
    """The frame a template comes from, the mark there and the corner window that suits the target's size there
    (px, None: not an X-corner)."""

    view: View
    uv: np.ndarray
    corner_radius: float | None
    normal: np.ndarray | None = None   # the target plane's normal once a match has chosen it (world)


@dataclass
class PointReport:
    """What propagation measured for one point: its prediction error (px) and why tracks ended."""

    point_id: str
    prediction_offsets_px: list[float] = field(default_factory=list)
    ended: list[str] = field(default_factory=list)


def seed_reference(view: View, uv, options: PropagationOptions) -> tuple[Reference, float, str]:
    """The seed as a reference: refined to the X-corner when there is one. Returns (reference, sigma, note)."""
    uv = np.asarray(uv, dtype=np.float64)
    for radius in options.corner_radii_px:
        fit = refine_corner(view.image, uv, radius)
        if fit.ok and np.linalg.norm(fit.uv - uv) <= options.max_corner_shift_px:
            return Reference(view, fit.uv, float(radius)), fit.sigma_px, f"seed, X-corner {np.linalg.norm(fit.uv - uv):.2f} px from the click"
    return Reference(view, uv, None), NCC_SIGMA_PX, "seed (no X-corner: the NCC peak places the marks)"


def candidate_normals(X: np.ndarray, ref: Reference) -> list[np.ndarray]:
    """Up (a target on the ground) and horizontal towards the reference camera (a board or a wall)."""
    towards = ref.view.C_world - X
    towards[2] = 0.0
    normals = [np.array([0.0, 0.0, 1.0])]
    if np.linalg.norm(towards) > 1e-6:
        normals.append(towards / np.linalg.norm(towards))
    return normals


def find_in_view(X, ref: Reference, dst: View, centre, radius: int, options: PropagationOptions):
    """(best Match or None, its magnification, its template, the plane normal used) of the reference template
    around `centre`: through the reference's plane once chosen, else the better of the candidate planes."""
    best, best_mag, best_template, best_normal = None, math.nan, None, None
    half = options.template_half_px
    for normal in ([ref.normal] if ref.normal is not None else candidate_normals(X, ref)):
        template, magnification = warp_template(ref.view, ref.uv, dst, centre, X, normal, half)
        if template is None:
            continue
        match = search(dst.image, template, centre, radius, exclusion_px=max(3.0, half / 2.0))
        if match is not None and (best is None or match.score > best.score):
            best, best_mag, best_template, best_normal = match, magnification, template, normal
    return best, best_mag, best_template, best_normal


def too_small(ref: Reference, magnification: float) -> bool:
    """True if the point, seen `magnification` times as large as in its reference frame, is too small to mark."""
    if ref.corner_radius is None:
        return magnification < MIN_TEMPLATE_SCALE
    return ref.corner_radius * magnification < MIN_CORNER_RADIUS_PX


def refine(dst: View, match_uv, ref: Reference, magnification: float, options: PropagationOptions,
           template: np.ndarray | None = None):
    """(uv, sigma_px, problem text or "") at a match: the X-corner when the point is one, else (or when no corner
    fits, e.g. a target seen at a grazing angle) the template aligned by ECC."""
    if ref.corner_radius is None:
        return _aligned(dst, match_uv, template, "")
    radius = int(np.clip(round(ref.corner_radius * magnification), 2, 6))
    tried = []
    for r in dict.fromkeys((radius, max(2, radius - 1), 2)):
        fit = refine_corner(dst.image, match_uv, r)
        if fit.ok and np.linalg.norm(fit.uv - match_uv) <= options.max_corner_shift_px:
            return fit.uv, fit.sigma_px, ""
        tried.append(fit.reason or f"corner {np.linalg.norm(fit.uv - match_uv):.1f} px from the match")
    return _aligned(dst, match_uv, template, f"no X-corner at the match ({tried[0]})")


def _aligned(dst: View, match_uv, template, problem: str):
    """The ECC-aligned template position (sigma `NCC_SIGMA_PX`), or the match with `problem` if ECC fails."""
    if template is not None:
        uv, ok = ecc_refine(dst.image, template, match_uv)
        if ok:
            return uv, NCC_SIGMA_PX, ""
    return np.asarray(match_uv, float), NCC_SIGMA_PX, problem or "the template could not be aligned (ECC)"


def judge(score: float, rival: float, refine_problem: str, deviation_px: float, deviation_limit_px: float,
          options: PropagationOptions) -> tuple[str, str]:
    """(status, reason) of a found candidate."""
    if score < options.reject_score:
        return REJECTED, f"not found (NCC {score:.2f}): occluded, blurred or not there"
    if rival >= max(score - options.ambiguity_margin, options.reject_score):
        return NEEDS_REVIEW, f"repeated pattern: a second candidate scores {rival:.2f}"
    if deviation_px > deviation_limit_px:
        return NEEDS_REVIEW, f"{deviation_px:.1f} px off the prediction (limit {deviation_limit_px:.1f} px)"
    if refine_problem:
        return NEEDS_REVIEW, refine_problem
    if score < options.accept_score:
        return NEEDS_REVIEW, f"weak match (NCC {score:.2f}): partly occluded or blurred?"
    return ACCEPTED, ""


def offset_spread_px(offsets: list[np.ndarray]) -> float:
    """Robust 1-sigma (px) of the change of the prediction offset from one accepted frame to the next."""
    if len(offsets) < 3:
        return math.nan
    steps = np.linalg.norm(np.diff(np.array(offsets), axis=0), axis=1)
    return float(1.4826 * np.median(steps))


def propagate_with_coordinates(point_id: str, X: np.ndarray, seed_index: int, seed_uv, views, names, times,
                               options: PropagationOptions, progress=None) -> list[ProposedMark]:
    """Marks of one point in the frames `views` (a callable index -> View, lazily loaded), `names` and `times`
    (UTC) in time order; `seed_index` is the seed's frame. See the module docstring."""
    X = np.asarray(X, dtype=np.float64)
    seed_view = views(seed_index)
    reference, sigma, note = seed_reference(seed_view, seed_uv, options)
    marks = [ProposedMark(names[seed_index], point_id, float(reference.uv[0]), float(reference.uv[1]), 1.0, ACCEPTED,
                          sigma, note, times[seed_index])]
    seed_pred = _project(seed_view, X)
    seed_offset = reference.uv - seed_pred if np.all(np.isfinite(seed_pred)) else np.zeros(2)
    for direction in (1, -1):
        ref = reference
        offsets = [seed_offset]
        k = seed_index + direction
        while 0 <= k < len(names):
            if progress is not None:
                progress.check()
            dst = views(k, header_only=True)
            pred = _project(dst, X)
            if _visible(dst, X, pred, options) and not _far_beyond(seed_view, dst, X, reference):
                dst = views(k)
                mark, offset, magnification, normal = _one_frame(point_id, X, ref, dst, pred, offsets, names[k],
                                                                 times[k], options)
                if mark is not None:
                    marks.append(mark)
                    if mark.accepted:
                        offsets.append(offset)
                        ref = Reference(dst, np.array([mark.u, mark.v]), None if ref.corner_radius is None
                                        else ref.corner_radius * magnification, normal)
            k += direction
    marks.sort(key=lambda m: m.frame_time_s)
    return marks


def _project(view: View, X: np.ndarray) -> np.ndarray:
    return view.camera.project_world(X[None], np.asarray(view.R_world_camera).T, view.C_world)[0]


def _far_beyond(seed: View, view: View, X, reference: Reference) -> bool:
    """True if the point is so much farther than from the seed that it must be too small (checked before any
    image work; the image size shrinks at least as fast as the range grows)."""
    ratio = float(np.linalg.norm(X - seed.C_world) / max(np.linalg.norm(X - view.C_world), 1e-9))
    return too_small(Reference(seed, reference.uv, reference.corner_radius), ratio)


def _visible(view: View, X, pred, options: PropagationOptions) -> bool:
    if not np.all(np.isfinite(pred)):
        return False
    w, h = view.camera.image_size
    margin = options.template_half_px + 2
    if not (margin <= pred[0] <= w - 1 - margin and margin <= pred[1] <= h - 1 - margin):
        return False
    return float(np.linalg.norm(X - view.C_world)) <= options.max_range_m


def _one_frame(point_id, X, ref: Reference, dst: View, pred, offsets, name, t, options):
    spread = offset_spread_px(offsets)
    if math.isfinite(spread):
        radius = int(np.clip(math.ceil(4.0 * spread + 2.0), 4, options.initial_radius_px))
        limit = max(2.0, 5.0 * spread)
    else:
        radius, limit = options.initial_radius_px, float(options.initial_radius_px)
    centre = pred + offsets[-1]
    match, magnification, template, normal = find_in_view(X, ref, dst, centre, radius, options)
    if match is None or too_small(ref, magnification):
        return None, None, None, None  # not visible: off the image or too small to mark
    uv, sigma, problem = refine(dst, match.uv, ref, magnification, options, template)
    deviation = float(np.linalg.norm(uv - centre))
    rival = match.second
    if rival >= match.score - options.ambiguity_margin and np.all(np.isfinite(match.second_uv)):
        # the prediction tells the rivals apart when the other lies well outside its error
        if float(np.linalg.norm(match.second_uv - centre)) > max(3.0 * deviation, deviation + limit):
            rival = -1.0
    status, reason = judge(match.score, rival, problem, deviation, limit, options)
    if status == REJECTED:
        uv = centre
    return (ProposedMark(name, point_id, float(uv[0]), float(uv[1]), float(match.score), status,
                         sigma if status != REJECTED else math.nan, reason, t), uv - pred, magnification, normal)
