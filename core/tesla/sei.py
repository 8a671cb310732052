"""Tesla's per-frame SEI telemetry (`SeiMetadata`), read from the video packets with PyAV's demuxer.

Layout (as in Tesla's public `teslamotors/dashcam` tools): before each frame's picture, one SEI NAL unit
(H.264 type 6) holding a "user data unregistered" message (payload type 5). After the NAL header, the payload
type and the payload size bytes come one or more `0x42` bytes, then `0x69`, then the protobuf message up to the
last byte before the RBSP trailing byte; emulation-prevention bytes (`00 00 03`) are removed from the protobuf
bytes. Other encoders write their own type-5 SEI (x264 writes its settings behind a 16-byte UUID): only the
`0x42...0x69` marker makes a message Tesla's.

The NAL units are split by hand (MP4 stores them length-prefixed, "AVCC"; the byte layout is fixed by the
H.264 spec and PyAV exposes packets, not NAL units). Each record is anchored to its packet's PTS, which is its
frame: records are never matched to frames by counting. Packets are streamed; only one small record per frame
is kept.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import av
import numpy as np
from google.protobuf.message import DecodeError

from core.errors import GeorigInputError
from core.progress import Progress, ensure_progress
from core.tesla.dashcam_pb2 import SeiMetadata

H264_NAL_SEI = 6
HEVC_NAL_PREFIX_SEI = 39
SEI_USER_DATA_UNREGISTERED = 5
TESLA_MARKER_FILL = 0x42
TESLA_MARKER_END = 0x69

ENCRYPTED_HINT = ("no 'ftyp' box: this looks like an encrypted Tesla recording (firmware 2026.20 and later "
                  "encrypt dashcam clips by default). Decrypt it with the padlock in the car's Dashcam app or on "
                  "Tesla's web dashcam viewer, and turn off Controls > Safety > Encrypt Dashcam Recordings "
                  "for future drives")
NO_SEI_HINT = ("has no Tesla SEI telemetry: clips carry it only from firmware 2025.44.25 on HW3 or newer, "
               "not while parked or in Sentry mode, and clips exported through Tesla's phone apps have it "
               "stripped; use the original file from the USB drive, or a GNSS trajectory with --time-offset")


def strip_emulation_prevention(data: bytes) -> bytes:
    """Remove H.264/H.265 emulation-prevention bytes: every `0x03` that follows two zero bytes."""
    if b"\x00\x00\x03" not in data:
        return bytes(data)
    out = bytearray()
    zeros = 0
    for byte in data:
        if zeros >= 2 and byte == 0x03:
            zeros = 0
            continue
        out.append(byte)
        zeros = zeros + 1 if byte == 0 else 0
    return bytes(out)


def add_emulation_prevention(rbsp: bytes) -> bytes:
    """Insert `0x03` wherever two zero bytes are followed by a byte <= 3 (the inverse of the above)."""
    out = bytearray()
    zeros = 0
    for byte in rbsp:
        if zeros >= 2 and byte <= 3:
            out.append(0x03)
            zeros = 0
        out.append(byte)
        zeros = zeros + 1 if byte == 0 else 0
    return bytes(out)


def _read_sei_number(nal: bytes, pos: int) -> tuple[int, int]:
    """An SEI payload type or size: `0xFF` bytes each add 255, the first other byte ends it (H.264 7.3.2.3.1)."""
    value = 0
    while pos < len(nal) and nal[pos] == 0xFF:
        value += 255
        pos += 1
    if pos >= len(nal):
        return -1, pos
    return value + nal[pos], pos + 1


def tesla_protobuf_from_sei_nal(nal: bytes, header_size: int = 1) -> bytes | None:
    """The protobuf bytes of a Tesla SEI NAL unit (header included), or None when it is not Tesla's.

    `header_size` is 1 for H.264, 2 for H.265. Tesla's payload size always fits one byte; larger sizes are
    read as the spec says, so the marker is looked for where the payload really starts.
    """
    payload_type, pos = _read_sei_number(nal, header_size)
    if payload_type != SEI_USER_DATA_UNREGISTERED:
        return None
    _size, start = _read_sei_number(nal, pos)
    pos = start
    while pos < len(nal) and nal[pos] == TESLA_MARKER_FILL:
        pos += 1
    if pos == start or pos >= len(nal) - 1 or nal[pos] != TESLA_MARKER_END:
        return None
    return strip_emulation_prevention(nal[pos + 1:-1])


def iter_length_prefixed_nals(data, length_size: int = 4) -> Iterator[memoryview]:
    """The NAL units of an MP4 ("AVCC") sample (bytes or any buffer, not copied): each is preceded by its
    length, big-endian."""
    view = memoryview(data).cast("B")
    pos = 0
    while pos + length_size <= len(view):
        length = int.from_bytes(view[pos:pos + length_size], "big")
        pos += length_size
        if length == 0 or pos + length > len(view):
            return
        yield view[pos:pos + length]
        pos += length


def iter_annexb_nals(data) -> Iterator[memoryview]:
    """The NAL units of an Annex B stream (MPEG-TS, raw .h264): separated by 00 00 01 start codes."""
    data = bytes(data)
    view = memoryview(data)
    starts = []
    pos = data.find(b"\x00\x00\x01")
    while pos >= 0:
        starts.append(pos + 3)
        pos = data.find(b"\x00\x00\x01", pos + 3)
    for index, begin in enumerate(starts):
        end = starts[index + 1] - 3 if index + 1 < len(starts) else len(data)
        while end > begin and data[end - 1] == 0:  # trailing zeros belong to the next 4-byte start code
            end -= 1
        yield view[begin:end]


def has_ftyp_box(path: Path) -> bool:
    """Whether the file starts with an ISO BMFF `ftyp` box (every MP4 Tesla wrote before it encrypted them)."""
    try:
        with open(path, "rb") as handle:
            head = handle.read(12)
    except FileNotFoundError:
        raise GeorigInputError("file not found", path) from None
    return head[4:8] == b"ftyp"


def _open_clip(path: Path):
    """Open a clip read-only with PyAV; an MP4 without `ftyp` that FFmpeg cannot open is an encrypted one."""
    looks_encrypted = path.suffix.lower() in (".mp4", ".m4v", ".mov") and not has_ftyp_box(path)
    try:
        return av.open(str(path), mode="r")
    except (av.error.FFmpegError, OSError) as exc:
        if looks_encrypted:
            raise GeorigInputError(ENCRYPTED_HINT, path) from None
        from core.video.reader import unreadable_video

        raise unreadable_video(exc, path) from None


@dataclass
class SeiTrack:
    """One clip's SEI telemetry: one entry per video frame in presentation order (NaN / -1 where none).

    Units: speed m/s, angles degrees (heading clockwise from true north, as the car reports it), accelerations
    m/s^2 in the car's frame as Tesla writes them, lat/lon WGS84 degrees ((0, 0) kept here: it means no fix).
    """

    path: Path
    t_video_s: np.ndarray          # (N,) PTS of every frame, seconds from stream start
    has_sei: np.ndarray            # (N,) bool: a Tesla record was attached to this frame
    fields: dict[str, np.ndarray]  # name of a `SeiMetadata` field -> (N,) float64 (NaN without a record)
    undecodable: int = 0           # Tesla-marked SEI whose protobuf could not be decoded
    warnings: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.t_video_s.shape[0])

    @property
    def frame_indices(self) -> np.ndarray:
        """Presentation indices of the frames that carry a record."""
        return np.flatnonzero(self.has_sei)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.fields[name]


FIELD_NAMES = tuple(f.name for f in SeiMetadata.DESCRIPTOR.fields)


def iter_sei_packets(path: str | Path, progress: Progress | None = None
                     ) -> Iterator[tuple[int, float, SeiMetadata | None, bool]]:
    """Per video packet in decode order: (PTS ticks from the stream start, time base in s, Tesla record or
    None, whether a Tesla-marked SEI failed to decode).

    PTS ticks are counted from the stream's start time, as `core.video.reader` does, so `ticks * time_base`
    is the frame's `t_video_s`. Streams the file with PyAV's demuxer (memory stays flat whatever its length).
    """
    path = Path(path)
    progress = ensure_progress(progress)
    container = _open_clip(path)
    try:
        if not container.streams.video:
            raise GeorigInputError("has no video stream", path)
        stream = container.streams.video[0]
        codec = stream.codec_context.name
        if codec not in ("h264", "hevc"):
            raise GeorigInputError(f"video codec {codec!r}: Tesla SEI telemetry is read from H.264/H.265", path)
        header_size = 1 if codec == "h264" else 2
        sei_type = H264_NAL_SEI if codec == "h264" else HEVC_NAL_PREFIX_SEI
        split = _nal_splitter(stream.codec_context.extradata, codec)
        tb = float(stream.time_base)
        start = stream.start_time if stream.start_time is not None else 0
        progress.start(stream.frames or None, f"reading SEI of {path.name}")
        for packet in container.demux(stream):
            if packet.pts is None or packet.size == 0:
                continue
            record, bad = _tesla_record(memoryview(packet), split, header_size, sei_type, codec)
            yield int(packet.pts) - start, tb, record, bad
            progress.advance()
    except av.error.FFmpegError as exc:
        progress.warn(f"{path}: video damaged ({str(exc).splitlines()[0][:200]}); later frames skipped")
    finally:
        container.close()


def _nal_splitter(extradata: bytes | None, codec: str):
    """AVCC/HVCC (length-prefixed, length size from the decoder configuration record) or Annex B."""
    if extradata and codec == "h264" and extradata[0] == 1 and len(extradata) > 4:
        length_size = (extradata[4] & 0x03) + 1
        return lambda data: iter_length_prefixed_nals(data, length_size)
    if extradata and codec == "hevc" and extradata[0] == 1 and len(extradata) > 21:
        length_size = (extradata[21] & 0x03) + 1
        return lambda data: iter_length_prefixed_nals(data, length_size)
    return iter_annexb_nals


def _nal_type(first_byte: int, codec: str) -> int:
    return first_byte & 0x1F if codec == "h264" else (first_byte >> 1) & 0x3F


def _tesla_record(data, split, header_size: int, sei_type: int, codec: str
                  ) -> tuple[SeiMetadata | None, bool]:
    """The first Tesla record among a packet's NAL units, and whether a Tesla-marked one failed to decode."""
    bad = False
    for nal in split(data):
        if len(nal) <= header_size + 2 or _nal_type(nal[0], codec) != sei_type:
            continue
        payload = tesla_protobuf_from_sei_nal(bytes(nal), header_size)
        if payload is None:
            continue
        message = SeiMetadata()
        try:
            message.ParseFromString(payload)
        except DecodeError:
            bad = True
            continue
        return message, bad
    return None, bad


def read_sei(path: str | Path, progress: Progress | None = None, require: bool = True) -> SeiTrack:
    """Every frame's Tesla record of a clip, anchored to the frame by its PTS (presentation order).

    With `require`, a clip without any Tesla SEI raises a `GeorigInputError` saying why clips lack it.
    Records that start or stop mid-clip are kept where they are, with a warning.
    """
    path = Path(path)
    pts_list: list[int] = []
    records: list[tuple[int, SeiMetadata]] = []
    undecodable = 0
    tb = 0.0
    for pts, tb, record, bad in iter_sei_packets(path, progress):
        pts_list.append(pts)
        undecodable += int(bad)
        if record is not None:
            records.append((pts, record))
    if not pts_list:
        raise GeorigInputError("has no video frames", path)
    order = np.sort(np.asarray(pts_list, dtype=np.int64))
    t_video = order * tb
    n = len(order)
    has_sei = np.zeros(n, dtype=bool)
    fields = {name: np.full(n, np.nan) for name in FIELD_NAMES}
    for pts, record in records:
        index = int(np.searchsorted(order, pts))
        if has_sei[index]:
            continue  # a second packet with the same PTS: keep the first record
        has_sei[index] = True
        for name in FIELD_NAMES:
            fields[name][index] = float(getattr(record, name))
    track = SeiTrack(path=path, t_video_s=t_video, has_sei=has_sei, fields=fields, undecodable=undecodable)
    if require and not has_sei.any():
        extra = f" ({undecodable} Tesla-marked SEI could not be decoded)" if undecodable else ""
        raise GeorigInputError(NO_SEI_HINT + extra, path)
    if undecodable:
        track.warnings.append(f"{path}: {undecodable} Tesla SEI messages could not be decoded and were skipped")
    if has_sei.any() and not has_sei.all():
        first, last = int(track.frame_indices[0]), int(track.frame_indices[-1])
        track.warnings.append(f"{path}: SEI telemetry on {int(has_sei.sum())} of {n} frames "
                              f"(frames {first}-{last}); frames without it have no car telemetry")
    return track
