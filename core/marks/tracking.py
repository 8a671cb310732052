"""Propagation of points without coordinates: tracking through the video, checked against the rays so far.

All seeds of one video are tracked in one decoding pass (the luma plane, PyAV), from every `FRAME_STEP`-th frame to the next
(and through every exported frame and the frames next to a seed, where a track starts without a velocity):
- pyramidal Lucas-Kanade (OpenCV) on a crop around each track, started from the track's last velocity, of a
  small constellation (the point and two neighbours) so that the local affine motion is known. Every frame is
  decoded (the stream needs it), but stepping over every second one halves the Lucas-Kanade work at the same
  marks on bench/mark_propagation.py's drive (95.4 % found, 99.1 % within 0.6 px, none false, as at every
  frame; every third frame gave the same, not taken for the margin it leaves on faster footage);
- a forward-backward check: the point tracked back must land within `fb_max_px` of where it came from, else the
  track ends ("lost");
- at every exported frame: the X-corner refinement when the seed is one (which also removes the drift), then
  the template re-anchoring test: the patch of the last accepted frame, warped by the constellation's affine,
  must match (NCC) at the new mark; a low score ends the track (occlusion, blur, another feature). Once the
  rays meet, the anchor patch is warped through the plane of their intersection instead (as for points with
  coordinates), which also aligns a target without a corner fit (ECC);
- the mark must agree with the rays of the marks accepted so far: its distance from the epipolar line of the
  seed's ray while the rays are nearly parallel, then from the reprojection of their intersection. The limit is
  four times the residual spread measured on the accepted marks (at least 2 px). Two disagreements in a row end
  the track ("drifted").
Tracks run forward from the seed as the video is decoded and backward through a buffer of the last frames
tracked (`BUFFER_MB` of them: about 12 s of 1280x960 at 36 fps). The decoder runs in its own thread
`DECODE_AHEAD` frames ahead (it goes on while a backward track runs through the buffer) and skips the codec's
in-loop deblocking filter (`iter_frames(deblock=False)`): decoding is most of the work (bench/mark_propagation.py:
2.5 of 3.5 s CPU) and a fifth of it goes; the frames then differ from the exported ones by a few grey levels
along block edges, drifting until the next keyframe. Measured on the bench's drive (crf 18), as found, as few
false marks, 98.2 % within 0.6 px instead of 99.1 %, median error 0.13 px instead of 0.11; on the tests' drive
coded at crf 28, 93.1 % within 0.6 px instead of 96.6 %.

Without the video the exported frames themselves are the sequence; the steps are then large enough to jump to a look-alike, so a mark with a rival of nearly the
same NCC within the search radius (a repeated pattern) is only proposed for review, and so is one that only the
epipolar line checks (a look-alike along the road passes it): without the video, marks are accepted once accepted
rays intersect.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from core.errors import GeorigInputError
from core.threads import opencv_single_threaded, short_switch_interval
from core.prefetch import prefetched
from core.marks.records import ACCEPTED, NEEDS_REVIEW, REJECTED, ProposedMark
from core.marks.template import View, best_ncc, search, warp_template
from core.marks.with_coordinates import (PointReport, PropagationOptions, Reference, candidate_normals, refine,
                                        seed_reference, too_small)
from core.measure.rays import RayObservation, closest_point_to_rays

_CONSTELLATION = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]])   # the point and two neighbours: an affine
_PATCH_HALF = 10
_TRACK_END_NCC = 0.5
_TRACK_ACCEPT_NCC = 0.7
BUFFER_MB = 256.0      # decoded frames kept for the backward tracks
DECODE_AHEAD = 32      # frames the decoder runs ahead (it goes on while a backward track runs through the buffer)
FRAME_STEP = 2         # Lucas-Kanade steps from every FRAME_STEP-th video frame (and every exported one) to the next
_LK_LEVELS = 2         # pyramid levels above the image (the step from the last velocity is the initial flow)
NORMAL_FIXED_AFTER_RAYS = 4   # with this many accepted rays the better plane normal is kept
MIN_SPREAD_DEG = 0.5   # rays spanning less do not locate the point (the epipolar test applies)
_LK_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 20, 0.02)


@dataclass
class TrackSeed:
    point_id: str
    export_index: int     # index into the video's exported frames (time order)
    uv: tuple[float, float]


@dataclass
class _Track:
    point_id: str
    direction: int
    pts: np.ndarray                    # (5, 2) constellation in the current frame
    velocity: np.ndarray               # px per frame of the centre
    anchor_image: np.ndarray           # image of the last accepted exported frame
    anchor_pts: np.ndarray             # the constellation there
    seed_radius: float | None         # the seed's corner window (px), None: not an X-corner
    anchor_scale: float = 1.0          # the point's image size in the anchor frame over that in the seed frame
    rays: list = field(default_factory=list)        # RayObservation of the accepted marks
    residuals: list = field(default_factory=list)   # ray residuals (px) of the accepted marks
    disagreements: int = 0
    done: bool = False
    normal: np.ndarray | None = None    # the point's plane, once the rays have chosen it
    intersection: tuple = (0, None)     # (number of rays, `_intersection` of those rays): rays are only added


def _lk(prev: np.ndarray, nxt: np.ndarray, pts: np.ndarray, guess: np.ndarray, options: PropagationOptions):
    """(new points (n, 2), ok (n,), forward-backward error of the first point (n,), 0 for the others) on a crop
    around the points."""
    h, w = prev.shape[:2]
    both = np.vstack([pts, guess])
    margin = 2 * options.lk_window_px + 8
    u0, v0 = (np.floor(both.min(axis=0)) - margin).astype(int)
    u1, v1 = (np.ceil(both.max(axis=0)) + margin).astype(int)
    u0, v0, u1, v1 = max(u0, 0), max(v0, 0), min(u1, w), min(v1, h)
    if u1 - u0 < 16 or v1 - v0 < 16:
        n = len(pts)
        return pts, np.zeros(n, bool), np.full(n, np.inf)
    a, b = prev[v0:v1, u0:u1], nxt[v0:v1, u0:u1]
    offset = np.array([u0, v0], np.float32)
    p0 = (pts - offset).astype(np.float32).reshape(-1, 1, 2)
    g = (guess - offset).astype(np.float32).reshape(-1, 1, 2)
    win = (options.lk_window_px, options.lk_window_px)
    p1, st1, _ = cv2.calcOpticalFlowPyrLK(a, b, p0, g.copy(), winSize=win, maxLevel=_LK_LEVELS,
                                          criteria=_LK_CRITERIA, flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
    # the forward-backward check of the point itself (the neighbours only serve the affine)
    pb, st2, _ = cv2.calcOpticalFlowPyrLK(b, a, p1[:1].copy(), p0[:1].copy(), winSize=win, maxLevel=_LK_LEVELS,
                                          criteria=_LK_CRITERIA, flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
    fb = np.zeros(len(pts))
    fb[0] = float(np.linalg.norm(pb[0, 0] - p0[0, 0]))
    ok = st1.ravel() == 1
    ok[0] = ok[0] and st2[0, 0] == 1
    return p1.reshape(-1, 2) + offset, ok, fb


def _affine(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """2x3 least-squares affine taking `src` points to `dst` points (translation only with fewer than 3)."""
    if len(src) < 3:
        return np.hstack([np.eye(2), (dst.mean(axis=0) - src.mean(axis=0))[:, None]])
    A = np.hstack([src, np.ones((len(src), 1))])
    M, *_ = np.linalg.lstsq(A, dst, rcond=None)
    return M.T


def _warped_anchor(anchor_image, anchor_centre, M: np.ndarray, uv) -> np.ndarray:
    """The anchor frame's patch around the mark as it should look at `uv` now: `M` the constellation's affine
    (anchor frame to this one), moved so that `anchor_centre` lands on the mark."""
    M = M.copy()
    M[:, 2] += np.asarray(uv) - (M[:, :2] @ anchor_centre + M[:, 2])  # the centre onto the mark
    size = 2 * _PATCH_HALF + 1
    shift = np.array([[1.0, 0.0, _PATCH_HALF - uv[0]], [0.0, 1.0, _PATCH_HALF - uv[1]]])
    to_patch = shift @ np.vstack([M, [0.0, 0.0, 1.0]])
    return cv2.warpAffine(anchor_image, to_patch, (size, size), flags=cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_REPLICATE).astype(np.float32)


def _ncc_at(image, warped: np.ndarray, uv) -> float:
    """NCC of `warped` with the image patch of the same size centred at `uv`."""
    size = warped.shape[0]
    current = cv2.getRectSubPix(image, (size, size), (float(uv[0]), float(uv[1]))).astype(np.float32)
    if warped.std() < 1e-3 or current.std() < 1e-3:
        return 0.0
    return float(cv2.matchTemplate(current, warped, cv2.TM_CCOEFF_NORMED)[0, 0])


def _ray_residual_px(track: _Track, observation: RayObservation, camera) -> tuple[float, str]:
    """Distance (px) of a new mark from what the accepted rays allow, and the test used."""
    f = camera.fx
    X = _intersection(track)
    if X is not None:
        return float(np.linalg.norm(observation.residual(X))) * f, "intersection"
    seed = track.rays[0]
    # epipolar: the angle between the new ray and the plane through both centres and the seed ray
    baseline = observation.frame.C_world - seed.frame.C_world
    normal = np.cross(seed.direction_world, baseline)
    if np.linalg.norm(normal) < 1e-9:
        return 0.0, "epipolar"
    normal /= np.linalg.norm(normal)
    return abs(float(observation.direction_world @ normal)) * f, "epipolar"


def track_points(seeds: list[TrackSeed], images, frames, video: Path | None, options: PropagationOptions,
                 reports: dict[str, PointReport], progress=None, buffer_mb: float = BUFFER_MB) -> list[ProposedMark]:
    """Track the seeds of one video (module docstring). `images(k)` is the View of exported frame k, `frames`
    the exported frames (FramePose, time order) of the video.

    OpenCV runs single-threaded meanwhile: every call works on a crop of a few dozen pixels, where its worker
    threads only cost CPU (they spin between the calls); the decoder's threads run beside it. And Python's thread
    switch interval is short meanwhile (`core.threads.short_switch_interval`): the decoding thread takes the GIL back
    after every frame while the tracking holds it through most of its own work (numpy on small arrays); beside a
    thread busy in Python, decoding the bench's clip took 5.9-9.5 s of wall time at the default 5 ms instead of
    2.7-5.5 s at 0.5 ms (on this 2-core machine under load)."""
    with opencv_single_threaded(), short_switch_interval():
        return _track_points(seeds, images, frames, video, options, reports, progress, buffer_mb)


def _track_points(seeds, images, frames, video, options, reports, progress, buffer_mb) -> list[ProposedMark]:
    camera = images.camera
    indices = _sequence_indices(frames, video)
    export_at = {index: k for k, index in enumerate(indices)}
    marks: list[ProposedMark] = []
    seeds_at: dict[int, list[TrackSeed]] = {}
    for seed in seeds:
        reports.setdefault(seed.point_id, PointReport(seed.point_id))
        seeds_at.setdefault(indices[seed.export_index], []).append(seed)
    tracks: list[_Track] = []
    w, h = camera.image_size
    buffer: deque = deque(maxlen=max(36, int(buffer_mb * 2 ** 20 / (w * h))))   # (video index, gray image)
    last_index = max(indices)

    def exported(k: int, uv, track: _Track, image, pts, ok) -> None:
        frame = frames[k]
        view = View(image, camera, frame.C_world, frame.R_world_camera)
        M = _affine(track.anchor_pts[ok], pts[ok])
        X = _intersection(track)
        seed_scale = _scale_from_rays(track, frame, X)
        if not math.isfinite(seed_scale):
            seed_scale = track.anchor_scale * _scale(M, ok)
        if too_small(_Ref(track.seed_radius), seed_scale):
            track.done = True
            reports[track.point_id].ended.append(f"{frame.image}: too small to mark")
            return
        warped = _warped_anchor(track.anchor_image, track.anchor_pts[0], M, uv)
        if X is not None:
            planar, planar_score = _plane_template(track, camera, view, uv, X)
            if planar is not None and planar_score >= _ncc_at(image, warped, uv):
                warped = planar
        uv_new, sigma, problem = refine(view, uv, _Ref(track.seed_radius), seed_scale, options, warped)
        w, h = camera.image_size
        if not (0 <= uv_new[0] <= w - 1 and 0 <= uv_new[1] <= h - 1):
            track.done = True
            reports[track.point_id].ended.append(f"{frame.image}: left the image")
            return
        score = _ncc_at(image, warped, uv_new)
        if score < _TRACK_END_NCC:
            marks.append(ProposedMark(frame.image, track.point_id, float(uv_new[0]), float(uv_new[1]), score,
                                      REJECTED, math.nan, f"track ended: the patch no longer matches (NCC "
                                      f"{score:.2f}): occlusion, blur or another feature", frame.t_utc))
            reports[track.point_id].ended.append(f"{frame.image}: appearance changed")
            track.done = True
            return
        observation = RayObservation.from_mark(track.point_id, frame, camera, uv_new)
        residual, test = _ray_residual_px(track, observation, camera)
        spread = 1.4826 * float(np.median(track.residuals)) if len(track.residuals) >= 3 else math.nan
        limit = max(2.0, 4.0 * spread) if math.isfinite(spread) else 3.0
        status, reason = ACCEPTED, ""
        rival = _rival(image, warped, uv_new, options) if video is None else -1.0
        if rival >= score - options.ambiguity_margin:
            status, reason = NEEDS_REVIEW, f"repeated pattern: a second candidate scores {rival:.2f}"
            track.disagreements += 1
        elif video is None and test == "epipolar":
            status, reason = NEEDS_REVIEW, ("checked against the seed's epipolar line only, along which a look-alike "
                                            "passes: confirm it, or give the video")
        elif residual > limit:
            status, reason = NEEDS_REVIEW, f"disagrees with the rays so far ({test}) by {residual:.1f} px"
            track.disagreements += 1
        elif problem:
            status, reason = NEEDS_REVIEW, problem
        elif score < _TRACK_ACCEPT_NCC:
            status, reason = NEEDS_REVIEW, f"weak match with the last accepted frame (NCC {score:.2f})"
        marks.append(ProposedMark(frame.image, track.point_id, float(uv_new[0]), float(uv_new[1]), score, status,
                                  sigma, reason, frame.t_utc))
        if status == ACCEPTED:
            track.disagreements = 0
            track.rays.append(observation)
            track.residuals.append(residual)
            track.anchor_image = image
            track.pts = np.asarray(uv_new, float) + _CONSTELLATION
            track.anchor_pts = track.pts.copy()
            track.anchor_scale = seed_scale
        elif track.disagreements >= 2:
            track.done = True
            reports[track.point_id].ended.append(f"{frame.image}: drifted (disagrees with the rays)")

    def step(track: _Track, prev, image, index, frames_apart: int) -> None:
        guess = track.pts + track.velocity * frames_apart
        # once the plane is chosen the template is warped through it: the neighbours (for the affine) are not needed
        tracked = 1 if track.normal is not None else len(track.pts)
        pts, ok, fb = _lk(prev, image, track.pts[:tracked], guess[:tracked], options)
        if tracked < len(track.pts):
            pts = np.vstack([pts, guess[tracked:]])
            ok, fb = np.concatenate([ok, np.zeros(len(guess) - tracked, bool)]), np.concatenate(
                [fb, np.zeros(len(guess) - tracked)])
        good = ok & (fb <= options.fb_max_px)
        if not good[0]:
            track.done = True
            why = "lost (forward-backward check failed)" if ok[0] else "lost (no flow)"
            reports[track.point_id].ended.append(f"frame {index}: {why}")
            return
        w, h = camera.image_size
        margin = _PATCH_HALF + options.edge_margin_px
        if not (margin <= pts[0, 0] <= w - 1 - margin and margin <= pts[0, 1] <= h - 1 - margin):
            track.done = True
            reports[track.point_id].ended.append(f"frame {index}: left the image")
            return
        # neighbours that failed follow the centre's motion (they only serve the affine)
        pts[~good] = track.pts[~good] + (pts[0] - track.pts[0])
        track.velocity = (pts[0] - track.pts[0]) / frames_apart
        track.pts = pts
        if index in export_at:
            exported(export_at[index], pts[0], track, image, pts, good)

    def start(seed: TrackSeed, image) -> list[_Track]:
        k = seed.export_index
        view = images(k, header_only=True)   # the pose; the image is the decoded one
        view = View(image, camera, view.C_world, view.R_world_camera)
        reference, sigma, note = seed_reference(view, seed.uv, options)
        frame = frames[k]
        marks.append(ProposedMark(frame.image, seed.point_id, float(reference.uv[0]), float(reference.uv[1]), 1.0,
                                  ACCEPTED, sigma, note, frame.t_utc))
        observation = RayObservation.from_mark(seed.point_id, frame, camera, reference.uv)
        out = []
        for direction in (1, -1):
            pts = reference.uv + _CONSTELLATION
            out.append(_Track(seed.point_id, direction, pts, np.zeros(2), image, pts.copy(),
                              reference.corner_radius, rays=[observation]))
        return out

    def backward(track: _Track) -> None:
        frames_back = list(buffer)[::-1]   # newest first: the seed frame, then earlier ones
        for (i_next, img_next), (i_prev, img_prev) in zip(frames_back, frames_back[1:]):
            if progress is not None:
                progress.check()
            step(track, img_next, img_prev, i_prev, i_next - i_prev)
            if track.done:
                return
        if frames_back and frames_back[-1][0] > 0 and len(frames_back) == buffer.maxlen:
            reports[track.point_id].ended.append("backward: beyond the decoded-frame buffer")

    previous = None
    # the video frames tracked: every FRAME_STEP-th, the exported ones, and those next to a seed (a track's first
    # step has no velocity to start from)
    keep = sorted(set(range(0, last_index + 1, FRAME_STEP)) | set(indices)
                  | {i + d for i in seeds_at for d in (-1, 1) if 0 <= i + d <= last_index})
    for index, image in _sequence(video, indices, images, keep, progress):
        if progress is not None:
            progress.advance(index - (previous[0] if previous is not None else -1))
        if previous is not None:
            for track in tracks:
                if track.direction == 1 and not track.done:
                    step(track, previous[1], image, index, index - previous[0])
        buffer.append((index, image))
        for seed in seeds_at.get(index, []):
            forward_track, backward_track = start(seed, image)
            tracks.append(forward_track)
            backward(backward_track)
        tracks = [t for t in tracks if not t.done]
        previous = (index, image)
        if not tracks and index >= max(seeds_at):
            break  # every track has ended and no seed lies ahead: the rest of the clip is not needed
    missing = [s.point_id for s in seeds if not any(m.point_id == s.point_id for m in marks)]
    if missing:
        raise GeorigInputError(f"the video ends before the seed frame of {', '.join(missing)}", video)
    return marks


@dataclass(frozen=True)
class _Ref:
    corner_radius: float | None


def _rival(image, template, uv, options: PropagationOptions) -> float:
    """The best NCC of another candidate for `template` within three search radii of `uv` (-1 if none)."""
    match = search(image, template, uv, 3 * options.initial_radius_px, exclusion_px=max(3.0, _PATCH_HALF / 2.0))
    return -1.0 if match is None else match.second


def _intersection(track: _Track) -> np.ndarray | None:
    """The point where the accepted rays meet, once they span at least `MIN_SPREAD_DEG` (else None); computed
    again only when a ray has been added."""
    if track.intersection[0] != len(track.rays):
        track.intersection = (len(track.rays), _rays_meet(track.rays))
    return track.intersection[1]


def _rays_meet(rays: list) -> np.ndarray | None:
    if len(rays) < 2:
        return None
    dirs = np.array([o.direction_world for o in rays])
    if math.degrees(math.acos(float(np.clip((dirs @ dirs.T).min(), -1.0, 1.0)))) < MIN_SPREAD_DEG:
        return None
    X = closest_point_to_rays(rays)
    return X if all(o.in_front(X) for o in rays) else None


def _scale_from_rays(track: _Track, frame, X) -> float:
    """The point's image size here over that in the seed frame, from the ranges to the intersection of the rays
    so far (NaN while they do not determine a point)."""
    if X is None:
        return math.nan
    return float(np.linalg.norm(X - track.rays[0].frame.C_world) / np.linalg.norm(X - frame.C_world))


def _plane_template(track: _Track, camera, view: View, uv, X):
    """The anchor patch warped into this frame through the plane of the point (as for points with coordinates,
    the point being the rays' intersection), the better of the two candidate normals; None if it does not fit."""
    anchor = track.rays[-1].frame
    reference = Reference(View(track.anchor_image, camera, anchor.C_world, anchor.R_world_camera), track.anchor_pts[0],
                          None)
    best, best_score, best_normal = None, -1.0, None
    for normal in [track.normal] if track.normal is not None else candidate_normals(X, reference):
        template, _ = warp_template(reference.view, reference.uv, view, uv, X, normal, _PATCH_HALF)
        if template is None:
            continue
        score = best_ncc(view.image, template, uv, 2)
        if score is not None and score > best_score:
            best, best_score, best_normal = template, score, normal
    if len(track.rays) >= NORMAL_FIXED_AFTER_RAYS:
        track.normal = best_normal   # the plane is chosen: later frames warp through it only
    return best, best_score


def _scale(M: np.ndarray, ok) -> float:
    """The constellation's change of size under its affine `M` (1 when fewer than three points tracked)."""
    return float(math.sqrt(abs(np.linalg.det(M[:, :2])))) if ok.sum() >= 3 else 1.0


def tracking_work(frames, video: Path | None) -> int:
    """Units of progress `track_points` reports: one per frame of the sequence it decodes."""
    indices = [f.frame_index for f in frames]
    if video is None or min(indices) < 0:
        return len(frames)
    return max(indices) + 1


def _sequence_indices(frames, video: Path | None) -> list[int]:
    """The sequence index of each exported frame: its video frame index, or its rank without the video."""
    indices = [f.frame_index for f in frames]
    if video is None or min(indices) < 0 or len(set(indices)) != len(indices):
        if video is not None:
            raise GeorigInputError("frames.csv has no usable frame_index column: cannot track through the video")
        return list(range(len(frames)))
    return indices


def _sequence(video: Path | None, indices: list[int], images, keep: list[int], progress):
    """(sequence index, gray image) in order: the video's frames `keep`, or without it the exported frames."""
    if video is None:
        for k, index in enumerate(indices):
            yield index, images(k).image
        return
    from core.video.reader import iter_frames

    frames = iter_frames(video, keep=keep, gray=True, progress=progress, luma=True, deblock=False)
    for decoded in prefetched(frames, depth=DECODE_AHEAD):  # decoding overlaps the tracking
        yield decoded.index, decoded.image
