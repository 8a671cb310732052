"""The packets of a video file's timed-metadata track (GoPro 'gpmd', CAMM 'camm'), by PTS, through PyAV.

FFmpeg demuxes such a track as a data stream (codec `bin_data` for gpmd, none for camm; the sample entry's
FourCC is not exposed by PyAV), so the track is recognised from its content: a GPMF payload starts with a
`DEVC` KLV, a CAMM sample with two zero bytes and a type 0..7 whose size matches. Times are on the video's own
timeline: seconds from the video stream's start, as `core.video.reader` times the frames.
"""
from __future__ import annotations

import functools
import struct
from dataclasses import dataclass
from pathlib import Path

import av
import numpy as np

from core.errors import GeorigInputError

GPMF_KIND = "gpmf"
CAMM_KIND = "camm"
# CAMM payload size (bytes after the 4-byte header) by type, from the CAMM spec.
CAMM_PAYLOAD_BYTES = {0: 12, 1: 8, 2: 12, 3: 12, 4: 12, 5: 24, 6: 56, 7: 12}


@dataclass
class DataTrack:
    """A metadata track's samples: `t_s[i]` the start of sample i on the video timeline (s), `duration_s[i]`
    its duration (s, 0 where the container gives none), `payloads[i]` its bytes."""

    path: Path
    kind: str                  # GPMF_KIND or CAMM_KIND
    stream_index: int
    handler_name: str
    t_s: np.ndarray
    duration_s: np.ndarray
    payloads: list[bytes]


def content_kind(payload: bytes) -> str | None:
    """GPMF_KIND, CAMM_KIND or None from a sample's first bytes."""
    if len(payload) >= 8 and payload[:4] == b"DEVC" and payload[4] == 0:
        return GPMF_KIND
    if len(payload) >= 4 and payload[:2] == b"\x00\x00":
        kind = struct.unpack_from("<H", payload, 2)[0]
        size = CAMM_PAYLOAD_BYTES.get(kind)
        if size is not None and len(payload) >= 4 + size and (len(payload) - 4) % size == 0:
            return CAMM_KIND
    return None


def _short(exc: Exception) -> str:
    return str(exc).splitlines()[0][:200] if str(exc) else type(exc).__name__


def read_data_track(path: str | Path) -> DataTrack | None:
    """The first data stream whose samples are GPMF or CAMM, or None when the file has none.
    `GeorigInputError` for a file FFmpeg cannot open or whose telemetry packets cannot be read.

    Demuxing reads the whole file (the track is interleaved with the video), and one run asks for a clip's
    track several times (its trajectory, its clock, its sync): the last few tracks are kept, keyed by the
    file's path, size and modification time."""
    path = Path(path)
    try:
        stat = path.stat()
    except OSError:
        return _read_data_track(path, None)
    return _read_data_track(path, (stat.st_size, stat.st_mtime_ns))


@functools.lru_cache(maxsize=4)
def _read_data_track(path: Path, version) -> DataTrack | None:
    try:
        container = av.open(str(path), mode="r")
    except (av.error.FFmpegError, OSError) as exc:
        from core.video.reader import unreadable_video

        raise unreadable_video(exc, path) from None
    try:
        video_start_s = 0.0
        if container.streams.video:
            video = container.streams.video[0]
            if video.start_time is not None:
                video_start_s = float(video.start_time * video.time_base)
        for stream in container.streams:
            if stream.type != "data":
                continue
            track = _read_stream(container, stream, path, video_start_s)
            if track is not None:
                return track
        return None
    finally:
        container.close()


def _read_stream(container, stream, path: Path, video_start_s: float) -> DataTrack | None:
    tb = float(stream.time_base)
    times, durations, payloads = [], [], []
    try:
        for packet in container.demux(stream):
            if packet.pts is None or packet.size == 0:
                continue
            times.append(packet.pts * tb - video_start_s)
            durations.append((packet.duration or 0) * tb)
            payloads.append(bytes(packet))
    except av.error.FFmpegError as exc:
        if not payloads:
            raise GeorigInputError(f"cannot read the telemetry track ({_short(exc)})", path) from None
    if not payloads:
        return None
    kinds = {content_kind(p) for p in payloads[:5]}
    kind = next((k for k in (GPMF_KIND, CAMM_KIND) if k in kinds), None)
    if kind is None:
        return None
    order = np.argsort(np.asarray(times), kind="stable")
    return DataTrack(path=path, kind=kind, stream_index=stream.index,
                     handler_name=str(stream.metadata.get("handler_name", "")),
                     t_s=np.asarray(times, dtype=np.float64)[order],
                     duration_s=np.asarray(durations, dtype=np.float64)[order],
                     payloads=[payloads[i] for i in order])
