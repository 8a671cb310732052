"""Which clips to export and which rig camera filmed each: files and folders given on the command line.

A folder contributes the video files directly inside it; a folder without videos that holds JPEG images is one
clip of stills (`core.export.stills`; its camera named by the folder, as a video's by its stem); a folder with
neither (a `TeslaCam/` folder, or any folder above one) is searched below for TeslaCam clips
(`core.tesla.clips.find_clips`: RecentClips, SavedClips and SentryClips events, a clip saved twice kept once).
A clip belongs to the rig camera named by its TeslaCam suffix (`...-front.mp4`, `...-left_repeater.mp4`, matched
as `core.tesla.clips.map_cameras_to_rig` does: case, aliases such as `rear`, or a rig entry's `tesla_camera`
key), else by its file stem (`front.mp4`), else to the only camera of the rig (or the one `--camera` names).
Clips found by searching a folder whose camera the rig lacks are left out with a warning; a clip named on the
command line is an error then. Clips are ordered by camera, then by start (TeslaCam name, else file name), so
consecutive one-minute clips come in order.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from core.errors import GeorigInputError
from core.export.stills import jpeg_files
from core.fileio.kinds import IMAGE_SUFFIXES
from core.rig import Rig, RigCamera
from core.timing.filenames import parse_teslacam_name
from core.video.reader import VIDEO_SUFFIXES


@dataclass(frozen=True)
class Clip:
    path: Path             # a video file, or a folder of JPEG stills (`core.export.stills`)
    camera: RigCamera


def _video_files(sources, warnings: list[str]) -> dict[Path, bool]:
    """Video files of `sources`, each with True when named on the command line or directly in a given folder."""
    from core.tesla.clips import find_clips

    files: dict[Path, bool] = {}
    for source in sources:
        source = Path(source)
        if source.is_dir():
            found = sorted(p for p in source.iterdir() if p.is_file() and p.suffix.lower() in VIDEO_SUFFIXES
                           and not p.name.startswith("."))
            stills = jpeg_files(source)
            if found:
                files.update((p.resolve(), True) for p in found)
                if stills:
                    warnings.append(f"{source}: {len(stills)} JPEG still(s) beside the videos not exported (give "
                                    "a folder that holds only the stills to export them)")
                continue
            if stills:
                files[source.resolve()] = True
                continue
            tesla_clips, duplicates, _ = find_clips(source)
            if not tesla_clips:
                raise GeorigInputError(f"no video files ({', '.join(VIDEO_SUFFIXES)}) or JPEG stills in this "
                                       "folder, nor TeslaCam clips below it", source)
            if duplicates:
                warnings.append(f"{source}: {len(duplicates)} clip(s) saved twice (RecentClips and an event "
                                "folder) exported once")
            for clip in tesla_clips:
                files.setdefault(clip.path.resolve(), False)
        elif source.is_file():
            if source.suffix.lower() in IMAGE_SUFFIXES:   # PyAV would open it as a one-frame video on the mtime
                raise GeorigInputError("a still image: stills are exported as a folder (give the folder that holds "
                                       "them; their times come from EXIF)", source)
            files[source.resolve()] = True
        else:
            raise GeorigInputError("file not found", source)
    return files


def _camera_for(path: Path, rig: Rig, only: str | None, named_by_user: bool,
                warnings: list[str]) -> RigCamera | None:
    """The rig camera of a clip, None when `only` excludes it or a searched clip's camera is not in the rig;
    an error when it cannot be told."""
    from core.tesla.clips import map_cameras_to_rig

    named = parse_teslacam_name(path.name)
    if named is not None:
        mapping, _ = map_cameras_to_rig([named[1]], rig)
        entry = mapping.get(named[1])
        if entry is not None:
            return None if only is not None and entry.name != only else entry
        if only is not None:
            return None
        if not named_by_user:
            warnings.append(f"{path}: TeslaCam camera {named[1]!r} is not in the rig (has: {', '.join(rig.names)}); "
                            "clip left out")
            return None
        raise GeorigInputError(f"TeslaCam camera {named[1]!r} is not in the rig (has: {', '.join(rig.names)}); "
                               "add it to rig.json or choose one with --camera", path)
    if path.stem in rig.names:
        return None if only is not None and path.stem != only else rig.camera(path.stem)
    if only is not None:
        return rig.camera(only)
    if len(rig.cameras) == 1:
        return rig.cameras[0]
    raise GeorigInputError(f"cannot tell which rig camera filmed this clip (rig has: {', '.join(rig.names)}): "
                           f"name it <camera>{'' if path.is_dir() else '.mp4'} or pass --camera NAME", path)


def discover_clips(sources, rig: Rig, camera: str | None = None, warnings: list[str] | None = None) -> list[Clip]:
    """The clips to export, each with its rig camera, in order (module docstring). Clips left out and clips
    found twice are reported in `warnings`."""
    warnings = warnings if warnings is not None else []
    if camera is not None:
        rig.camera(camera)  # an unknown name is an error naming the rig's cameras
    clips = []
    for path, named_by_user in _video_files(sources, warnings).items():
        rig_camera = _camera_for(path, rig, camera, named_by_user, warnings)
        if rig_camera is not None:
            clips.append(Clip(path, rig_camera))
    if not clips:
        raise GeorigInputError(f"no clip of camera {camera!r} among the inputs" if camera else "no clips to export")

    def order(clip: Clip):
        named = parse_teslacam_name(clip.path.name)
        return (rig.names.index(clip.camera.name), named[0].isoformat() if named else "", clip.path.name)

    return sorted(clips, key=order)
