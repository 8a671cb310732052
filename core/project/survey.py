"""What a surveyor brings home, sorted: the clips of each camera (videos, TeslaCam folders) and folders of frames,
and the time source their clocks suggest. The app's "Add survey files" and the CLI can share it.

A clip's camera is the TeslaCam camera of its name (`2024-06-12_15-30-00-front.mp4`), else its file stem
(`front.mp4`): the names `core.export.clips` matches against the rig, so a rig made from these names exports the
clips without a `--camera`. A folder of images (JPEG, PNG, TIFF) is a frame sequence named after the folder; one
that holds JPEGs is also a clip of the export (`export_sources`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

from core.errors import GeorigInputError
from core.fileio.kinds import IMAGE_SUFFIXES, JPEG_SUFFIXES
from core.progress import Progress, ensure_progress
from core.timing.filenames import parse_teslacam_name
from core.video.reader import VIDEO_SUFFIXES



@dataclass(frozen=True)
class SurveyClip:
    path: Path
    camera: str
    kind: str          # "video" or "frames" (a folder of images)
    teslacam: bool = False


@dataclass
class SurveyScan:
    clips: list[SurveyClip]
    warnings: list[str] = field(default_factory=list)

    @property
    def cameras(self) -> list[str]:
        """Camera names in the order first met."""
        return list(dict.fromkeys(c.camera for c in self.clips))

    @property
    def videos(self) -> list[Path]:
        return [c.path for c in self.clips if c.kind == "video"]

    @property
    def export_sources(self) -> list[Path]:
        """What the export takes as clips: the videos, and the frame folders that hold JPEGs (exported as stills,
        `core.export.stills`)."""
        return [c.path for c in self.clips if c.kind == "video" or (c.kind == "frames" and any(
            p.suffix.lower() in JPEG_SUFFIXES for p in _images_in(c.path)))]

    def clips_of(self, camera: str) -> list[SurveyClip]:
        return [c for c in self.clips if c.camera == camera]


def camera_of(path: Path) -> str:
    """The camera a clip belongs to (module docstring)."""
    named = parse_teslacam_name(path.name)
    return named[1] if named is not None else path.stem


def camera_frame_size(sources: Iterable[Path], camera: str) -> tuple[int, int] | None:
    """(width, height) of the frames of `camera`'s first readable video among `sources` (None: it has none):
    the image size a calibration file without one is taken to describe."""
    from core.video.reader import frame_size

    for path in sources:
        path = Path(path)
        if path.suffix.lower() in VIDEO_SUFFIXES and camera_of(path) == camera:
            try:
                return frame_size(path)
            except GeorigInputError:
                continue
    return None


def _images_in(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES
                  and not p.name.startswith("."))


def scan_survey(paths: Iterable[str | Path], progress: Progress | None = None) -> SurveyScan:
    """Sort files and folders (searched below) into clips. A folder holding images directly is one frame
    sequence; videos anywhere below a folder are clips. Raises `GeorigInputError` for a path that does not exist
    or when nothing usable is found; `Cancelled` when `progress` is cancelled (checked per folder)."""
    progress = ensure_progress(progress)
    paths = list(paths)
    progress.start(None, "looking through the survey's files")
    clips: list[SurveyClip] = []
    warnings: list[str] = []
    seen: set[Path] = set()

    def add(clip: SurveyClip) -> None:
        key = clip.path.resolve()
        if key not in seen:
            seen.add(key)
            clips.append(clip)

    for given in paths:
        path = Path(given)
        if path.is_file():
            if path.suffix.lower() in VIDEO_SUFFIXES:
                add(SurveyClip(path, camera_of(path), "video", parse_teslacam_name(path.name) is not None))
            else:
                warnings.append(f"{path}: not a video ({', '.join(VIDEO_SUFFIXES)}): left out")
        elif path.is_dir():
            found_any = False
            for folder in [path] + sorted(p for p in path.rglob("*") if p.is_dir() and not p.name.startswith(".")):
                progress.check()
                if any(part.startswith(".") for part in folder.relative_to(path).parts):
                    continue
                videos = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in VIDEO_SUFFIXES
                                and not p.name.startswith("."))
                for video in videos:
                    add(SurveyClip(video, camera_of(video), "video", parse_teslacam_name(video.name) is not None))
                images = _images_in(folder)
                if images and not videos:
                    add(SurveyClip(folder, folder.name, "frames"))
                found_any = found_any or bool(videos or images)
            if not found_any:
                warnings.append(f"{path}: no videos or images below this folder")
        else:
            raise GeorigInputError("no such file or folder", path)
    if not clips:
        raise GeorigInputError("no videos or frame folders found in " + ", ".join(str(Path(p)) for p in paths))
    return SurveyScan(clips=clips, warnings=warnings)


def propose_time_source(infos: list, teslacam: bool) -> tuple[str, str]:
    """(time source, why) for clips probed as `core.video.reader.VideoInfo`s: the file time (Eq. 5, the end of
    recording) when every clip's mtime has sub-second digits; else a TeslaCam name (local time, needs the time
    zone); else the container's creation_time when every clip has one; else a start typed by hand."""
    if infos and all(info.mtime_utc % 1.0 != 0.0 for info in infos):
        return "mtime", "the files keep their modification times to the sub-second: the end of each recording"
    if teslacam:
        return "filename", "TeslaCam names give each clip's start in the car's local time: set the time zone"
    if infos and all(info.creation_time is not None for info in infos):
        return "container", "every clip carries a creation_time tag (its start)"
    return "manual", "no clock the clips carry can be trusted: type a clip's start or end time in UTC"
