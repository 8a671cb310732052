"""Board tracking through a video: a full search now and then, `cornerSubPix` from the predicted corners between.

Why: a calibration's error falls as 1 / sqrt(views), and a board video holds many more views than a search per
frame can afford (the naive loop's full-resolution `findChessboardCorners` costs 5-10 ms a frame). From one
frame to the next the board moves a few pixels (up to a whole square in the bench's clip), so each corner is
refined straight from where the previous frames put it. Measured on the bench's 1280x960 board video, one
thread: a tracked candidate costs 1.5-1.9 ms (refinement 0.8 ms, the sharpness and contrast check 0.6 ms), a
frame stepped through between candidates 0.4 ms (its refinement), a search (`detect.detect_board`) 4-8 ms when it
finds the board and 30-40 ms when it does not; tracked corners land within
0.02 px (median) of a search's on the same frame (the same `cornerSubPix` windows and criteria).

`detect_many(frames, ...)` runs a stream of frames on a thread pool: each still image is one job (a plain search,
`detect.detect_board`); a video's frames go, in order, to one chain (`iter_chain` on its own thread, fed through
a bounded queue while the caller decodes the next frames), so the track runs unbroken through the whole video
and a search is needed only where the board was lost; a part of a clip decoded in parts is one chain that
decodes and tracks it on its own thread. Results come back in input order.

`iter_chain(items, ...)` (`run_chain`: the same as a list) takes consecutive decoded frames of one video
(`sources.iter_gray_frames`) and yields one `Detection` per candidate (frames flagged `candidate: False` lie
between candidates and only carry the track). Each frame is
predicted from the track (`extrapolate`: constant acceleration through the last three located frames at their
PTS times, or velocity through two: a track starts with two searched frames), refined with
the detector's per-corner windows (a quarter spacing between candidates), then checked:
- no corner moved more than a quarter of its spacing from the prediction (the detector's mis-snap rule);
  a frame between candidates is checked no further: what it gets wrong puts the next prediction off, and the
  next candidate's checks catch that (on the bench's clip no frame between candidates failed the checks below,
  which cost 0.34 ms a frame);
- every corner is still the board's saddle, with the colouring the track started with (`saddle_contrast`: a
  flat frame, a hand over the board or a slip by one square fail it);
- the refined grid is the previous one moved by a smooth map to within TRACK_CONSISTENCY of the spacing
  (`off_the_grid`: a corner that snapped onto a neighbour, or converged on an edge, breaks the grid);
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
import queue
import threading
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Callable, Iterable, Iterator

import cv2
import numpy as np

from core.calibration.detect import (Detection, DetectorSettings, FrameItem, check_view, corner_spacing,
                                     detect_board, half_windows, refine_corners)
from core.threads import opencv_single_threaded

# The refined grid must be the previous grid moved by a smooth map (`off_the_grid`) to within this fraction of the
# corner spacing (a mis-snap moves one corner by a whole spacing). `bench/calibrate_video.py --grid-check [--lens
# fisheye --seed 1]` prints the misfits on the bench's clips: the largest that passes 0.017 spacing through the
# pinhole lens, 0.076 through the fisheye; a homography instead of the quadratic map: 0.017, and above this limit
# on 6 fisheye candidates of 169 that the quadratic map passes (1 candidate fails both).
TRACK_CONSISTENCY = 0.08
# A frame between candidates only carries the track: its corners need not be better than a twentieth of a pixel,
# and frames closer than STEP_S to the last one tracked are skipped: the track is carried at least 16 times a
# second (constant acceleration at 15 fps misses by 0.11 spacing, 90th percentile, within the window below; at
# 30 fps sampled at 10 a second, every other frame between candidates was stepped, and the accuracy of 7 rendered
# clips did not change: p95 0.042-0.081 px). At the default of 30 candidates a second, frames between candidates
# are those of faster cameras (60 fps: every other frame) and of a lower `--sample-fps`.
_STEPPING_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 10, 0.05)
STEP_S = 1.0 / 16.0
# While there is no track, candidates are searched no more often than this (a board partly outside the image
# costs a search of 6-10 ms per candidate, and it is back on its own time).
SEARCH_RETRY_S = 0.25
NOT_SEARCHED = f"not searched: no board in a frame searched less than {SEARCH_RETRY_S:g} s before"
LEFT_THE_IMAGE = "lost in tracking: the board left the image"
# Its cornerSubPix half-window, as a fraction of the corner spacing (the track's prediction is within 0.11
# spacing of the board on the bench's 30 fps clip, whose board moves up to a whole spacing per frame; candidates
# use the detector's 0.4, `detect.WINDOW_FRACTION`).
STEPPING_WINDOW_FRACTION = 0.25
# A chain's queue of frames waiting to be tracked (memory: a 4K gray frame is 8 MB).
CHAIN_QUEUE = 8
# While the caller waits for a chain, it hears how many candidates every chain has finished this often (the parts
# of a clip finish out of order: the first part's results come first, the others' while they wait), and a cancel
# is seen.
PROGRESS_POLL_S = 0.1
_NOTHING = object()  # `take`: no detection ready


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
        return LEFT_THE_IMAGE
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
    if not check:  # a stepping frame: located (what it gets wrong, the next candidate's checks catch)
        det.located = refined
        return ""
    pattern = parity * saddle_contrast(gray, refined, board_size)
    if np.any(pattern < 0.5 * s.min_contrast) or np.count_nonzero(np.isfinite(pattern)) < 0.5 * len(pattern):
        worst = int(np.nanargmin(pattern)) if np.any(np.isfinite(pattern)) else 0
        return (f"lost in tracking: no checkerboard corner at corner {worst} "
                f"({max(pattern[worst], 0.0):.0f} gray levels across it)")
    misfit = off_the_grid(previous, refined)
    if np.any(misfit > TRACK_CONSISTENCY * spacing):
        worst = int(np.argmax(misfit - TRACK_CONSISTENCY * spacing))
        return f"lost in tracking: corner {worst} is {misfit[worst]:.1f} px off the board's grid"
    det.located = refined
    return check_view(det, gray, refined, board_size, s)


def off_the_grid(previous: np.ndarray, refined: np.ndarray) -> np.ndarray:
    """Per corner (M,) px, how far the refined corners depart from the previous frame's grid moved by the smooth
    map that fits them best: a quadratic polynomial in the previous position (least squares). It fits a good
    grid as well as a homography through a pinhole lens and better through a fisheye (TRACK_CONSISTENCY), in
    0.05 ms against `findHomography`'s 0.16 ms. A corner that snapped onto a neighbour or converged on an edge
    stands out of it."""
    centre = previous.mean(axis=0)
    scale = max(float(np.abs(previous - centre).max()), 1.0)
    x, y = ((previous - centre) / scale).T
    A = np.column_stack([np.ones(len(previous)), x, y, x * x, x * y, y * y])
    coefficients, *_ = np.linalg.lstsq(A, refined, rcond=None)
    return np.linalg.norm(refined - A @ coefficients, axis=1)


def saddle_contrast(gray: np.ndarray, corners: np.ndarray, board_size: tuple[int, int]) -> np.ndarray:
    """Per corner (M,), how clearly it is the board's saddle: at 0.3 of the way to the neighbouring corners
    along both grid diagonals, the two pairs of opposite quadrants are compared, (a + c - b - d) / 2 gray levels,
    times the sign the board's alternating squares give that corner: the board's dark-to-light contrast at every
    corner, all with one sign (which one depends on the board's colouring at its first corner), about 0 on a
    flat or foreign image, and the other sign when the grid has slipped by one square; NaN where a sample falls
    outside the image (a corner near the edge).
    cornerSubPix does not move on a flat image, so without this a track would carry on through frames where the
    board has gone (covered, out of the light, the camera turned away). Nearest-pixel samples: 4 per corner."""
    cols, rows = board_size
    grid = corners.reshape(rows, cols, 2)
    along_x = np.gradient(grid, axis=1)  # half the distance between the neighbours in the row (one-sided at ends)
    along_y = np.gradient(grid, axis=0)
    h, w = gray.shape[:2]
    # the four samples at once (one gather): +diagonal, -diagonal, +anti-diagonal, -anti-diagonal
    diagonal, anti = along_x + along_y, along_x - along_y
    points = np.rint(grid[None] + 0.3 * np.stack([diagonal, -diagonal, anti, -anti])).astype(int)
    inside = (points[..., 0] >= 0) & (points[..., 0] < w) & (points[..., 1] >= 0) & (points[..., 1] < h)
    values = gray[np.clip(points[..., 1], 0, h - 1), np.clip(points[..., 0], 0, w - 1)].astype(np.float64)
    values[~inside] = np.nan
    parity = np.where((np.arange(rows)[:, None] + np.arange(cols)[None, :]) % 2 == 0, 1.0, -1.0)
    return (0.5 * (values[0] + values[1] - values[2] - values[3]) * parity).ravel()


def _search(image: np.ndarray, board_size: tuple[int, int], settings: DetectorSettings, info: dict) -> Detection:
    """The frame's search: the one the feeding thread started (`searched`, a Future), else `detect.detect_board`."""
    searched = info.get("searched")
    if searched is not None:
        try:
            return searched.result(timeout=settings.frame_timeout_s)
        except FutureTimeout:
            return _unfinished(info, _timed_out(settings.frame_timeout_s))
    return detect_board(image, board_size, settings, info["label"], info["source"], info.get("frame_index"),
                        info.get("t_video_s"))


def _same_order(previous: np.ndarray, corners: np.ndarray, board_size: tuple[int, int]) -> bool:
    """Whether two searches of consecutive frames list the same corners in the same order (OpenCV may start a
    board from its other end): every corner moved less than the corner spacing, and less than it would have
    with the order reversed."""
    step = np.linalg.norm(corners - previous, axis=1)
    reversed_step = np.linalg.norm(corners[::-1] - previous, axis=1)
    return bool(np.all(step < corner_spacing(previous, board_size)) and step.mean() < reversed_step.mean())


def extrapolate(history: list[tuple[float, np.ndarray]], t: float) -> np.ndarray:
    """The corners at time `t` (s) from the track's last located frames `history` [(t_i, corners_i (M, 2))]:
    the polynomial through the last three (constant acceleration), or the line through two. Measured on the
    bench's board videos (the corner that moves most, in corner spacings, 90th percentile): constant velocity
    misses by 0.085 at 30 fps and 0.32 at 15 fps, constant acceleration by 0.030 and 0.11."""
    points = history[-3:]
    times = [p[0] for p in points]
    predicted = np.zeros_like(points[-1][1])
    for i, (t_i, corners) in enumerate(points):  # Lagrange form: exact for unequal frame intervals
        weight = 1.0
        for j, t_j in enumerate(times):
            if j != i:
                weight *= (t - t_j) / (t_i - t_j)
        predicted += weight * corners
    return predicted


def run_chain(items: Iterable[FrameItem], board_size: tuple[int, int],
              settings: DetectorSettings = DetectorSettings()) -> list[Detection]:
    """`iter_chain` as a list."""
    return list(iter_chain(items, board_size, settings))


def iter_chain(items: Iterable[FrameItem], board_size: tuple[int, int],
               settings: DetectorSettings = DetectorSettings()) -> Iterator[Detection]:
    """One Detection per candidate of consecutive frames of one video, as each is done (searched where there is
    no track, tracked elsewhere: see the module docstring); frames marked `candidate: False` are stepped
    through and not returned. An item whose image is None (unreadable) breaks the track."""
    history: list[tuple[float, np.ndarray]] = []  # the track: (t s, located corners (M, 2) px), last three
    parity = 1.0  # the sign of the located board's saddle contrast (its colouring at the first corner)
    failed_search_t: float | None = None  # when a search last found no board (the next waits SEARCH_RETRY_S)
    for info, image in items:
        t = info.get("t_video_s")
        t = float(info.get("frame_index") or 0) if t is None else t  # no time: frames equally spaced
        candidate = info.get("candidate", True)
        if not candidate and history and t - history[-1][0] < STEP_S:
            continue
        if image is None:
            if candidate:
                yield _unfinished(info, info.get("reason", "unreadable"))
            history = []
            continue
        if len(history) < 2:
            # No track, or no motion known yet (one searched frame): search. The flow of a checkerboard cannot
            # give the motion instead: its squares repeat, and Lucas-Kanade locks onto the wrong square when the
            # board moves about one square between frames (measured at 15 fps: predictions a square off).
            if not candidate and not history:  # no track to carry: the next candidate is searched
                continue
            if not history and failed_search_t is not None and t - failed_search_t < SEARCH_RETRY_S:
                yield _unfinished(info, NOT_SEARCHED, image)
                continue
            det = _search(image, board_size, settings, info)
        else:
            det = track_board(image, history[-1][1], extrapolate(history, t), board_size, settings, info,
                              check=candidate, parity=parity)
            if det.located is None and det.reason == LEFT_THE_IMAGE:
                # Part of the board is outside: no search can find it whole (and a failed search of a partial
                # board costs 20-45 ms); the next is due SEARCH_RETRY_S later, as after a failed search.
                history, failed_search_t = [], t
                if candidate:
                    yield det
                continue
            if det.located is None:  # lost: search this frame once
                det = _search(image, board_size, settings, info)
        if det.located is not None:
            # A search continues the track (the second frame of a track, or a find where the track was lost: the
            # motion so far still predicts the next frame) when it lists the same corners in the same order.
            continues = det.tracked or bool(history) and _same_order(history[-1][1], det.located, board_size)
            if not continues:  # a new track: its colouring, and no motion known
                parity = 1.0 if np.nanmedian(saddle_contrast(image, det.located, board_size)) >= 0 else -1.0
                history = []
            history = (history + [(t, det.located)])[-3:]
            failed_search_t = None
        else:
            history = []
            if not det.tracked:
                failed_search_t = t
        if candidate:
            yield det


class _Chain:
    """One video's (part's) frames tracked on their own thread, detections out in order.

    Fed by the caller (`frames=None`): frames go in through a bounded queue (`feed`: the decoder waits when the
    tracker is CHAIN_QUEUE frames behind). Or fed by itself (`frames`, a part of a video decoded on the chain's
    thread, `sources.iter_gray_frames`): each part of a clip decoded in parts is decoded and tracked on one
    thread, so the parts keep the cores busy without handing every frame to a second thread. `owed` lists the
    candidates taken in and not yet returned, so a chain that stops answering (OpenCV stuck in a search: it
    cannot be interrupted) can be written off with a reason for each."""

    def __init__(self, pool: ThreadPoolExecutor, board_size: tuple[int, int], settings: DetectorSettings,
                 frames: Iterator[FrameItem] | None = None):
        self.pool, self.board_size, self.settings = pool, board_size, settings
        self.timeout_s = settings.frame_timeout_s
        self.inbox: queue.Queue = queue.Queue(maxsize=CHAIN_QUEUE)
        self.outbox: queue.Queue = queue.Queue()
        self.owed: deque = deque()
        self.recent: deque = deque(maxlen=8)  # for the last candidates returned: searched (not tracked)?
        self.abandoned = False
        self.self_fed, self.ended = frames is not None, False
        self.done = self.taken = 0  # detections finished on the chain's thread / returned by `take`
        # Its own thread, not the pool's: a video decoded in two parts has two chains at once, and the pool's
        # threads stay free for the searches the feeding thread starts ahead (`feed`).
        self.future: Future = Future()
        source = self._own(frames) if frames is not None else self._fed()
        threading.Thread(target=self._run, args=(source, board_size, settings), daemon=True,
                         name="board-track").start()

    @property
    def finished(self) -> bool:
        """Every candidate returned (a self-fed chain: and its part has ended)."""
        return not self.owed and (not self.self_fed or self.ended)

    def _fed(self) -> Iterator[FrameItem]:
        while not self.abandoned:
            item = self.inbox.get()
            if item is None or self.abandoned:
                return
            yield item

    def _own(self, frames: Iterator[FrameItem]) -> Iterator[FrameItem]:
        try:
            for item in frames:
                if self.abandoned:
                    return
                if item[0].get("candidate", True):
                    self.owed.append(item[0])
                yield item
        finally:
            close = getattr(frames, "close", None)
            if close is not None:
                close()  # the decoder's file, also when abandoned

    def _run(self, source, board_size, settings) -> None:
        try:
            for det in iter_chain(source, board_size, settings):
                self.outbox.put(det)
                self.done += 1
            self.future.set_result(None)
        except BaseException as exc:  # kept for `take`, which raises it in the caller
            self.future.set_exception(exc)
        finally:
            self.outbox.put(None)  # the end

    def feed(self, item: FrameItem) -> bool:
        """Queue a frame; False when the tracker has not taken a frame for the settings' frame timeout (it is
        stuck: it is abandoned). While the tracker is behind (its queue full) and searching (half its recent
        candidates were searched, not tracked: a board that moves a square or more between the decoded frames), a
        candidate's search is started on the pool's other thread before it is queued (`searched` in its
        description): the tracker takes that search where it needs one, so two threads search."""
        info, image = item
        searching = len(self.recent) >= 6 and sum(self.recent) >= len(self.recent) / 2
        if searching and self.inbox.full() and info.get("candidate", True) and image is not None:
            searched = self.pool.submit(detect_board, image, self.board_size, self.settings, info["label"],
                                        info["source"], info.get("frame_index"), info.get("t_video_s"))
            item = ({**info, "searched": searched}, image)
        try:
            self.inbox.put(item, timeout=self.timeout_s)
        except queue.Full:
            self.abandon()
            return False
        if item[0].get("candidate", True):
            self.owed.append(item[0])
        return True

    def close(self) -> None:
        """No more frames: the thread ends after the queued ones."""
        try:
            self.inbox.put(None, timeout=self.timeout_s)
        except queue.Full:  # stuck: what it owes is reported as timed out
            self.abandon()

    def abandon(self) -> None:
        """Stop the thread at its next frame (it may be inside OpenCV now); what it owes is reported as timed
        out by `take`."""
        self.abandoned = True
        try:
            self.inbox.put_nowait(None)  # wakes a thread waiting for frames
        except queue.Full:
            pass  # it is busy: it sees `abandoned` at its next frame

    def take(self, wait: bool, on_wait: Callable[[], None] | None = None) -> Iterator[Detection]:
        """The detections done so far, or (`wait`) all of them, waiting at most the frame timeout for each
        (`on_wait()` every PROGRESS_POLL_S of the wait); when one does not come in time, or the chain was
        abandoned, the rest of the owed candidates are reported as timed out (a self-fed chain's part ends
        there)."""
        while not self.finished:
            det = self._next(on_wait) if wait else self._next_ready()
            if det is _NOTHING:
                return
            if det is None:  # the thread ended (or stopped answering)
                self.ended = True
                if self.future.done():
                    self.future.result()  # an error in the tracker is an error of the program: raised here
                while self.owed:
                    yield _unfinished(self.owed.popleft(), _timed_out(self.timeout_s))
                return
            self.owed.popleft()
            self.taken += 1
            self.recent.append(not det.tracked)
            yield det

    def _next_ready(self):
        try:
            return self.outbox.get_nowait()
        except queue.Empty:
            return _NOTHING

    def _next(self, on_wait: Callable[[], None] | None):
        """The next detection (None at the end), or None after abandoning a chain silent for the frame timeout."""
        waited = 0.0
        while waited < self.timeout_s:
            try:
                return self.outbox.get(timeout=min(PROGRESS_POLL_S, self.timeout_s - waited))
            except queue.Empty:
                waited += PROGRESS_POLL_S
                if on_wait is not None:
                    on_wait()
        self.abandon()
        return None


def _unfinished(info: dict, reason: str, image: np.ndarray | None = None) -> Detection:
    """A candidate without a board, for `reason` (its image size when the image is at hand)."""
    size = (image.shape[1], image.shape[0]) if image is not None else (0, 0)
    return Detection(label=info["label"], source=info["source"], frame_index=info.get("frame_index"),
                     t_video_s=info.get("t_video_s"), image_size=size, reason=reason)


def _timed_out(timeout_s: float) -> str:
    return f"detection took longer than {timeout_s:g} s; skipped"


def detect_many(frames: Iterable[FrameItem], board_size: tuple[int, int],
                settings: DetectorSettings = DetectorSettings(), workers: int | None = None,
                on_progress: Callable[[int], None] | None = None) -> Iterator[Detection]:
    """Search (and track) in a stream of frames on `workers` threads (default: all cores); yields one Detection
    per candidate frame, in input order. `on_progress(n)`, on the caller's thread: n candidates are finished,
    returned or not (the parts of a clip finish out of order), called as n grows and every PROGRESS_POLL_S while
    the stream waits for a chain (an exception it raises, a cancel, ends the stream).

    A frame whose description has no `track` key (a still image) is one job (`detect.detect_board`). A video's
    frames (`track` in their description) go to one `_Chain` that tracks them in order on its own thread; a frame
    with `track: False` starts a new chain. An item whose description has a `part` (an iterator of such frames,
    one part of a clip decoded in parts: `sources.iter_gray_frames`) is one chain that decodes and tracks them
    on its own thread. At most 2 x workers jobs are in flight and a chain holds at most
    CHAIN_QUEUE frames, so a long video never sits in memory. A frame given as None (unreadable) yields a
    Detection with its reason taken from the description's "reason" key. Work that has not finished
    `settings.frame_timeout_s` after the caller started waiting for it is reported as timed out and the stream
    moves on (OpenCV cannot be interrupted: its thread finishes in the background).
    """
    with opencv_single_threaded():  # the pool's threads are the parallelism (core/threads.py)
        yield from _detect_stream(frames, board_size, settings, workers, on_progress)


def _detect_stream(frames, board_size, settings, workers, on_progress) -> Iterator[Detection]:
    workers = workers or max(1, os.cpu_count() or 1)
    timeout_s = settings.frame_timeout_s
    pending: deque = deque()  # in input order: (info, Future) of a still image, or a _Chain
    chains: dict = {}  # the chains being fed, by (video, part): a video decoded in two parts has two
    returned = [0, 0]  # detections returned, and the finished count last reported

    def report(waiting: bool = False) -> None:
        """`on_progress` as the finished count grows, and every poll while waiting (its caller checks for a
        cancel there)."""
        finished = returned[0] + sum(c.done - c.taken for c in pending if isinstance(c, _Chain))
        if on_progress is not None and (finished > returned[1] or waiting):
            returned[1] = max(returned[1], finished)
            on_progress(returned[1])

    def drain(wait: bool) -> Iterator[Detection]:
        """The detections at the head of `pending`, in order: finished jobs and what the chains have done; with
        `wait`, every job but the chain still being fed is waited for."""
        while pending:
            head = pending[0]
            if isinstance(head, _Chain):
                feeding = any(head is c for c in chains.values())
                yield from head.take(wait and not feeding, lambda: report(waiting=True))
                if feeding or not head.finished:
                    return
            else:
                info, future = head
                if not wait and not future.done():
                    return
                try:
                    yield future.result(timeout=timeout_s)
                except FutureTimeout:
                    yield _unfinished(info, _timed_out(timeout_s))
            pending.popleft()

    def reported(detections: Iterator[Detection]) -> Iterator[Detection]:
        for det in detections:
            returned[0] += 1
            report()
            yield det

    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="board-detect")
    try:
        for item in frames:
            info, image = item
            if "part" in info:  # a part of a video: decoded and tracked on its own chain's thread
                pending.append(_Chain(pool, board_size, settings, frames=info["part"]))
            elif "track" in info:  # a video frame: tracked in order by its video's (part's) chain
                key = (info["source"], info.get("chain", 0))
                chain = chains.get(key)
                if chain is None or not info["track"] or chain.abandoned:
                    if chain is not None:
                        chain.close()
                    for other in [k for k in chains if k[0] != key[0]]:  # another video: its chains are done
                        chains.pop(other).close()
                    chain = chains[key] = _Chain(pool, board_size, settings)
                    pending.append(chain)
                if not chain.feed(item):  # stuck: this frame is lost, the next starts a new chain
                    if info.get("candidate", True):
                        pending.append((info, _done(_unfinished(info, _timed_out(timeout_s)))))
            else:
                for chain in chains.values():
                    chain.close()
                chains.clear()
                job = (pool.submit(detect_board, image, board_size, settings, info["label"], info["source"],
                                   info.get("frame_index"), info.get("t_video_s"))
                       if image is not None else
                       _done(_unfinished(info, info.get("reason", "unreadable"))))
                pending.append((info, job))
            yield from reported(drain(wait=False))
            while len(pending) > 2 * workers:  # too much in flight: wait for the oldest (not for a chain being fed)
                before = len(pending)
                yield from reported(drain(wait=True))
                if len(pending) == before:
                    break
        for chain in chains.values():
            chain.close()
        chains.clear()
        yield from reported(drain(wait=True))
    finally:
        for job in pending:  # the caller stopped early (an error, a cancel): no thread waits for frames
            if isinstance(job, _Chain):
                job.abandon()
        pool.shutdown(wait=False, cancel_futures=True)


def _done(det: Detection) -> Future:
    future: Future = Future()
    future.set_result(det)
    return future


