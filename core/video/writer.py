"""Encode frames to H.264 MP4 with PyAV (synthetic clips for the demo and the tests)."""
from __future__ import annotations

import os
from fractions import Fraction
from pathlib import Path
from typing import Iterable

import av
import numpy as np

# Microsecond time base: frame times given in seconds are kept to the microsecond (VFR clips).
_TIME_BASE = Fraction(1, 1_000_000)


def write_video(path: str | Path, frames: Iterable[np.ndarray], times_s: Iterable[float] | None = None,
                fps: float = 30.0, crf: int = 18, mtime_utc: float | None = None,
                creation_time_iso: str | None = None) -> Path:
    """Write BGR (HxWx3) or gray (HxW) uint8 frames as H.264 at presentation times `times_s` (seconds).

    Without `times_s` frames are spaced 1/fps. `mtime_utc` sets the file modification time afterwards (the
    paper's Eq. 5 reads it as the end of recording); `creation_time_iso` sets the container tag.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    times = None if times_s is None else iter(times_s)
    container = av.open(str(path), mode="w")
    if creation_time_iso:
        container.metadata["creation_time"] = creation_time_iso
    stream = None
    try:
        for index, image in enumerate(frames):
            if image.ndim == 2:
                image = np.repeat(image[:, :, None], 3, axis=2)
            if stream is None:
                stream = container.add_stream("libx264", rate=Fraction(fps).limit_denominator(1000))
                stream.width, stream.height = image.shape[1], image.shape[0]
                stream.pix_fmt = "yuv420p"
                stream.time_base = _TIME_BASE
                stream.codec_context.time_base = _TIME_BASE
                stream.options = {"crf": str(crf), "preset": "veryfast", "bf": "0"}
            frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format="bgr24")
            t = next(times) if times is not None else index / fps
            frame.pts = int(round(t / _TIME_BASE))
            frame.time_base = _TIME_BASE
            for packet in stream.encode(frame):
                container.mux(packet)
        if stream is not None:
            for packet in stream.encode():
                container.mux(packet)
    finally:
        container.close()
    if mtime_utc is not None:
        os.utime(path, (mtime_utc, mtime_utc))
    return path


def faststart_copy(source: str | Path, target: str | Path) -> Path:
    """Remux `source` into `target`'s container with its index first (MP4/MOV `moov` before the data, as many
    cameras write; Matroska writes its Duration at the front anyway): a copy of it cut short still lists every
    frame (what `core.video.reader.probe` checks a damaged clip against). No re-encoding."""
    target = Path(target)
    options = {"movflags": "faststart"} if target.suffix.lower() in (".mp4", ".mov", ".m4v") else {}
    with av.open(str(source)) as inp, av.open(str(target), "w", options=options) as out:
        stream = inp.streams.video[0]
        out_stream = out.add_stream_from_template(stream)
        for packet in inp.demux(stream):
            if packet.dts is None:
                continue
            packet.stream = out_stream
            out.mux(packet)
    return target
