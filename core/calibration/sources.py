"""Calibration inputs: image files, folders of images or videos, and videos (decoded in memory, never to disk),
and `calibrate(paths, ...)`, the thin wrapper that reads them and calls the computation on frames
(`pipeline.calibrate_frames`).

`expand_sources(paths)` turns what the user named into a sorted list of image and video files;
`iter_gray_frames(files, sample_fps, progress)` yields `(description, gray uint8 image | None)` for every
candidate frame: every image, and for videos the decoded frames nearest to a regular grid of `sample_fps` per
second (PTS-based, so variable-frame-rate clips are right; every frame is decoded, B-frames included), never
more than MAX_CANDIDATES_PER_VIDEO per video (a long clip is sampled more sparsely); `sample_fps=None` keeps every
frame. A video's board is followed through its decoded frames (`track.detect_many`: searched where there is no
track, tracked from the frames before elsewhere): the board moves little from one frame to the next, and
tracking costs a quarter of a search. An image that cannot
be decoded is yielded as None with a reason and a warning on `progress`, so one corrupt file among good ones is
skipped, not fatal. Every source is opened read-only. `CandidateFrames(files, sample_fps, progress)` is the same
stream as a re-iterable with a length (each pass decodes again; `len` probes videos without decoding).
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Iterator, Sequence

import cv2
import numpy as np

from core.calibration.detect import DetectorSettings
from core.calibration.defaults import DEFAULT_MAX_VIEWS, DEFAULT_VIDEO_SAMPLE_FPS
from core.calibration.pipeline import CalibrationResult, calibrate_frames, check_board
from core.errors import GeorigInputError
from core.fileio.kinds import IMAGE_SUFFIXES
from core.progress import Progress, ensure_progress
from core.video.reader import VIDEO_SUFFIXES, frame_indices_at_rate, iter_frames, iter_frames_near, probe



def is_video(path: Path) -> bool:
    return path.suffix.lower() in VIDEO_SUFFIXES


def is_image(path: Path) -> bool:
    return path.suffix.lower() in IMAGE_SUFFIXES


def expand_sources(paths: Sequence[str | Path]) -> list[Path]:
    """Files to calibrate from: images and videos as given, folders expanded (sorted, not recursive)."""
    files: list[Path] = []
    for raw in paths:
        path = Path(raw)
        if path.is_dir():
            inside = sorted(p for p in path.iterdir() if p.is_file() and (is_image(p) or is_video(p)))
            if not inside:
                raise GeorigInputError("folder holds no images or videos "
                                       f"({', '.join(IMAGE_SUFFIXES + VIDEO_SUFFIXES)})", path)
            files.extend(inside)
        elif path.is_file():
            if not (is_image(path) or is_video(path)):
                raise GeorigInputError("not an image or a video (unknown file type)", path)
            files.append(path)
        else:
            raise GeorigInputError("file not found", path)
    if not files:
        raise GeorigInputError("no calibration images or videos given")
    return files


def read_gray(path: Path) -> np.ndarray | None:
    """An image file as gray uint8, or None when it cannot be decoded (read-only; any size or bit depth)."""
    data = np.fromfile(str(path), dtype=np.uint8)
    if data.size == 0:
        return None
    image = cv2.imdecode(data, cv2.IMREAD_GRAYSCALE)
    return image


# A long video is sampled more sparsely so that it never yields more candidates than this (the final solve keeps
# at most DEFAULT_MAX_VIEWS views; a 10-minute clip at 15 per second would otherwise cost 9,000 of them).
MAX_CANDIDATES_PER_VIDEO = 1500


def video_candidates(frame_times_s: np.ndarray, sample_fps: float | None,
                     max_candidates: int = MAX_CANDIDATES_PER_VIDEO) -> np.ndarray | None:
    """Indices of the candidate frames of one video: `sample_fps` per second, lowered so that at most
    `max_candidates` are taken. `sample_fps=None` is the user's explicit "every frame": None, no cap."""
    if sample_fps is None:
        return None
    times = np.asarray(frame_times_s)
    span = float(times[-1] - times[0]) if times.size > 1 else 0.0
    if span > 0:
        sample_fps = min(sample_fps, (max_candidates - 1) / span)
    return frame_indices_at_rate(times, sample_fps)


def _probed(path: Path, probed: dict | None):
    """`probe(path)`, kept in `probed` (path -> VideoInfo) when given: one probe per clip for counting and
    reading (a 20 s clip's packets take 10 ms to list, a long clip's more)."""
    if probed is None:
        return probe(path)
    if path not in probed:
        probed[path] = probe(path)
    return probed[path]


def count_candidates(files: Sequence[Path], sample_fps: float | None, probed: dict | None = None) -> int:
    """How many frames `iter_gray_frames` will yield, at most (videos probed from their packets, not decoded;
    two samples whose nearest decoded frame is the same yield it once). `probed`: see `_probed`."""
    total = 0
    for path in files:
        if is_video(path):
            info = _probed(path, probed)
            keep = video_candidates(info.frame_times_s, sample_fps)
            total += info.frame_count if keep is None else len(keep)
        else:
            total += 1
    return total


def iter_gray_frames(files: Sequence[Path], sample_fps: float | None = None, progress: Progress | None = None,
                     track: bool = True, probed: dict | None = None) -> Iterator[tuple[dict, np.ndarray | None]]:
    """Candidate frames with their description (`label`, `source`, `frame_index`, `t_video_s`, `reason`, and
    for video frames, when `track`: `track`, False for a video's first frame and True for the others, which
    `track.detect_many` follows the board through in order, and `candidate`, False for the decoded frames
    between candidates, which only carry the track). A tracked clip cut in parts (`split_times`) yields one item
    per part instead, `({label, source, chain, part}, None)`: `part` iterates that part's frames as above,
    decoding them where it is consumed (`track.detect_many`: on the part's own thread). `track=False`: every
    candidate searched on its own, and no frames between candidates. `probed`: see `_probed`."""
    progress = ensure_progress(progress)
    for path in files:
        if is_video(path):
            info = _probed(path, probed)
            keep = video_candidates(info.frame_times_s, sample_fps)
            yield from _video_items(path, info, keep, track, progress)
        else:
            image = read_gray(path)
            description = {"label": path.name, "source": str(path), "frame_index": None, "t_video_s": None}
            if image is None:
                progress.warn(f"{path}: cannot decode this image; skipped")
                description["reason"] = "unreadable image (corrupt or not an image)"
            yield description, image


# A tracked clip is decoded in parts at once (cut at keyframes), each part decoded and tracked on its own thread
# (`track.detect_many`), so that the cores stay busy. The parts are chosen to balance the cores: the wall time is
# about the larger of the longest part and the clip's share per core, and each part costs a track start (two
# searches) and a thread. Measured (`track.detect_many`, medians of 5-6 runs, 2 cores):
# - the bench's 1280x960 clip, keyframes at 0, 8.2 and 16.6 s (`bench/calibrate_video.py --parts`): one part
#   (decoded by the caller, tracked beside it) 1.01 s of wall time, two parts (41 and 59 %) 0.91 s, three (41, 42,
#   17 %) 0.86 s (on the quiet machine; 1.58 / 1.36 / 1.21-1.26 s when it ran slow);
# - the same clip re-encoded with a keyframe every second (a scratch copy): two parts 0.88 s, three 0.98 s, four
#   0.91 s, six 0.98 s.
MAX_PARTS = 4
MIN_PART_S = 2.0  # a part's track starts with two searches: shorter parts are not worth it


def split_times(info, cores: int | None = None) -> list[float]:
    """The keyframe times (s) where the clip is cut into parts for `cores` (default: this machine's): for 2 up
    to MAX_PARTS parts, the keyframes nearest the even cuts; a cut is taken when it lowers the larger of the
    longest part and the clip's share per core by more than 5 %, no cut when no part would be MIN_PART_S long."""
    cores = cores or os.cpu_count() or 1
    keyframes = np.asarray(info.keyframe_times_s if info.keyframe_times_s is not None else [], dtype=np.float64)
    if info.frame_count < 2 or keyframes.size < 2 or cores < 2:
        return []
    t0, t1 = float(info.frame_times_s[0]), float(info.frame_times_s[-1])
    share = (t1 - t0) / cores
    best: list[float] = []
    best_wall = t1 - t0
    for parts in range(2, MAX_PARTS + 1):
        ideal = t0 + (t1 - t0) * np.arange(1, parts) / parts
        cuts = sorted({float(keyframes[np.argmin(np.abs(keyframes - t))]) for t in ideal})
        lengths = np.diff([t0] + cuts + [t1])
        if len(cuts) != parts - 1 or np.any(lengths < MIN_PART_S):
            continue
        wall = max(float(lengths.max()), share)
        if wall < 0.95 * best_wall:
            best, best_wall = cuts, wall
    return best


def _described(path: Path, frame) -> dict:
    """A video frame's description (detect.FrameItem's): label, source, frame index and PTS time."""
    return {"label": f"{path.name}#{frame.index}", "source": str(path), "frame_index": frame.index,
            "t_video_s": float(frame.t_video_s)}


def _video_items(path: Path, info, keep, track: bool, progress: Progress) -> Iterator[tuple[dict, np.ndarray]]:
    """A video's candidate frames (and, when tracking, the frames between them), as `iter_gray_frames` says.

    FFmpeg's own threads off: they cost 0.1-0.25 s more CPU for a 600-frame 1280x960 clip at the same wall time
    (measured here). A sampled clip yields the
    frame nearest each sample. Non-reference B-frames are decoded too: skipping them left a clip coded I B B P a
    third of its views, and over 9 such rendered clips Georig's p95 from the truth was 0.082 px at the median
    (worst 0.239) and further than the naive loop on 6; decoding them, 0.035 px (worst 0.172), further on 3
    (`bench/calibrate_video.py --versus-naive-seeds 9 --b-frames 2`), at a third more decoding. Video frames are
    the decoded luma as
    it is (no conversion to full-range gray: the detector and cornerSubPix do not depend on the gray scale, and
    the conversion cost 1.2 ms a frame in this loop, more than tracking the board). A tracked clip with
    keyframes where it can be cut (`split_times`) is yielded as its parts, one item each (`part`: the part's frames,
    decoded where the item is consumed, `chain`: its number), each its own track; a clip in one part is decoded
    here (the tracker works beside it on its own thread)."""
    if keep is None or not track:
        frames = (iter_frames(path, gray=True, progress=progress, threads=False, luma=True) if keep is None
                  else iter_frames_near(path, info.frame_times_s, keep, gray=True, progress=progress, luma=True,
                                        skip_nonref=False))
        for k, frame in enumerate(frames):
            description = _described(path, frame)
            if track:
                description.update(track=k > 0, candidate=True)
            yield description, frame.image
        return
    cuts = split_times(info)
    segments = list(zip([None] + cuts, cuts + [None]))

    def part(chain: int, segment) -> Iterator[tuple[dict, np.ndarray]]:
        frames = iter_frames_near(path, info.frame_times_s, keep, gray=True, progress=progress, every=True,
                                  luma=True, segment_s=segment, skip_nonref=False)
        for k, frame in enumerate(frames):
            yield {**_described(path, frame), "track": k > 0, "candidate": frame.sampled, "chain": chain}, frame.image

    if len(segments) == 1:
        yield from part(0, segments[0])
        return
    for chain, segment in enumerate(segments):  # each part decoded and tracked on its own thread (track.py)
        yield {"label": f"{path.name} part {chain + 1}", "source": str(path), "chain": chain,
               "part": part(chain, segment)}, None


class CandidateFrames:
    """The candidate frames of `files` (`iter_gray_frames`), iterable more than once, with their count (each
    video probed once for both)."""

    def __init__(self, files: Sequence[Path], sample_fps: float | None = None, progress: Progress | None = None,
                 track: bool = True):
        self.files, self.sample_fps, self.progress, self.track = list(files), sample_fps, progress, track
        self.probed: dict = {}

    def __len__(self) -> int:
        return count_candidates(self.files, self.sample_fps, self.probed)

    def __iter__(self) -> Iterator[tuple[dict, np.ndarray | None]]:
        return iter_gray_frames(self.files, self.sample_fps, self.progress, self.track, self.probed)


def calibrate(sources: Sequence[str | Path], board_size: tuple[int, int], square_m: float, model: str = "pinhole",
              progress: Progress | None = None, max_views: int = DEFAULT_MAX_VIEWS,
              sample_fps: float | None = DEFAULT_VIDEO_SAMPLE_FPS, detector: DetectorSettings | None = None,
              workers: int | None = None, cross_validate: bool = True) -> CalibrationResult:
    """Calibrate one camera from images, folders and videos (`expand_sources`) of a `board_size = (cols, rows)`
    inner-corner board with squares of `square_m` metres; videos sampled at `sample_fps` (None: every frame).
    The board is checked before any file is read; the rest is `pipeline.calibrate_frames`."""
    check_board(model, board_size, square_m)
    frames = CandidateFrames(expand_sources(sources), sample_fps, progress)
    return calibrate_frames(frames, board_size, square_m, model, progress=progress, max_views=max_views,
                            detector=detector, workers=workers, cross_validate=cross_validate)


def read_frame_gray(source: str | Path, frame_index: int | None) -> np.ndarray | None:
    """One frame again (for previews): an image file, or frame `frame_index` of a video."""
    path = Path(source)
    if frame_index is None:
        return read_gray(path)
    for frame in iter_frames(path, keep=[frame_index], gray=True):
        return frame.image
    return None
