"""Read videos with PyAV: probe without decoding, and stream decoded frames with their PTS times.

Times are seconds from the start of the stream (`t_video`), taken from each frame's PTS, so variable frame rate
clips are right. `duration_s` is the end of the last frame (its PTS plus its duration), the `duration` of the
paper's Eq. 5.

A truncated or damaged file (a copy cut short, a card pulled out) can still carry the container's index of the
whole recording (MP4 `moov` at the front, Matroska's Duration): then fewer frames can be read than the index
lists. `probe` compares the two; for such a clip `damage` says so (frames readable vs the index) and
`duration_s` is the index's, because the file time was set when the recording ended: the mtime rule
start = end - duration must not move the clock by the part that is missing.
"""
from __future__ import annotations

import datetime as dt
import os
from bisect import bisect_left
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator

import av
import cv2
import numpy as np

from core.errors import GeorigInputError
from core.progress import Progress, ensure_progress

VIDEO_SUFFIXES = (".mp4", ".mov", ".m4v", ".mkv", ".avi", ".mts", ".ts", ".webm")


@dataclass(frozen=True)
class VideoInfo:
    path: Path
    width: int
    height: int
    codec: str
    frame_count: int
    frame_times_s: np.ndarray      # (N,) PTS of every frame in presentation order, seconds from stream start
    duration_s: float              # end of the last frame, seconds from stream start
    mtime_utc: float               # file modification time, POSIX seconds (UTC)
    creation_time: dt.datetime | None  # container `creation_time` tag, timezone-aware UTC, if present
    damage: str | None = None      # truncated or damaged: what can be read vs what the container's index lists
    readable_duration_s: float | None = None  # end of the last readable frame when `damage` (else duration_s)
    keyframe_times_s: np.ndarray | None = None  # PTS of the keyframes (where decoding can start), seconds

    @property
    def nominal_fps(self) -> float:
        if self.frame_count < 2:
            return float("nan")
        return (self.frame_count - 1) / float(self.frame_times_s[-1] - self.frame_times_s[0])


@dataclass
class DecodedFrame:
    index: int          # index in presentation order
    t_video_s: float    # PTS in seconds from stream start
    image: np.ndarray   # HxWx3 BGR uint8, or HxW uint8 when decoded as gray
    sampled: bool = True  # `iter_frames_near(every=True)`: chosen for a target (False: a frame between them)


def _open(path: Path):
    try:
        return av.open(str(path), mode="r")
    except FileNotFoundError:
        raise GeorigInputError("file not found", path) from None
    except (av.error.FFmpegError, OSError, UnicodeDecodeError) as exc:
        raise unreadable_video(exc, path) from None


def _short(exc: Exception) -> str:
    """FFmpeg's own words for an error, without PyAV's "[Errno 1094995529] ...: 'path'" around them."""
    if isinstance(getattr(exc, "strerror", None), str) and exc.strerror:
        return exc.strerror[:200]
    return str(exc).splitlines()[0][:200] if str(exc) else type(exc).__name__


def unreadable_video(exc: Exception, path: str | Path) -> GeorigInputError:
    """The one line for a file FFmpeg cannot open: an empty file, an MP4 cut off before its index was written
    (a camera that lost power: no `moov` box), or FFmpeg's reason."""
    path = Path(path)
    try:
        size = path.stat().st_size
        with open(path, "rb") as handle:
            boxes = _top_level_mp4_boxes(handle, size)
    except OSError:
        return GeorigInputError(f"not a readable video ({_short(exc)})", path)
    if size == 0:
        return GeorigInputError("empty file (0 bytes), not a video", path)
    if boxes and boxes[0] == b"ftyp" and b"moov" not in boxes:
        return GeorigInputError("a truncated MP4: it has no index ('moov' box), so the recording was cut off before "
                                "the camera finished the file; no frame can be placed in time", path)
    return GeorigInputError(f"not a readable video ({_short(exc)})", path)


def _top_level_mp4_boxes(handle, size: int, limit: int = 64) -> list[bytes]:
    """The types of an ISO BMFF file's top-level boxes (8-byte headers, 64-bit sizes), read by hand because
    FFmpeg refuses the very files this is for; stops at the first header that does not fit the file."""
    boxes, offset = [], 0
    while offset + 8 <= size and len(boxes) < limit:
        handle.seek(offset)
        header = handle.read(16)
        length, kind = int.from_bytes(header[:4], "big"), header[4:8]
        if length == 1 and len(header) == 16:
            length = int.from_bytes(header[8:16], "big")
        elif length == 0:
            length = size - offset
        if length < 8 or not kind.isalnum():
            break
        boxes.append(kind)
        offset += length
    return boxes


def _video_stream(container, path: Path):
    if not container.streams.video:
        raise GeorigInputError("has no video stream", path)
    return container.streams.video[0]


def frame_size(path: str | Path) -> tuple[int, int]:
    """(width, height) in px of a video's frames, from its header only (no packet is read)."""
    path = Path(path)
    with _open(path) as container:
        context = _video_stream(container, path).codec_context
        return int(context.width), int(context.height)


def _stream_start(stream) -> int:
    return stream.start_time if stream.start_time is not None else 0


def probe(path: str | Path) -> VideoInfo:
    """Size, codec, every frame's PTS and the duration, read from the packets (no decoding)."""
    path = Path(path)
    container = _open(path)
    try:
        stream = _video_stream(container, path)
        tb = float(stream.time_base)
        start = _stream_start(stream)
        pts, ends, keyframes = [], [], []
        read_error = None
        try:
            for packet in container.demux(stream):
                if packet.pts is None or packet.size == 0:
                    continue
                pts.append(packet.pts)
                ends.append(packet.pts + (packet.duration or 0))
                if packet.is_keyframe:
                    keyframes.append(packet.pts)
        except av.error.FFmpegError as exc:
            if not pts:
                raise GeorigInputError(f"cannot read the video packets ({_short(exc)})", path) from None
            read_error = _short(exc)
        if not pts:
            raise GeorigInputError("has no video frames", path)
        order = np.sort(np.asarray(pts, dtype=np.int64))
        times = (order - start) * tb
        if len(times) > 1:
            last_duration = (max(ends) - max(pts)) * tb or float(np.median(np.diff(times)))
        else:
            last_duration = (max(ends) - max(pts)) * tb
        readable = float(times[-1] + last_duration)
        index_frames, index_duration = _index_of(container, stream)
        damage = _damage(len(times), readable, index_frames, index_duration, last_duration, read_error)
        try:
            mtime = os.stat(path).st_mtime
        except OSError as exc:
            raise GeorigInputError(f"cannot read: {exc.strerror or exc}", path) from None
        return VideoInfo(path=path, width=stream.codec_context.width, height=stream.codec_context.height,
                         codec=stream.codec_context.name, frame_count=len(times), frame_times_s=times,
                         duration_s=index_duration if damage and index_duration else readable,
                         mtime_utc=mtime, creation_time=_creation_time(container, stream), damage=damage,
                         readable_duration_s=readable,
                         keyframe_times_s=(np.sort(np.asarray(keyframes, dtype=np.int64)) - start) * tb)
    finally:
        container.close()


# Containers whose duration is written from an index (not estimated from the bit rate, as MPEG-TS's is).
_INDEXED_FORMATS = ("mov", "mp4", "m4a", "3gp", "matroska", "webm")


def _index_of(container, stream) -> tuple[int | None, float | None]:
    """(frame count, duration in s) of the video stream as the container's index lists them, where it does."""
    names = set((container.format.name or "").split(","))
    if not names & set(_INDEXED_FORMATS):
        return None, None
    frames = int(stream.frames) if stream.frames else None
    if stream.duration:
        duration = float(stream.duration * stream.time_base)
    elif container.duration:
        duration = container.duration / av.time_base
    else:
        duration = None
    return frames, duration


def _damage(readable_frames: int, readable_s: float, index_frames: int | None, index_s: float | None,
            frame_s: float, read_error: str | None) -> str | None:
    """What is wrong with a clip whose readable packets fall short of its index (None when nothing is)."""
    short_of_frames = index_frames is not None and readable_frames < index_frames
    # Two frame intervals and 1 % of slack: containers round the duration and may count the last frame's.
    short_of_time = index_s is not None and readable_s < index_s - max(2 * frame_s, 0.01 * index_s)
    if not (short_of_frames or short_of_time or read_error):
        return None
    listed = []
    if index_frames is not None:
        listed.append(f"{index_frames} frames")
    if index_s is not None:
        listed.append(f"{index_s:.3f} s")
    against = f" of the {', '.join(listed)} its index lists" if listed else ""
    why = f"; read error: {read_error}" if read_error else ""
    return (f"truncated or damaged: {readable_frames} frames ({readable_s:.3f} s) readable{against}{why}")


def _creation_time(container, stream) -> dt.datetime | None:
    for tags in (container.metadata, stream.metadata):
        text = tags.get("creation_time") if tags else None
        if text:
            try:
                value = dt.datetime.fromisoformat(text.replace("Z", "+00:00"))
            except ValueError:
                continue
            return value if value.tzinfo else value.replace(tzinfo=dt.timezone.utc)
    return None


def iter_frames(path: str | Path, keep: Iterable[int] | None = None, gray: bool = False,
                progress: Progress | None = None, threads: bool = True, luma: bool = False,
                deblock: bool = True) -> Iterator[DecodedFrame]:
    """Decode a video once and yield the frames whose presentation index is in `keep` (all when None).

    `luma`: yield the decoded Y plane as it is (video range, no conversion: the fastest gray, for tracking) when
    the stream is YUV; other streams give `gray`. `gray` of an 8-bit limited-range YUV frame is its Y plane
    stretched to full range by a lookup table, the same values as swscale's gray (`to_ndarray(format="gray")`,
    which builds a new scaler context per frame: 1-4 ms a frame, against 0.5 ms for the table).

    `deblock=False` skips the codec's in-loop deblocking filter (FFmpeg's `skip_loop_filter=all`; H.264 and
    HEVC): about a fifth less decoding, at pixels a few grey levels off along block edges, an error that drifts
    until the next keyframe (mean 0.6-3, at most ~50 grey levels on bench/mark_propagation.py's clip). For
    tracking, never for images that are kept or exported.

    Frames are yielded in presentation order with their PTS time. A damaged stream ends the iteration after the
    last good frame with a warning on `progress` (the frames before the damage are kept).
    """
    wanted = None if keep is None else set(int(i) for i in keep)
    last_wanted = max(wanted) if wanted else None
    frames = _timed_frames(Path(path), ensure_progress(progress), threads=threads, deblock=deblock)
    try:
        for index, (frame, t_video_s) in enumerate(frames):
            if wanted is None or index in wanted:
                yield DecodedFrame(index=index, t_video_s=t_video_s, image=_image(frame, gray, luma))
            if last_wanted is not None and index >= last_wanted:
                break
    finally:
        frames.close()


def iter_frames_near(path: str | Path, frame_times_s: np.ndarray, targets: Iterable[int], gray: bool = False,
                     progress: Progress | None = None, every: bool = False, luma: bool = False,
                     segment_s: tuple[float | None, float | None] = (None, None),
                     skip_nonref: bool = True) -> Iterator[DecodedFrame]:
    """For each frame index in `targets`, the nearest frame in time that the decoder produces when it skips the
    non-reference frames (`skip_nonref`, FFmpeg's `skip_frame = NONREF`: B-frames nothing else is predicted from
    are not decoded; False: every frame decoded, each target its own frame), each yielded once, in presentation
    order, with its own index and PTS time (not the target's).

    For samplers that need some frame near each target and not that exact one: a clip with B-frames decodes fewer
    frames; a clip without them (every frame a reference) yields exactly `targets`.
    `frame_times_s` is `probe(path).frame_times_s` (every frame's PTS in presentation order): a decoded frame's
    index is the position of its PTS there. `every`: yield every decoded frame up to the last target's, those
    chosen for a target with `sampled=True` and the others `sampled=False` (for trackers that follow something
    through the frames between samples). `luma` as in `iter_frames`. `segment_s` (start, end): only the frames
    from `start` (a keyframe's time: decoding starts there) to before `end`, and the targets in that span, so
    that parts of a clip can be decoded in parallel. Damage ends the iteration as in `iter_frames`.
    """
    times = np.asarray(frame_times_s, dtype=np.float64)
    target_times = times[np.unique(np.asarray(list(targets), dtype=np.int64))]
    time_list = times.tolist()
    start_s, end_s = segment_s
    if start_s is not None:
        target_times = target_times[target_times >= start_s - 1e-6]
    if end_s is not None:
        target_times = target_times[target_times < end_s - 1e-6]
    if target_times.size == 0:
        return
    frames = _timed_frames(Path(path), ensure_progress(progress), threads=False, skip_nonref=skip_nonref,
                           start_s=start_s, end_s=end_s)

    def decoded(entry) -> DecodedFrame:
        index, t_video_s, frame, sampled = entry
        return DecodedFrame(index=index, t_video_s=t_video_s, image=_image(frame, gray, luma), sampled=sampled)

    previous, next_target, last_index = None, 0, -1
    try:
        for frame, t_video_s in frames:
            current = [_nearest_index(time_list, t_video_s), t_video_s, frame, False]
            while next_target < target_times.size and target_times[next_target] <= t_video_s:
                target = target_times[next_target]
                # The nearer of the decoded frames either side of the target; a tie takes the earlier one.
                pick = previous if previous is not None and target - previous[1] <= t_video_s - target else current
                if pick[0] != last_index:
                    pick[3] = True
                    last_index = pick[0]
                    if not every:
                        yield decoded(pick)
                next_target += 1
            if every and previous is not None:
                yield decoded(previous)
            if next_target == target_times.size:
                if every and current[3]:
                    yield decoded(current)
                return
            previous = current
        if previous is not None and previous[0] != last_index:  # targets after the last decoded frame
            previous[3] = True
            yield decoded(previous)
        elif every and previous is not None:
            yield decoded(previous)
    finally:
        frames.close()


def _nearest_index(times: list[float], t: float) -> int:
    """Index of the time in the sorted `times` nearest to `t` (a tie: the earlier). A list and `bisect`: it is
    called for every decoded frame, where `np.searchsorted`'s per-call overhead on a scalar showed in the
    tracking thread's profile."""
    i = min(max(bisect_left(times, t), 1), max(len(times) - 1, 1))
    return i - 1 if len(times) == 1 or abs(times[i - 1] - t) <= abs(times[i] - t) else i


def _timed_frames(path: Path, progress: Progress, threads: bool, skip_nonref: bool = False, deblock: bool = True,
                  start_s: float | None = None, end_s: float | None = None):
    """(frame, t_video_s) of every decoded frame in presentation order; damage ends it with a warning.
    `start_s` (a keyframe's time, `VideoInfo.keyframe_times_s`): decoding starts there (a seek), frames before
    it are not yielded; `end_s`: the frames from that time on are not decoded."""
    container = _open(path)
    try:
        stream = _video_stream(container, path)
        if threads:
            stream.thread_type = "AUTO"
        else:
            # One thread. PyAV's default is not that: slice threads on every core, which on the bench's 1280x960
            # clip cost 1.22 s of CPU against 0.86 s for one thread, for 0.07 s less wall time.
            stream.codec_context.thread_count = 1
        if skip_nonref:
            stream.codec_context.skip_frame = "NONREF"
        if not deblock:
            stream.codec_context.options = {"skip_loop_filter": "all"}   # read when the decoder opens
        tb = float(stream.time_base)
        start = _stream_start(stream)
        count, last_s = 0, None
        try:
            if start_s is not None and start_s > 0:
                container.seek(int(round(start_s / tb)) + start, stream=stream, backward=True, any_frame=False)
            for frame in container.decode(stream):
                if frame.pts is None:
                    continue
                t_video_s = (frame.pts - start) * tb
                if start_s is not None and t_video_s < start_s - 1e-6:
                    continue  # an open GOP's leading frames: they belong to the segment before
                if end_s is not None and t_video_s >= end_s - 1e-6:
                    break
                yield frame, t_video_s
                count, last_s = count + 1, float(t_video_s)
                progress.check()
        except av.error.FFmpegError as exc:
            where = (f"after frame {count}" if start_s is None or start_s <= 0 else
                     f"after {last_s:.2f} s" if last_s is not None else f"from {start_s:.2f} s")
            skipped = "later frames skipped" if end_s is None else f"the frames to {end_s:.2f} s skipped"
            progress.warn(f"{path}: video damaged {where} ({_short(exc)}); {skipped}")
    finally:
        container.close()


def _image(frame, gray: bool, luma: bool) -> np.ndarray:
    """A decoded frame as `iter_frames` yields it: the Y plane (`luma`), full-range gray or BGR uint8."""
    image = _luma(frame) if luma else _gray_from_luma(frame) if gray else None
    return image if image is not None else frame.to_ndarray(format="gray" if gray else "bgr24")


def _luma(frame) -> np.ndarray | None:
    """The Y plane of a YUV frame as an (h, w) uint8 array, None for other pixel formats: a view of the decoded
    frame when its rows are unpadded (it keeps the frame's three planes alive, 1.5 x the luma's size; a copy
    costs 0.3 ms a 1280x960 frame on the decoding thread, a sixth of the decode), else a copy."""
    if not frame.format.name.startswith(("yuv", "yuvj")):
        return None
    plane = frame.planes[0]
    rows = np.frombuffer(plane, dtype=np.uint8).reshape(-1, plane.line_size)
    return np.ascontiguousarray(rows[:frame.height, :frame.width])


# swscale's limited-range luma to full-range gray: (Y - 16) * 255 / 219, rounded and clipped.
_LIMITED_TO_FULL = np.clip(np.round((np.arange(256) - 16) * 255.0 / 219.0), 0, 255).astype(np.uint8)
_LIMITED_RANGE_8BIT = ("yuv420p", "yuv422p", "yuv444p", "nv12", "nv21")
_MPEG_RANGE = (0, 1)  # AVColorRange: unspecified (swscale reads it as limited) or MPEG (limited)


def _gray_from_luma(frame) -> np.ndarray | None:
    """Full-range gray from an 8-bit limited-range YUV frame's Y plane, None for other frames."""
    if frame.format.name not in _LIMITED_RANGE_8BIT or int(frame.color_range) not in _MPEG_RANGE:
        return None
    y = _luma(frame)
    return cv2.LUT(y, _LIMITED_TO_FULL)


def frame_indices_at_rate(frame_times_s: np.ndarray, fps: float, start_s: float | None = None,
                          end_s: float | None = None) -> np.ndarray:
    """Indices of the frames nearest to a regular grid of `fps` samples per second (PTS-based, VFR safe).

    The grid starts at the first frame (or `start_s`) and each target picks its nearest frame once.
    """
    times = np.asarray(frame_times_s, dtype=np.float64)
    if times.size == 0 or fps <= 0:
        return np.zeros(0, dtype=np.int64)
    t0 = times[0] if start_s is None else max(start_s, times[0])
    t1 = times[-1] if end_s is None else min(end_s, times[-1])
    if t1 < t0:
        return np.zeros(0, dtype=np.int64)
    targets = t0 + np.arange(int(np.floor((t1 - t0) * fps + 1e-9)) + 1) / fps
    idx = np.clip(np.searchsorted(times, targets), 1, len(times) - 1)
    nearest = np.where(np.abs(times[idx - 1] - targets) <= np.abs(times[idx] - targets), idx - 1, idx)
    if len(times) == 1:
        nearest = np.zeros_like(nearest)
    return np.unique(nearest)
