"""`read_trajectory`: open any trajectory file Georig accepts, detect its format from its content, and return a
clean `Trajectory` (UTC POSIX seconds, sorted, duplicate epochs removed, optionally filtered by quality).

Formats: RTKLIB / Emlid Studio `.pos`, NMEA 0183, GPX 1.0/1.1, plain CSV; the text formats may also be
gzip-compressed or UTF-16. An MP4/MOV video is read by the `read_video` the caller passes (this package does not
know video telemetry: `core.trajectory_input.read_trajectory` passes the Tesla SEI reader). The file is only ever
opened for reading.
"""
from __future__ import annotations

import gzip
import io
import re
import zlib
from pathlib import Path

import numpy as np

from core.errors import GeorigInputError
from core.progress import Progress
from core.trajectory.model import Quality, Trajectory

# ISO-BMFF (MP4, MOV) files start with a box: 4 bytes of size, then one of these types.
_ISOBMFF_BOX_TYPES = (b"ftyp", b"moov", b"mdat", b"free", b"skip", b"wide", b"pnot")
# Control bytes that never occur in the text formats (tab, LF, CR, FF and ESC excepted).
_TEXT_CONTROL = bytes(range(0, 32)).translate(None, b"\t\n\r\x0c\x1b")
_HEAD_BYTES = 65536
_GZIP_MAGIC = b"\x1f\x8b"
_UTF16_BOMS = (b"\xff\xfe", b"\xfe\xff")
_MAX_UNCOMPRESSED_BYTES = 2 << 30
_BINARY_NMEA_SENTENCE = re.compile(rb"\$[A-Z]{2}(?:GGA|RMC),[^\r\n$]*\*[0-9A-Fa-f]{2}")
GNSS_TIME_CHOICES = ("gpst", "utc")


def is_isobmff(head: bytes) -> bool:
    return len(head) >= 8 and head[4:8] in _ISOBMFF_BOX_TYPES


def is_binary(head: bytes) -> bool:
    """True for data that is not text: any NUL byte, or more than 1 % other control bytes."""
    if not head:
        return False
    if b"\x00" in head:
        return True
    controls = len(head) - len(head.translate(None, _TEXT_CONTROL))
    return controls > 0.01 * len(head)


def detect_format(path: Path, head: bytes) -> str:
    """'video', 'gpx', 'nmea', 'pos' or 'csv' from the first bytes of a file; GeorigInputError otherwise."""
    from core.trajectory import nmea, plaincsv, pos

    if is_isobmff(head):
        return "video"
    if len(_BINARY_NMEA_SENTENCE.findall(head)) >= 3:
        return "nmea"  # NMEA, possibly interleaved with a receiver's binary protocol (u-blox UBX, ...)
    if is_binary(head):
        raise GeorigInputError("binary data, not a trajectory (expected an RTKLIB .pos, an NMEA log, a GPX or a "
                               "CSV file, or an MP4 with telemetry)", path)
    text = head.decode("utf-8", errors="replace").lstrip("\ufeff")
    stripped = text.lstrip()
    if stripped.startswith("<") and "<gpx" in text[:4096]:
        return "gpx"
    lines = text.splitlines()[:200]
    if nmea.looks_like_nmea(lines):
        return "nmea"
    if pos.looks_like_pos(lines):
        return "pos"
    if plaincsv.looks_like_csv(lines):
        return "csv"
    if stripped.startswith("<"):
        raise GeorigInputError("XML but not GPX: not a trajectory Georig reads", path)
    raise GeorigInputError("not a trajectory format Georig recognises (expected an RTKLIB .pos, an NMEA log, "
                           "a GPX or a CSV with utc, lat, lon, height columns)", path)


def _plain_utf8(path: Path, data: bytes) -> bytes:
    """The file's bytes as a text parser wants them: gzip-compressed logs decompressed (up to
    `_MAX_UNCOMPRESSED_BYTES`), UTF-16 text (Excel's "Unicode text" export) re-encoded as UTF-8."""
    if data.startswith(_GZIP_MAGIC):
        try:
            with gzip.GzipFile(fileobj=io.BytesIO(data)) as stream:
                data = stream.read(_MAX_UNCOMPRESSED_BYTES + 1)
        except (OSError, EOFError, zlib.error) as exc:
            raise GeorigInputError(f"damaged gzip file ({exc})", path) from None
        if len(data) > _MAX_UNCOMPRESSED_BYTES:
            raise GeorigInputError(f"decompresses to more than {_MAX_UNCOMPRESSED_BYTES >> 30} GiB", path)
    if data.startswith(_UTF16_BOMS):
        try:
            return data.decode("utf-16").encode("utf-8")
        except UnicodeDecodeError as exc:
            raise GeorigInputError(f"damaged UTF-16 text ({exc.reason} at byte {exc.start})", path) from None
    return data


def _quality_limit(min_quality) -> int | None:
    if min_quality is None:
        return None
    try:
        if isinstance(min_quality, str):
            return int(Quality.parse(min_quality))
        return int(Quality(int(min_quality)))
    except ValueError as exc:
        raise GeorigInputError(f"minimum quality: {exc}") from None


def finalize(trajectory: Trajectory, path: Path, min_quality=None) -> Trajectory:
    """Sort by time, drop duplicate epochs (keeping the first in file order) and epochs worse than
    `min_quality`, each with a warning; fewer than two epochs left is an error naming the file (and the lines
    skipped, if that is why)."""
    order = np.argsort(trajectory.t_utc, kind="stable")
    trajectory = trajectory.select(order)
    if np.any(order[1:] < order[:-1]):
        trajectory.warnings.append(f"{path}: epochs were not in time order; sorted")
    duplicate = np.zeros(len(trajectory), dtype=bool)
    duplicate[1:] = np.diff(trajectory.t_utc) <= 1e-6
    if np.any(duplicate):
        trajectory = trajectory.select(~duplicate)
        trajectory.warnings.append(f"{path}: removed {int(np.sum(duplicate))} duplicate epochs (same time)")
    limit = _quality_limit(min_quality)
    if limit is not None:
        good = trajectory.quality <= limit
        if not np.any(good):
            raise GeorigInputError(f"no epoch of quality {Quality(limit).name.lower()} or better "
                                   f"(of {len(trajectory)} epochs)", path)
        if not np.all(good):
            trajectory = trajectory.select(good)
            trajectory.warnings.append(f"{path}: dropped {int(np.sum(~good))} epochs worse than "
                                       f"{Quality(limit).name.lower()}")
    if len(trajectory) < 2:   # nothing can be interpolated, timed or headed from one epoch
        skipped = [w.split(": ", 1)[1] for w in trajectory.warnings if "skipped" in w]
        found = "no usable epochs" if len(trajectory) == 0 else "only one usable epoch (a trajectory needs two)"
        raise GeorigInputError(found + (f"; {skipped[0]}" if skipped else ""), path)
    return trajectory


def read_trajectory(path: str | Path, gnss_time: str | None = None, min_quality=None,
                    progress: Progress | None = None, read_video=None) -> Trajectory:
    """Read a trajectory file of any supported format (detected from its content, not its extension).

    `read_video(path, progress=)`: the reader of a video's own track (None: a video is an input error).
    `gnss_time` ("gpst" or "utc") is the time scale of a file that does not state one (a `.pos` without its
    header); `min_quality` (a `Quality`, its value, or a name such as "fix" or "float") drops worse epochs.
    Times come back as UTC POSIX seconds, strictly increasing. Warnings are in `trajectory.warnings` and are
    also sent to `progress.warn`.
    """
    from core.trajectory import gpx, nmea, plaincsv, pos

    path = Path(path)
    if gnss_time is not None and gnss_time.lower() not in GNSS_TIME_CHOICES:
        raise GeorigInputError(f"--gnss-time must be gpst or utc, not {gnss_time!r}")
    gnss_time = gnss_time.lower() if gnss_time is not None else None
    _quality_limit(min_quality)  # reject a bad name before reading anything
    if not path.exists():
        raise GeorigInputError("file not found", path)
    if path.is_dir():
        raise GeorigInputError("is a folder, expected a trajectory file", path)
    try:
        with open(path, "rb") as handle:
            head = handle.read(_HEAD_BYTES)
            if is_isobmff(head):
                kind, data = "video", b""
            else:
                if not (head.startswith(_GZIP_MAGIC) or head.startswith(_UTF16_BOMS)):
                    detect_format(path, head)  # refuse binary garbage before reading all of it
                data = _plain_utf8(path, head + handle.read())
                kind = detect_format(path, data[:_HEAD_BYTES])
    except OSError as exc:
        raise GeorigInputError(f"cannot read: {exc.strerror or exc}", path) from None

    if kind == "video":
        if read_video is None:
            raise GeorigInputError("is a video, not a GNSS trajectory file (read a clip's own track with "
                                   "core.trajectory_input.read_trajectory)", path)
        trajectory = read_video(path, progress=progress)
    elif kind == "gpx":
        trajectory = gpx.read_gpx(path, data, gnss_time)
    else:
        text = data.decode("utf-8", errors="replace").lstrip("\ufeff")
        if kind == "nmea":
            trajectory = nmea.read_nmea(path, text, gnss_time, progress)
        elif kind == "pos":
            trajectory = pos.read_pos(path, text, gnss_time, progress)
        else:
            trajectory = plaincsv.read_csv(path, text, gnss_time)
    trajectory = finalize(trajectory, path, min_quality)
    trajectory.source = path
    if progress is not None:
        for warning in trajectory.warnings:
            progress.warn(warning)
    return trajectory
