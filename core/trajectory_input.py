"""`read_trajectory`: any trajectory a user gives Georig: a GNSS file (`core.trajectory`, format from its content)
or a video with its own telemetry (a camera's GNSS track, GoPro GPMF or CAMM: `core.telemetry`; else a Tesla
clip's SEI track, `core.tesla.telemetry.read_sei_trajectory`).

The one place where they meet, so that `core.trajectory` depends on neither `core.tesla` nor `core.telemetry` (a
contract tests/core/test_contracts.py checks). Workflows and the app read a user's `--trajectory` through here.
"""
from __future__ import annotations

from pathlib import Path

from core.progress import Progress
from core.trajectory.model import Trajectory


def read_video_track(path: Path, progress: Progress | None = None) -> Trajectory:
    """A video's own track: a camera's GNSS (GoPro GPMF, CAMM) where the video has such a track, else the car's
    track from the Tesla SEI telemetry of every frame."""
    from core.errors import GeorigInputError
    from core.telemetry.reader import camera_telemetry_trajectory

    trajectory = camera_telemetry_trajectory(path, progress)
    if trajectory is not None:
        return trajectory
    try:
        from core.tesla.telemetry import read_sei_trajectory
    except ModuleNotFoundError as exc:
        if exc.name is not None and (exc.name == "core.tesla" or exc.name.startswith("core.tesla.")):
            raise GeorigInputError("is a video; reading telemetry from videos is not available in this build",
                                   path) from None
        raise
    return read_sei_trajectory(path, progress=progress)


def read_trajectory(path: str | Path, gnss_time: str | None = None, min_quality=None,
                    progress: Progress | None = None) -> Trajectory:
    """`core.trajectory.reader.read_trajectory`, with videos read by `read_video_track`."""
    from core.trajectory.reader import read_trajectory as read_gnss

    return read_gnss(path, gnss_time=gnss_time, min_quality=min_quality, progress=progress,
                     read_video=read_video_track)
