"""Session data for the export tests: a rendered 20 s turn drive, exported once through the CLI, its JPEGs read back
by every independent reader (tests/exif_readers.py)."""
from __future__ import annotations

import contextlib
import io
import shutil
from dataclasses import dataclass
from pathlib import Path

import pytest

from core.synthetic.drive import DrivePaths, DriveTruth, make_drive, write_drive_dataset
from exif_readers import READERS, XMP_READERS, read_records

SMALL_VIDEO = (320, 240)


@dataclass
class ExportedDrive:
    truth: DriveTruth
    paths: DrivePaths
    outdir: Path
    cli_output: str

    @property
    def jpegs(self) -> list[Path]:
        return sorted(self.outdir.glob("*.jpg"))


@pytest.fixture(scope="session")
def turn_drive(tmp_path_factory) -> tuple[DriveTruth, DrivePaths]:
    """The issue's drive: 20 s, 11.2 m/s, a smooth 90-degree turn, GPST .pos at 5 Hz, 36 fps, 1.85 m lever arm."""
    truth = make_drive("turn", duration_s=20.0, speed_mps=11.2)
    paths = write_drive_dataset(tmp_path_factory.mktemp("turn_drive"), truth, video_size=SMALL_VIDEO, fps=36.0)
    return truth, paths


@pytest.fixture(scope="session")
def exported_turn(turn_drive, tmp_path_factory) -> ExportedDrive:
    from cli.main import main

    truth, paths = turn_drive
    outdir = tmp_path_factory.mktemp("turn_export") / "out"
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        status = main(["export", str(paths.videos["front"]), "--trajectory", str(paths.trajectory_pos),
                       "--rig", str(paths.rig_json), "--fps", "5", "-o", str(outdir)])
    assert status == 0
    return ExportedDrive(truth, paths, outdir, buffer.getvalue())


@pytest.fixture(scope="session", params=READERS)
def exif_records(request, exported_turn) -> dict[str, dict]:
    """Image name -> the tags of the turn export as one independent reader reads them (exiftool -n -G naming)."""
    return read_records(exported_turn.jpegs, request.param)


@pytest.fixture(scope="session", params=XMP_READERS)
def xmp_records(request, exported_turn) -> dict[str, dict]:
    """The same, through the readers that also parse the XMP packet."""
    return read_records(exported_turn.jpegs, request.param)


@pytest.fixture(scope="session")
def teslacam_folder(tmp_path_factory):
    """Two consecutive 4 s TeslaCam clips for each of a front and a back camera, in one folder (160x120)."""
    import dataclasses

    from core.synthetic.drive import default_rig

    truth = make_drive("turn", duration_s=8.0, turn_duration_s=7.5, rig=default_rig(("front", "back")))
    folder = tmp_path_factory.mktemp("teslacam") / "SavedClips"
    parts = []
    for k in range(2):
        part = dataclasses.replace(truth, video_start_utc=truth.video_start_utc + 4.0 * k, duration_s=4.0)
        paths = write_drive_dataset(tmp_path_factory.mktemp(f"part{k}"), part, video_size=(160, 120), fps=36.0,
                                    teslacam_names=True)
        parts.append(paths)
    folder.mkdir()
    for paths in parts:
        for video in paths.videos.values():
            stat = video.stat()
            target = folder / video.name
            shutil.copy2(video, target)
            assert target.stat().st_mtime == stat.st_mtime
    return truth, folder, parts


def teslacam_tree_from(flat: Path, root: Path) -> tuple[Path, Path]:
    """A TeslaCam folder as the car writes it, from the clips in `flat`: RecentClips, and an event folder in
    SavedClips holding a copy of the same clips. Returns (RecentClips, the event folder)."""
    recent, event = root / "RecentClips", root / "SavedClips" / "2024-06-12_11-30-05"
    recent.mkdir(parents=True)
    event.mkdir(parents=True)
    for video in sorted(flat.glob("*.mp4")):
        shutil.copy2(video, recent / video.name)
        shutil.copy2(video, event / video.name)
    return recent, event
