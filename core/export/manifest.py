"""The export's manifest: which clips of an output folder are complete, so that `--resume` redoes only the rest.

When a clip's JPEGs are all written, the exporter (in process, or the client of a cluster) writes one small JSON
file `manifest/<key>.json` into the output folder (atomically, as every output). Its `key` is the SHA-256 of
everything that decides the clip's bytes: the video (path, size, mtime), the planned frames with their poses
and names, the JPEG quality, the EXIF make/model/lens, the undistortion model, and the Georig and OpenCV
versions. The entry lists every JPEG written with the SHA-256 of its bytes, the frames skipped and the warnings.

A clip counts as complete on resume only when an entry with its key exists and every JPEG it lists still hashes
to the recorded value; file existence is not enough (a half-copied folder, an edited image). Entries are read
with `core.fileio.read_json`; one that cannot be read is ignored (the clip is redone).
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from fractions import Fraction
from pathlib import Path

from core.export.plan import ClipJob, SkippedFrame
from core.export.worker import ClipOutcome
from core.fileio import atomic_write_json, read_json

MANIFEST_DIR = "manifest"
ENTRY_FORMAT = "georig-export-clip"
ENTRY_VERSION = 1


def _canonical(value):
    """Plain JSON data for hashing: dataclasses as dicts, arrays as lists, floats exactly (JSON's shortest
    round-trip form; NaN and infinities by their repr), fractions and paths as text."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _canonical(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if hasattr(value, "to_dict"):
        return _canonical(value.to_dict())
    if hasattr(value, "tolist"):
        return _canonical(value.tolist())
    if isinstance(value, dict):
        return {str(k): _canonical(v) for k, v in sorted(value.items())}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    if isinstance(value, float):
        return repr(value) if not math.isfinite(value) else value
    if isinstance(value, (Path, Fraction)):
        return str(value)
    if value is None or isinstance(value, (bool, int, str)):
        return value
    raise TypeError(f"clip_key cannot hash a {type(value).__name__}: add it to _canonical")


def _georig_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("georig")
    except PackageNotFoundError:  # running from a source tree that is not installed
        return "unknown"


def clip_key(job: ClipJob) -> str:
    """SHA-256 (hex) of what decides the bytes of a clip's JPEGs (module docstring)."""
    import cv2

    stat = job.video.stat()
    document = {"job": _canonical(dataclasses.replace(job, outdir=Path("."))),
                "video_size": stat.st_size, "video_mtime_ns": stat.st_mtime_ns,
                "georig": _georig_version(), "opencv": cv2.__version__}
    text = json.dumps(document, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def sha256_of_file(path: Path) -> str | None:
    try:
        with open(path, "rb") as handle:
            return hashlib.file_digest(handle, "sha256").hexdigest()
    except OSError:
        return None


class ExportManifest:
    """The `manifest/` folder of one output folder (module docstring)."""

    def __init__(self, outdir: Path):
        self.outdir = Path(outdir)
        self.folder = self.outdir / MANIFEST_DIR

    def exists(self) -> bool:
        return self.folder.is_dir()

    def entry_path(self, key: str) -> Path:
        return self.folder / f"{key}.json"

    def record(self, key: str, job: ClipJob, outcome: ClipOutcome) -> Path:
        """Write the entry of a completed clip (its JPEGs are all on disk)."""
        return atomic_write_json(self.entry_path(key), {
            "format": ENTRY_FORMAT, "version": ENTRY_VERSION, "key": key, "video": str(job.video),
            "camera": job.camera, "written": [r.frame_index for r in outcome.written],
            "sha256": {r.image: outcome.sha256[r.image] for r in outcome.written},
            "skipped": [[s.frame_index, s.utc_s, s.reason] for s in outcome.skipped],
            "warnings": list(outcome.warnings)})

    def completed(self, key: str, job: ClipJob) -> ClipOutcome | None:
        """The recorded outcome of a clip whose entry matches `key` and whose JPEGs hash as recorded, else None."""
        path = self.entry_path(key)
        if not path.is_file():
            return None
        try:
            entry = read_json(path, ENTRY_FORMAT, ENTRY_VERSION)
            by_index = {r.frame_index: r for r in job.records}
            written = [by_index[int(i)] for i in entry["written"]]
            digests = entry["sha256"]
            skipped = [SkippedFrame(job.video.name, int(i), float(t), str(reason))
                       for i, t, reason in entry["skipped"]]
        except Exception:  # an unreadable or foreign entry: the clip is redone
            return None
        if entry.get("key") != key or set(digests) != {r.image for r in written}:
            return None
        if any(sha256_of_file(self.outdir / r.image) != digests[r.image] for r in written):
            return None
        return ClipOutcome(video=job.video.name, camera=job.camera, written=written, skipped=skipped,
                           warnings=[str(w) for w in entry.get("warnings", [])], sha256=dict(digests))

    def keep_only(self, keys: set[str]) -> None:
        """Remove entries of clips that are not part of the export just finished (an earlier export's)."""
        if not self.folder.is_dir():
            return
        for path in self.folder.glob("*.json"):
            if path.stem not in keys:
                path.unlink(missing_ok=True)


def has_complete_clips(folder: Path) -> bool:
    """Whether `folder` (an export's staging folder) holds a manifest entry: then an interrupted run keeps it."""
    return any((Path(folder) / MANIFEST_DIR).glob("*.json"))


def interrupted_export(outdir: Path) -> Path | None:
    """The staging folder an interrupted export of `outdir` kept for `--resume` (complete clips in it), or None."""
    from core.fileio.staging import find_staging

    kept = [folder for folder in find_staging(outdir) if has_complete_clips(folder)]
    return kept[0] if kept else None


def remove_clip_temporaries(outdir: Path, images: set[str]) -> int:
    """Remove the temporaries (`.<image>.<random>.part`, `core.fileio.atomic_write_bytes`) of the JPEGs `images`
    that a killed process (a worker that died mid-clip) left in `outdir`: one listing of the folder; returns
    how many were removed."""
    removed = 0
    try:
        entries = list(os.scandir(outdir))
    except FileNotFoundError:
        return 0
    for entry in entries:
        if entry.name.startswith(".") and entry.name.endswith(".part"):
            image = entry.name[1:-len(".part")].rsplit(".", 1)[0]  # mkstemp's random part has no dot
            if image in images:
                Path(entry.path).unlink(missing_ok=True)
                removed += 1
    return removed
