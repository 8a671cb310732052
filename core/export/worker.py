"""The unit of work of an export: decode one clip once and write its planned frames as tagged JPEGs.

`export_clip(job)` is a pure function of its `ClipJob` (it writes only the job's JPEGs, each through a temporary
name and a rename), so a cluster engine could run it. Inside, the calling thread decodes (PyAV's own frame
threads) and a small thread pool encodes, tags and writes (OpenCV's JPEG encoder and file IO release the GIL),
with a bounded number of frames in flight: memory stays flat whatever the clip's length.
"""
from __future__ import annotations

import hashlib
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field

import cv2
import numpy as np

from core.camera import CameraModel
from core.export.plan import ClipJob, SkippedFrame
from core.records.frames_csv import FrameRecord
from core.export.tags import exif_bytes, tag_jpeg, xmp_packet
from core.fileio import atomic_write_bytes
from core.progress import Progress, ensure_progress
from core.video.reader import iter_frames

ENCODE_THREADS = 2
MAX_IN_FLIGHT = 6
REASON_DAMAGED = "the video ends or is damaged before this frame"


@dataclass
class ClipOutcome:
    video: str
    camera: str
    written: list[FrameRecord] = field(default_factory=list)
    skipped: list[SkippedFrame] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    sha256: dict[str, str] = field(default_factory=dict)   # image name -> SHA-256 (hex) of the bytes written


def undistortion_maps(model: CameraModel):
    """Maps that remap a distorted frame to the pinhole image of the same K without distortion."""
    size = model.image_size
    if model.model == "fisheye":
        return cv2.fisheye.initUndistortRectifyMap(model.K, model.dist, np.eye(3), model.K, size, cv2.CV_16SC2)
    return cv2.initUndistortRectifyMap(model.K, model.dist, np.eye(3), model.K, size, cv2.CV_16SC2)


def encode_frame(job: ClipJob, record: FrameRecord, image: np.ndarray, maps=None) -> FrameRecord:
    """Encode, tag and write one frame (atomic); returns its record."""
    if maps is not None:
        image = cv2.remap(image, maps[0], maps[1], cv2.INTER_LINEAR)
    ok, encoded = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(job.quality)])
    if not ok:
        raise RuntimeError(f"OpenCV could not encode frame {record.frame_index} of {job.video}")
    tags = job.frame_tags(record)
    atomic_write_bytes(job.outdir / record.image, tag_jpeg(encoded.tobytes(), exif_bytes(tags), xmp_packet(tags)))
    return record


def _encode_and_hash(job: ClipJob, record: FrameRecord, image: np.ndarray, maps=None) -> tuple[FrameRecord, str]:
    """`encode_frame`, then the SHA-256 of the file as written (read back: what the export's manifest vouches
    for, `core.export.manifest`); "" when it cannot be read back (the manifest then never counts it complete)."""
    written = encode_frame(job, record, image, maps)
    try:
        with open(job.outdir / written.image, "rb") as handle:
            return written, hashlib.file_digest(handle, "sha256").hexdigest()
    except OSError:
        return written, ""


def _collect(outcome: ClipOutcome, written: Future) -> None:
    record, digest = written.result()
    outcome.written.append(record)
    outcome.sha256[record.image] = digest


def export_clip(job: ClipJob, progress: Progress | None = None) -> ClipOutcome:
    """Decode `job.video` once and write every planned frame; frames the video cannot deliver are skipped.
    A job of stills copies its images instead (`core.export.stills.export_stills`)."""
    if job.stills:
        from core.export.stills import export_stills

        return export_stills(job, progress)
    progress = ensure_progress(progress)
    outcome = ClipOutcome(video=job.video.name, camera=job.camera)
    by_index = {record.frame_index: record for record in job.records}
    if not by_index:
        return outcome

    def forward_warning(text: str) -> None:  # the decoder's warnings (a damaged stream) go to both
        outcome.warnings.append(text)
        progress.warn(text)

    local = Progress(token=progress.token, on_warning=forward_warning)
    maps = undistortion_maps(job.undistort_model) if job.undistort_model is not None else None
    pending: deque[Future] = deque()
    done_indices = set()
    # Leaving the pool's block waits for the frames in flight, also on an error or a cancel: no temporary file
    # outlives the call.
    with ThreadPoolExecutor(max_workers=ENCODE_THREADS, thread_name_prefix="georig-encode") as pool:
        for frame in iter_frames(job.video, keep=by_index.keys(), progress=local):
            record = by_index[frame.index]
            done_indices.add(frame.index)
            if abs(frame.t_video_s - record.video_time_s) > 1e-4:
                outcome.skipped.append(SkippedFrame(job.video.name, frame.index, record.utc_s,
                                                    "decoded frame time differs from the container's"))
                continue
            pending.append(pool.submit(_encode_and_hash, job, record, frame.image, maps))
            while len(pending) >= MAX_IN_FLIGHT:
                _collect(outcome, pending.popleft())
                progress.advance()
        while pending:
            _collect(outcome, pending.popleft())
            progress.advance()
    for index, record in by_index.items():
        if index not in done_indices:
            outcome.skipped.append(SkippedFrame(job.video.name, index, record.utc_s, REASON_DAMAGED))
    outcome.written.sort(key=lambda r: r.frame_index)
    return outcome
