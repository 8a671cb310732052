"""A small independent MP4 writer for the telemetry tests: adds a timed-metadata track ('gpmd' as GoPro writes
it, or 'camm') to an MP4 that PyAV wrote, box by box (ISO/IEC 14496-12), without re-encoding the video.

Independent of `core.telemetry` on purpose: Georig reads the result through FFmpeg's demuxer, mapillary_tools
through its own box parser, so a mistake here shows up as a disagreement rather than being shared.

Layout: PyAV writes [ftyp][free][mdat][moov]. The new samples go into a second `mdat` inserted before `moov`
(the first mdat does not move, so the video's chunk offsets stay right) and a new `trak` is appended to `moov`.
"""
from __future__ import annotations

import struct
from pathlib import Path


_MP4_EPOCH_OFFSET_S = 2082844800  # seconds from 1904-01-01 (the MP4 epoch) to 1970-01-01


def _box(kind: bytes, payload: bytes) -> bytes:
    return struct.pack(">I", 8 + len(payload)) + kind + payload


def _full_box(kind: bytes, version: int, flags: int, payload: bytes) -> bytes:
    return _box(kind, struct.pack(">I", (version << 24) | flags) + payload)


def _top_level_boxes(data: bytes) -> list[tuple[bytes, int, int]]:
    """(type, start, end) of each top-level box."""
    boxes, offset = [], 0
    while offset < len(data):
        size, kind = struct.unpack_from(">I4s", data, offset)
        if size == 1:
            size = struct.unpack_from(">Q", data, offset + 8)[0]
        elif size == 0:
            size = len(data) - offset
        boxes.append((kind, offset, offset + size))
        offset += size
    return boxes


def _children(data: bytes, start: int, end: int) -> list[tuple[bytes, int, int]]:
    out, offset = [], start
    while offset < end:
        size, kind = struct.unpack_from(">I4s", data, offset)
        out.append((kind, offset, offset + size))
        offset += size
    return out


def _sample_entry(codec: bytes) -> bytes:
    body = b"\x00" * 6 + struct.pack(">H", 1)  # reserved, data_reference_index
    if codec == b"gpmd":
        body += b"\x00" * 4  # GoPro's (and FFmpeg's) gpmd entry carries 4 reserved bytes more
    return _box(codec, body)


def _trak(track_id: int, codec: bytes, handler_name: str, sizes: list[int], deltas: list[int], timescale: int,
          movie_timescale: int, chunk_offset: int) -> bytes:
    duration = sum(deltas)
    matrix = struct.pack(">9I", 0x10000, 0, 0, 0, 0x10000, 0, 0, 0, 0x40000000)
    tkhd = _full_box(b"tkhd", 0, 0x3, struct.pack(">IIIII", 0, 0, track_id, 0,
                                                  duration * movie_timescale // timescale)
                     + b"\x00" * 8 + struct.pack(">hhhH", 0, 0, 0, 0) + matrix + struct.pack(">II", 0, 0))
    mdhd = _full_box(b"mdhd", 0, 0, struct.pack(">IIIIHH", 0, 0, timescale, duration, 0x55C4, 0))
    hdlr = _full_box(b"hdlr", 0, 0, struct.pack(">I4s12x", 0, b"meta") + handler_name.encode() + b"\x00")
    runs: list[list[int]] = []
    for delta in deltas:
        if runs and runs[-1][1] == delta:
            runs[-1][0] += 1
        else:
            runs.append([1, delta])
    stts = _full_box(b"stts", 0, 0, struct.pack(">I", len(runs)) + b"".join(struct.pack(">II", *r) for r in runs))
    stsc = _full_box(b"stsc", 0, 0, struct.pack(">IIII", 1, 1, len(sizes), 1))
    stsz = _full_box(b"stsz", 0, 0, struct.pack(">II", 0, len(sizes)) + b"".join(struct.pack(">I", s) for s in sizes))
    stco = _full_box(b"stco", 0, 0, struct.pack(">II", 1, chunk_offset))
    stsd = _full_box(b"stsd", 0, 0, struct.pack(">I", 1) + _sample_entry(codec))
    stbl = _box(b"stbl", stsd + stts + stsc + stsz + stco)
    dinf = _box(b"dinf", _full_box(b"dref", 0, 0, struct.pack(">I", 1) + _full_box(b"url ", 0, 1, b"")))
    minf = _box(b"minf", _full_box(b"nmhd", 0, 0, b"") + dinf + stbl)
    return _box(b"trak", tkhd + _box(b"mdia", mdhd + hdlr + minf))


def add_data_track(video_mp4: str | Path, out_mp4: str | Path, codec: bytes, samples: list[bytes],
                   deltas: list[int], timescale: int = 1000, handler_name: str | None = None,
                   creation_time_utc: float | None = None) -> Path:
    """Write `out_mp4`: `video_mp4` plus a track of `samples` (bytes each), sample i lasting `deltas[i]`
    units of `timescale`, the first starting at time 0. `codec` b"gpmd" (handler name 'GoPro MET', as GoPro
    cameras write it) or b"camm" ('CameraMetadataMotionHandler')."""
    if handler_name is None:
        handler_name = "GoPro MET" if codec == b"gpmd" else "CameraMetadataMotionHandler"
    data = Path(video_mp4).read_bytes()
    boxes = _top_level_boxes(data)
    kinds = [kind for kind, _, _ in boxes]
    if kinds[-1] != b"moov":
        raise ValueError(f"{video_mp4}: moov is not the last box ({kinds})")
    _, moov_start, moov_end = boxes[-1]
    moov_children = _children(data, moov_start + 8, moov_end)
    mvhd = next((s, e) for k, s, e in moov_children if k == b"mvhd")
    version = data[mvhd[0] + 8]
    timescale_at = mvhd[0] + 12 + (16 if version == 1 else 8)
    movie_timescale = struct.unpack_from(">I", data, timescale_at)[0]
    next_id_at = mvhd[1] - 4
    track_id = struct.unpack_from(">I", data, next_id_at)[0]
    payload = b"".join(samples)
    mdat = _box(b"mdat", payload)
    chunk_offset = moov_start + 8
    trak = _trak(track_id, codec, handler_name, [len(s) for s in samples], deltas, timescale, movie_timescale,
                 chunk_offset)
    moov_body = bytearray(data[moov_start + 8:moov_end])
    struct.pack_into(">I", moov_body, next_id_at - moov_start - 8, track_id + 1)
    if creation_time_utc is not None:
        if version != 0:
            raise ValueError("creation_time: only a version 0 mvhd is patched")
        struct.pack_into(">I", moov_body, mvhd[0] + 12 - moov_start - 8, int(creation_time_utc) + _MP4_EPOCH_OFFSET_S)
    out = data[:moov_start] + mdat + _box(b"moov", bytes(moov_body) + trak)
    Path(out_mp4).write_bytes(out)
    return Path(out_mp4)
