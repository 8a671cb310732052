"""Board tracking through a video: a full search now and then, `cornerSubPix` from the predicted corners between.

Why: a calibration's error falls as 1 / sqrt(views), and a board video holds many more views than a search per
frame can afford (the naive loop's full-resolution `findChessboardCorners` costs 5-10 ms a frame). From one
frame to the next the board moves a few pixels (up to a whole square in the bench's clip), so each corner is
refined straight from where the previous frames put it. Measured on the bench's 1280x960 board video, one
thread: a tracked candidate costs 1.5 ms (refinement 1.0 ms, the sharpness and contrast check 0.5 ms), a frame
stepped through between candidates 0.55 ms, a search (`detect.detect_board`) 5.5 ms; tracked corners land within
0.02 px (median) of a search's on the same frame (the same `cornerSubPix` windows and criteria).

`detect_many(frames, ...)` runs a stream of frames on a thread pool: the frames are cut into runs (a run starts
at every frame not flagged `track`), each run is one job (`run_chain`), results come back in input order. Still
images and videos sampled without tracking are runs of one frame: a plain search (`detect.detect_board`).

`run_chain(items, ...)` takes a run of consecutive decoded frames of one video, the first to be searched and the
others flagged `track` in their description (`sources.iter_gray_frames`), and returns one `Detection` per
candidate (frames flagged `candidate: False` lie between candidates and only carry the track). Each frame is
predicted from the last located board at constant velocity (pixels per second, from the last two located frames
and their PTS times; the first frame after a search by Lucas-Kanade flow, `predict_from_flow`), refined with
the detector's per-corner windows (a quarter spacing between candidates), then checked:
- no corner moved more than a quarter of its spacing from the prediction (the detector's mis-snap rule);
- every corner is still the board's saddle, with the colouring the track started with (`saddle_contrast`: a
  flat frame, a hand over the board or a slip by one square fail it);
- the refined grid is the previous one moved by a homography to within TRACK_CONSISTENCY of the spacing (a
  corner that snapped onto a neighbour, or converged on an edge, breaks the grid);
- then the detector's own rejections (`detect.check_view`: border, contrast, blur).
A board lost that way is searched for again in that frame; while there is no track, the frames between
candidates are skipped and a candidate is searched when the last search that found nothing is SEARCH_RETRY_S
old (the others are reported `NOT_SEARCHED`).
A blurred or border-touching board is still followed (its located corners), only the view is rejected.
Pixel coordinates: OpenCV's (origin at the centre of the top-left pixel), full resolution.
"""
from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Callable, Iterable, Iterator, Sequence

import cv2
import numpy as np

from core.calibration.detect import (Detection, DetectorSettings, FrameItem, check_view, corner_spacing,
                                     detect_board, half_windows, refine_corners)

# The refined grid must be the previous grid moved by a homography to within this fraction of the corner spacing
# (a mis-snap moves one corner by a whole spacing; lens distortion changes the grid between frames by a few
# hundredths of a spacing).
TRACK_CONSISTENCY = 0.08
# A frame between candidates only carries the track: its corners need not be better than a twentieth of a pixel,
# and frames closer than STEP_S to the last one tracked are skipped (a 60 fps clip is stepped through at 30).
_STEPPING_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 10, 0.05)
STEP_S = 1.0 / 31.0
# While there is no track, candidates are searched no more often than this (a board partly outside the image
# costs a search of 6-10 ms per candidate, and it is back on its own time).
SEARCH_RETRY_S = 0.25
NOT_SEARCHED = "not searched: no board in a frame searched less than 0.25 s before"
# Its cornerSubPix half-window, as a fraction of the corner spacing (the constant-velocity prediction is within
# 0.13 spacing of the board on the bench's clip, whose board moves up to a whole spacing per frame; candidates
# use the detector's 0.4, `detect.WINDOW_FRACTION`).
STEPPING_WINDOW_FRACTION = 0.25
# A run never holds more frames than this (memory: the frames of 2 x workers runs are held at once); a longer run
# of tracked frames is cut, and its next frame searched.
MAX_RUN = 32


def track_board(gray: np.ndarray, previous: np.ndarray, predicted: np.ndarray, board_size: tuple[int, int],
                settings: DetectorSettings, info: dict, check: bool = True, parity: float = 1.0) -> Detection:
    """Refine the board's corners in `gray` from `predicted` (M, 2) px; `previous` (M, 2) are the last located
    corners (the consistency check's reference), `parity` the sign of their `saddle_contrast`. `info` is the
    frame's description (label, source, ...). `check=False` (a frame between candidates) only locates the
    board: no border, blur or contrast verdict beyond the saddle check."""
    start = time.perf_counter()
    h, w = gray.shape[:2]
    det = Detection(label=info["label"], source=info["source"], frame_index=info.get("frame_index"),
                    t_video_s=info.get("t_video_s"), image_size=(w, h), tracked=True)
    try:
        det.reason = _track_into(det, gray, previous, predicted, tuple(board_size), settings, check, parity)
    finally:
        det.seconds = time.perf_counter() - start
    if det.reason or not check:
        det.corners = None
    return det


def _track_into(det: Detection, gray: np.ndarray, previous: np.ndarray, predicted: np.ndarray,
                board_size: tuple[int, int], s: DetectorSettings, check: bool, parity: float) -> str:
    h, w = gray.shape[:2]
    inside = ((predicted[:, 0] >= 0) & (predicted[:, 0] <= w - 1) & (predicted[:, 1] >= 0)
              & (predicted[:, 1] <= h - 1))
    if not inside.all():
        return "lost in tracking: the board left the image"
    spacing = corner_spacing(predicted, board_size)
    if check:
        half = half_windows(predicted, board_size, s)
        refined = refine_corners(gray, predicted, half)
    else:  # a stepping frame: a window of STEPPING_WINDOW_FRACTION of the spacing, the prediction being close
        half = np.clip(np.floor(STEPPING_WINDOW_FRACTION * spacing), 2, s.max_half_window).astype(int)
        refined = refine_corners(gray, predicted, half, _STEPPING_CRITERIA)
    det.half_windows = half
    moved = np.linalg.norm(refined - predicted, axis=1)
    det.extra["max_refine_shift_px"] = float(moved.max())
    if np.any(moved > 0.25 * spacing):
        worst = int(np.argmax(moved - 0.25 * spacing))
        return f"lost in tracking: corner {worst} moved {moved[worst]:.1f} px from its prediction"
    pattern = parity * saddle_contrast(gray, refined, board_size)
    if np.any(pattern < 0.5 * s.min_contrast):
        worst = int(np.argmin(pattern))
        return (f"lost in tracking: no checkerboard corner at corner {worst} "
                f"({max(pattern[worst], 0.0):.0f} gray levels across it)")
    H, _ = cv2.findHomography(previous, refined, 0)
    if H is None:
        return "lost in tracking: the corners no longer form the board's grid"
    mapped = cv2.perspectiveTransform(previous.reshape(-1, 1, 2), H).reshape(-1, 2)
    misfit = np.linalg.norm(refined - mapped, axis=1)
    if np.any(misfit > TRACK_CONSISTENCY * spacing):
        worst = int(np.argmax(misfit - TRACK_CONSISTENCY * spacing))
        return f"lost in tracking: corner {worst} is {misfit[worst]:.1f} px off the board's grid"
    det.located = refined
    return check_view(det, gray, refined, board_size, s) if check else ""


def saddle_contrast(gray: np.ndarray, corners: np.ndarray, board_size: tuple[int, int]) -> np.ndarray:
    """Per corner (M,), how clearly it is the board's saddle: at 0.3 of the way to the neighbouring corners
    along both grid diagonals, the two pairs of opposite quadrants are compared, (a + c - b - d) / 2 gray levels,
    times the sign the board's alternating squares give that corner: the board's dark-to-light contrast at every
    corner, all with one sign (which one depends on the board's colouring at its first corner), about 0 on a
    flat or foreign image, and the other sign when the grid has slipped by one square.
    cornerSubPix does not move on a flat image, so without this a track would carry on through frames where the
    board has gone (covered, out of the light, the camera turned away). Nearest-pixel samples: 4 per corner."""
    cols, rows = board_size
    grid = corners.reshape(rows, cols, 2)
    along_x = np.gradient(grid, axis=1)  # half the distance between the neighbours in the row (one-sided at ends)
    along_y = np.gradient(grid, axis=0)
    h, w = gray.shape[:2]

    def sample(offset):
        points = np.rint(grid + 0.3 * offset).astype(int)
        return gray[np.clip(points[..., 1], 0, h - 1), np.clip(points[..., 0], 0, w - 1)].astype(np.float64)

    diagonal = sample(along_x + along_y) + sample(-along_x - along_y)
    anti = sample(along_x - along_y) + sample(-along_x + along_y)
    parity = np.where((np.arange(rows)[:, None] + np.arange(cols)[None, :]) % 2 == 0, 1.0, -1.0)
    return (0.5 * (diagonal - anti) * parity).ravel()


def predict_from_flow(previous_gray: np.ndarray, gray: np.ndarray, located: np.ndarray) -> np.ndarray | None:
    """Where the corners `located` (M, 2) in `previous_gray` moved in `gray`: pyramidal Lucas-Kanade on the corners,
    then the similarity transform that most of them agree on (RANSAC), applied to all; None when the flow finds
    no agreement. For the first tracked frame after a search, which has no velocity yet (a hand-held board moves
    up to a whole square between frames)."""
    points = located.astype(np.float32).reshape(-1, 1, 2)
    moved, status, _ = cv2.calcOpticalFlowPyrLK(previous_gray, gray, points, None, winSize=(15, 15), maxLevel=3)
    good = status.ravel() == 1
    if good.sum() < 4:
        return None
    transform, _ = cv2.estimateAffinePartial2D(points[good], moved[good], method=cv2.RANSAC,
                                               ransacReprojThreshold=2.0)
    if transform is None:
        return None
    return located @ transform[:, :2].T + transform[:, 2]


def run_chain(items: Sequence[FrameItem], board_size: tuple[int, int],
              settings: DetectorSettings = DetectorSettings()) -> list[Detection]:
    """One Detection per candidate of a run of consecutive frames of one video (the first searched, the rest
    tracked: see the module docstring); frames marked `candidate: False` are stepped through and not returned. An
    item whose image is None (unreadable) breaks the track."""
    out: list[Detection] = []
    located: np.ndarray | None = None  # last located corners (M, 2) px, in `located_image` at `last_t` s
    located_image: np.ndarray | None = None
    velocity: np.ndarray | None = None  # px / s per corner
    parity = 1.0  # the sign of the located board's saddle contrast (its colouring at the first corner)
    last_t: float | None = None
    failed_search_t: float | None = None  # when a search last found no board (the next waits SEARCH_RETRY_S)
    for info, image in items:
        t = info.get("t_video_s")
        candidate = info.get("candidate", True)
        if not candidate and located is not None and t is not None and last_t is not None and t - last_t < STEP_S:
            continue
        if image is None:
            if candidate:
                out.append(Detection(label=info["label"], source=info["source"],
                                     frame_index=info.get("frame_index"), t_video_s=t, image_size=(0, 0),
                                     reason=info.get("reason", "unreadable")))
            located = velocity = None
            continue
        if located is None:
            if not candidate:  # no track to carry: the next candidate is searched
                continue
            if failed_search_t is not None and t is not None and t - failed_search_t < SEARCH_RETRY_S:
                h, w = image.shape[:2]
                out.append(Detection(label=info["label"], source=info["source"], frame_index=info.get("frame_index"),
                                     t_video_s=t, image_size=(w, h), reason=NOT_SEARCHED))
                continue
            det = detect_board(image, board_size, settings, info["label"], info["source"],
                               info.get("frame_index"), t)
        else:
            dt = (t - last_t) if t is not None and last_t is not None else 0.0
            det = None
            # Constant velocity first; where that loses the board (no velocity yet, or the board changed course),
            # the flow's prediction, which costs half a search and keeps the track.
            for predict in ("velocity", "flow"):
                if predict == "velocity" and velocity is None:
                    continue
                predicted = (located + velocity * dt if predict == "velocity" else
                             predict_from_flow(located_image, image, located))
                if predicted is not None:
                    det = track_board(image, located, predicted, board_size, settings, info, check=candidate,
                                      parity=parity)
                    if det.located is not None:
                        break
            if det is None or det.located is None:  # lost: search this frame once
                det = detect_board(image, board_size, settings, info["label"], info["source"],
                                   info.get("frame_index"), t)
        if det.located is not None:
            if not det.tracked:
                parity = 1.0 if np.median(saddle_contrast(image, det.located, board_size)) >= 0 else -1.0
            if located is not None and last_t is not None and t is not None and t > last_t:
                velocity = (det.located - located) / (t - last_t)
            else:
                velocity = None
            located, located_image, last_t, failed_search_t = det.located, image, t, None
        else:
            located = velocity = None
            if not det.tracked:
                failed_search_t = t
        if candidate:
            out.append(det)
    return out


def detect_many(frames: Iterable[FrameItem], board_size: tuple[int, int],
                settings: DetectorSettings = DetectorSettings(), workers: int | None = None,
                on_done: Callable[[Detection], None] | None = None) -> Iterator[Detection]:
    """Search (and track, see `run_chain`) in a stream of frames on `workers` threads (default: all cores);
    yields one Detection per frame, in input order.

    At most 2 x workers runs are in flight, so a long video never sits in memory. A frame given as None
    (unreadable) yields a Detection with its reason taken from the description's "reason" key. A run whose work
    has not finished `settings.frame_timeout_s` per frame after the caller started waiting for it is reported as
    timed out and the stream moves on (OpenCV cannot be interrupted: its thread finishes in the background).
    """
    workers = workers or max(1, os.cpu_count() or 1)
    pending: list = []

    def unfinished(info, reason):
        return Detection(label=info["label"], source=info["source"], frame_index=info.get("frame_index"),
                         t_video_s=info.get("t_video_s"), image_size=(0, 0), reason=reason)

    def results(run, job):
        try:
            detections = job.result(timeout=settings.frame_timeout_s * len(run))
        except FutureTimeout:
            detections = [unfinished(info, f"detection took longer than {settings.frame_timeout_s:g} s; skipped")
                          for info, _ in run]
        for det in detections:
            if on_done is not None:
                on_done(det)
            yield det

    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="board-detect")
    run: list = []
    try:
        for item in frames:
            if run and (not item[0].get("track") or len(run) >= MAX_RUN):
                pending.append((run, pool.submit(run_chain, run, board_size, settings)))
                run = []
                while len(pending) >= 2 * workers:
                    yield from results(*pending.pop(0))
            run.append(item)
        if run:
            pending.append((run, pool.submit(run_chain, run, board_size, settings)))
        while pending:
            yield from results(*pending.pop(0))
    finally:
        pool.shutdown(wait=False, cancel_futures=True)
