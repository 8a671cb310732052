"""Folders of still images as export clips: each JPEG timed by its EXIF, copied without re-encoding, then tagged.

A folder that holds JPEG files directly (and no video) is one clip (`core.export.clips`; a clip whose path is a
folder is a folder of stills: `core.export.planning.clip_frames`). Its images, in capture order, are the clip's
frames: `read_stills` turns the folder into the `VideoInfo` + `ClipTiming` that `core.export.plan.plan_clip`
plans any clip from (image k at `frame_times_s[k]` seconds after the first), so the frames are timed
(`--time-offset`, the rig camera's `time_offset_s`), kept inside `--start`/`--end`, posed and skipped outside the
trajectory by the same code as a video's. Every image is exported: `--fps` picks a video's frames, not stills.

Capture time: EXIF `DateTimeOriginal` + `SubSecTimeOriginal` + `OffsetTimeOriginal` (time source `exif`: what
any source but `manual` means for stills, said in a warning unless `auto`). A time without `OffsetTimeOriginal`
is local time and needs the user's zone (`--tz`): the rule of `core.timing.frame_times.parse_datetime_utc`,
never a guess. Images without times: `--time-source manual` with `--start` (first image) or `--end` (last
image) and `--interval` (seconds between images, in file name order), the `ClipClock` rule with the images as
frames.

Export (`export_stills`, the unit of work for a stills job): the input's bytes with its leading APP segments
replaced by Georig's EXIF and XMP (`core.export.tags.tag_jpeg`): the compressed image data is copied, so no
quality is lost; the ICC profile and an Adobe colour-transform segment are kept. The camera's own EXIF (and
its Orientation tag) is not carried over: the pixels are exported as stored, which is what the calibration
describes. Inputs are only ever opened for reading.
"""
from __future__ import annotations

import datetime as dt
import hashlib
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pyexiv2

from core.errors import GeorigInputError
from core.export.plan import ClipPlan
from core.export.tags import (EXIV2_LOCK, XMP_HEADER, app1_segment, exif_bytes, jpeg_segments, tag_jpeg,
                              template_jpeg, xmp_packet)
from core.fileio import atomic_write_bytes
from core.progress import Progress, ensure_progress
from core.fileio.kinds import JPEG_SUFFIXES
from core.timing.frame_times import ClipClock, ClipTiming, parse_datetime_utc
from core.video.reader import VideoInfo

EXIF_SOURCE = "exif"                     # stills timed by their EXIF (frames.csv time_source, export.json)
_HEADER_BYTES = 256 * 1024               # enough for the APP segments and the frame header of nearly every JPEG
# SOF markers (frame headers) carry the image size; C4 (DHT), C8 (JPG) and CC (DAC) share the range but are not.
_SOF_MARKERS = set(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}


@dataclass(frozen=True)
class StillImage:
    """One input JPEG of a stills clip; its size and mtime are part of the manifest's key (`clip_key`), so a
    changed image is exported again on `--resume`."""

    path: Path
    size_bytes: int
    mtime_ns: int


def jpeg_files(folder: Path) -> list[Path]:
    """The JPEG files directly inside `folder` (by suffix, hidden files left out), by name."""
    return sorted(p for p in Path(folder).iterdir() if p.is_file() and p.suffix.lower() in JPEG_SUFFIXES
                  and not p.name.startswith("."))


@dataclass(frozen=True)
class _Header:
    width: int
    height: int
    exif: dict[str, str]     # exiv2 keys -> text ('Exif.Photo.DateTimeOriginal': '2024:06:12 11:30:00')
    orientation: str


def _read_header(path: Path) -> _Header:
    """Size (from the frame header) and EXIF of a JPEG, reading only its leading segments where they suffice."""
    with open(path, "rb") as handle:
        data = handle.read(_HEADER_BYTES)
        if data[:3] != b"\xff\xd8\xff":
            raise GeorigInputError("not a JPEG file (only JPEG stills are exported: their image data is copied, "
                                   "not re-encoded)", path)
        size = _frame_size(data)
        if size is None:
            data += handle.read()
            size = _frame_size(data)
    if size is None:
        raise GeorigInputError("a damaged JPEG: no frame header (SOF) before the image data", path)
    exif_payload = next((p for m, p in jpeg_segments(data) if m == 0xE1 and p.startswith(b"Exif\x00\x00")), None)
    exif: dict[str, str] = {}
    if exif_payload is not None:
        with EXIV2_LOCK:  # exiv2 reads the block inside a tiny JPEG: the image data is never parsed
            # exiv2 prints its warnings about cameras' layouts (piexif's too) on stdout: errors only, here
            pyexiv2.set_log_level(3)
            image = pyexiv2.ImageData(b"\xff\xd8" + app1_segment(exif_payload) + template_jpeg()[2:])
            try:
                exif = image.read_exif(encoding="latin-1")
            except (RuntimeError, ValueError) as exc:
                raise GeorigInputError(f"unreadable EXIF ({exc})", path) from None
            finally:
                image.close()
                pyexiv2.set_log_level(2)
    return _Header(size[0], size[1], exif, exif.get("Exif.Image.Orientation", "1").strip())


def _frame_size(data: bytes) -> tuple[int, int] | None:
    """(width, height) from the first SOF segment of a JPEG's leading segments, None if not among them."""
    for marker, payload in jpeg_segments(data):
        if marker in _SOF_MARKERS and len(payload) >= 5:
            return int.from_bytes(payload[3:5], "big"), int.from_bytes(payload[1:3], "big")
    return None


def capture_time_utc(exif: dict[str, str], tz, path: Path) -> tuple[float, int]:
    """(UTC POSIX seconds, digits of sub-second) of an image's EXIF DateTimeOriginal + SubSecTimeOriginal +
    OffsetTimeOriginal; without the offset the time is local and needs `tz` (`parse_datetime_utc`'s rule)."""
    stamp = exif.get("Exif.Photo.DateTimeOriginal", "").strip().strip("\x00")
    try:
        local = dt.datetime.strptime(stamp, "%Y:%m:%d %H:%M:%S")
    except ValueError:
        problem = "has no EXIF DateTimeOriginal" if not stamp else f"EXIF DateTimeOriginal {stamp!r} is not a time"
        raise GeorigInputError(f"{problem}: time the images by hand (a manual start and the interval between "
                               "images: --time-source manual --start ISO8601 --interval S, or the export wizard's "
                               "manual start and stills interval)", path) from None
    subsec = "".join(c for c in exif.get("Exif.Photo.SubSecTimeOriginal", "") if c.isdigit())
    offset = exif.get("Exif.Photo.OffsetTimeOriginal", "").strip().strip("\x00")
    text = local.isoformat() + (f".{subsec}" if subsec else "")
    try:
        moment = dt.datetime.fromisoformat(text + (offset if offset.strip(" :") else ""))
    except ValueError:
        raise GeorigInputError(f"EXIF OffsetTimeOriginal {offset!r} is not a UTC offset (+HH:MM)", path) from None
    try:
        return parse_datetime_utc(moment, tz, "EXIF DateTimeOriginal"), len(subsec)
    except GeorigInputError as exc:  # the rule's own message, naming the image
        raise GeorigInputError(exc.message.replace("--tz", "--tz ZONE (no OffsetTimeOriginal)"), path) from None


@dataclass
class StillsSequence:
    """A folder of stills as a clip: `info` and `timing` as `plan_clip` takes them, `images` in capture order."""

    info: VideoInfo
    timing: ClipTiming
    images: tuple[StillImage, ...]

    def finish_plan(self, plan: ClipPlan, camera: str) -> ClipPlan:
        """The plan of the folder with the images' own names, their sources on the job, and what was left out
        said by file name."""
        names = [_output_name(image.path, camera) for image in self.images]
        if len(set(names)) < len(names):  # IMG_1.jpg beside IMG_1.jpeg: the index tells them apart
            names = [f"{Path(name).stem}_{k:06d}.jpg" for k, name in enumerate(names)]
        plan.job = replace(plan.job, records=[replace(r, image=names[r.frame_index]) for r in plan.job.records],
                           stills=self.images)
        outside = list(plan.skipped)
        if outside:
            listed = ", ".join(self.images[s.frame_index].path.name for s in outside[:5])
            more = f" and {len(outside) - 5} more" if len(outside) > 5 else ""
            plan.warnings.append(f"{self.info.path}: {listed}{more} skipped "
                                 f"({'; '.join(sorted({s.reason for s in outside}))})")
        dropped = len(self.images) - len(plan.job.records) - len(outside)
        if dropped:
            plan.warnings.append(f"{self.info.path}: {dropped} of {len(self.images)} images outside --start/--end "
                                 "not exported")
        return plan


def _output_name(path: Path, camera: str) -> str:
    """The exported JPEG's name: the input's stem, prefixed with the camera unless it names it already."""
    return f"{path.stem if camera in path.stem else f'{camera}_{path.stem}'}.jpg"


def read_stills(folder: Path, clock: ClipClock, interval_s: float | None, warn=None) -> StillsSequence:
    """Read the headers of a folder's JPEGs (module docstring) into a `StillsSequence`; `warn(text)` hears
    what was left out. Bad input (no time, no zone, not a JPEG, mixed sizes) is a `GeorigInputError` naming
    the file."""
    folder = Path(folder)
    paths = jpeg_files(folder)
    if not paths:
        raise GeorigInputError("no JPEG images in this folder", folder)
    others = [p.name for p in folder.iterdir() if p.is_file() and p.suffix.lower() not in JPEG_SUFFIXES
              and not p.name.startswith(".")]
    if others and warn is not None:
        warn(f"{folder}: {len(others)} file(s) that are not JPEG left out ({', '.join(sorted(others)[:3])}"
             f"{', ...' if len(others) > 3 else ''})")
    headers = [_read_header(path) for path in paths]
    first = headers[0]
    for path, header in zip(paths, headers):
        if (header.width, header.height) != (first.width, first.height):
            raise GeorigInputError(f"is {header.width}x{header.height}, {paths[0].name} is {first.width}x"
                                   f"{first.height}: a folder of stills is one camera at one size (put other "
                                   "sizes in their own folder)", path)
    rotated = [p.name for p, h in zip(paths, headers) if h.orientation not in ("", "1")]
    if rotated and warn is not None:
        warn(f"{folder}: {len(rotated)} image(s) carry an EXIF Orientation other than 1 ({rotated[0]}, ...); "
             "exported as stored (the sensor's pixels, which the calibration describes), without the tag")
    if clock.manual:
        if interval_s is None or not interval_s > 0:
            raise GeorigInputError("a manual clock on a folder of stills needs the interval between images, in "
                                   "file-name order (--interval S; the export wizard's stills interval)", folder)
        order = list(range(len(paths)))
        relative = np.arange(len(paths), dtype=np.float64) * float(interval_s)
    else:
        if interval_s is not None:
            raise GeorigInputError("--interval times stills by hand: use it with --time-source manual", folder)
        timed = [capture_time_utc(h.exif, clock.tz, p) for p, h in zip(paths, headers)]
        order = sorted(range(len(paths)), key=lambda k: (timed[k][0], paths[k].name))
        times = np.array([timed[k][0] for k in order])
        relative = times - times[0]
    images = tuple(StillImage(paths[k], *_stat(paths[k])) for k in order)
    info = VideoInfo(path=folder, width=first.width, height=first.height, codec="jpeg", frame_count=len(paths),
                     frame_times_s=relative, duration_s=float(relative[-1]), mtime_utc=folder.stat().st_mtime,
                     creation_time=None)
    if clock.manual:
        timing = clock.timing(info)
    else:
        digits = min(timed[k][1] for k in order)
        timing = ClipTiming(start_utc=float(times[0]), source=EXIF_SOURCE, resolution_s=10.0 ** -digits)
        if clock.source != "auto":  # an export of videos and stills: the source the videos are timed by
            timing.warnings.append(f"{folder}: still images are timed by their EXIF (--time-source {clock.source} "
                                   "times the videos)")
        if digits == 0:
            timing.warnings.append(f"{folder}: the EXIF times have whole seconds only (no SubSecTimeOriginal): "
                                   "image times are uncertain by up to 1 s")
    return StillsSequence(info, timing, images)


def _stat(path: Path) -> tuple[int, int]:
    stat = path.stat()
    return stat.st_size, stat.st_mtime_ns


def export_stills(job, progress: Progress | None = None):
    """The unit of work of a stills job (`ClipJob.stills`): each planned image's bytes, its leading APP
    segments replaced by the frame's EXIF and XMP, written atomically; returns the `ClipOutcome`."""
    from core.export.worker import ClipOutcome

    progress = ensure_progress(progress)
    outcome = ClipOutcome(video=job.video.name, camera=job.camera)
    for record in job.records:
        progress.check()
        source = job.stills[record.frame_index]
        with open(source.path, "rb") as handle:
            data = handle.read()
        if len(data) != source.size_bytes:
            raise GeorigInputError("changed while the export ran (its size differs from when it was planned)",
                                   source.path)
        tagged = _tagged_copy(data, job.frame_tags(record))
        atomic_write_bytes(job.outdir / record.image, tagged)
        outcome.written.append(record)
        outcome.sha256[record.image] = hashlib.sha256(tagged).hexdigest()
        progress.advance()
    return outcome


def _tagged_copy(jpeg: bytes, tags) -> bytes:
    """`tag_jpeg` of the input's bytes, with the leading segments that decide how its pixels decode and look put
    back after the new EXIF and XMP: the ICC profile (APP2) and Adobe's colour transform (APP14)."""
    exif, xmp = exif_bytes(tags), xmp_packet(tags)
    tagged = tag_jpeg(jpeg, exif, xmp)
    kept = b""
    for marker, payload in jpeg_segments(jpeg):
        if not 0xE0 <= marker <= 0xEF:
            break  # tag_jpeg keeps every segment from here on
        if (marker, payload[:12]) == (0xE2, b"ICC_PROFILE\x00") or (marker, payload[:5]) == (0xEE, b"Adobe"):
            kept += _app_segment(marker, payload)
    head = 2 + len(app1_segment(exif)) + len(app1_segment(XMP_HEADER + xmp))
    return tagged[:head] + kept + tagged[head:]


def _app_segment(marker: int, payload: bytes) -> bytes:
    return bytes((0xFF, marker)) + (len(payload) + 2).to_bytes(2, "big") + payload
