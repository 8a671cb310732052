"""Session data for the telemetry tests: a GoPro-like clip (synthetic video + GPMF payloads of a known drive),
a CAMM clip of the same drive, and MP4s carrying the real GPMF payloads of tests/data/gpmf. Built once."""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from mp4_muxer import add_data_track  # noqa: E402
from telemetry_clips import write_camm_clip, write_plain_video  # noqa: E402
from telemetry_drive import (DURATION_S, GPS_CLOCK_ERROR_S, GPS_HZ, LOCAL_AS_UTC_S, RADIUS_M,  # noqa: E402
                             SPEED_MPS, START_UTC, truth)
from telemetry_writers import gps5_payload  # noqa: E402

@dataclass
class Clip:
    path: Path
    start_utc: float     # true UTC of t_video = 0
    duration_s: float


def _gopro_payloads(gpsu_error_s: float = 0.0, orientation: bool = True) -> list[bytes]:
    """One GPMF payload a second of the `truth` drive at GPS_HZ: GPSU `gpsu_error_s` off true UTC, and with
    CORI (camera z axis down, turning with the car: left, so -angle about down) and GRAV when `orientation`."""
    payloads = []
    for k in range(int(DURATION_S)):
        t = k + np.arange(GPS_HZ) / GPS_HZ
        lat, lon, height, speed = truth(t)
        angle = SPEED_MPS / RADIUS_M * t
        cori = np.column_stack([np.cos(angle / 2), np.zeros_like(t), np.zeros_like(t), -np.sin(angle / 2)])
        grav = np.tile([0.0, 0.0, 1.0], (GPS_HZ, 1))
        payloads.append(gps5_payload(START_UTC + k + gpsu_error_s, lat, lon, height, speed,
                                     cori=cori if orientation else None, grav=grav if orientation else None))
    return payloads


@pytest.fixture(scope="session")
def gopro_clip(tmp_path_factory) -> Clip:
    folder = tmp_path_factory.mktemp("gopro")
    video = write_plain_video(folder / "plain.mp4")
    payloads = _gopro_payloads()
    path = add_data_track(video, folder / "GX010042.MP4", b"gpmd", payloads, [1000] * len(payloads),
                          creation_time_utc=START_UTC + LOCAL_AS_UTC_S)
    os.utime(path, (START_UTC + 3 * 86400, START_UTC + 3 * 86400))   # copied days later
    return Clip(path, START_UTC, DURATION_S)


@pytest.fixture(scope="session")
def camm_clip(tmp_path_factory) -> Clip:
    path = write_camm_clip(tmp_path_factory.mktemp("camm"))
    return Clip(path, START_UTC, DURATION_S)


@pytest.fixture(scope="session")
def real_gpmf_clips(tmp_path_factory, real_data) -> dict[str, Path]:
    """Each real GPMF payload of tests/data/gpmf (gopro/gpmf-parser samples, MIT/Apache-2.0) as the one
    payload of a 1 s clip's 'gpmd' track."""
    folder = tmp_path_factory.mktemp("real_gpmf")
    video = write_plain_video(folder / "plain.mp4")
    clips = {}
    for raw in sorted((real_data / "gpmf").glob("*.raw")):
        clips[raw.stem] = add_data_track(video, folder / f"{raw.stem}.mp4", b"gpmd", [raw.read_bytes()], [1001])
    return clips




@pytest.fixture(scope="session")
def gopro_clip_with_clock_error(tmp_path_factory) -> Clip:
    """The GoPro-like drive with its GPSU GPS_CLOCK_ERROR_S late, positions true."""
    folder = tmp_path_factory.mktemp("gopro_late")
    video = write_plain_video(folder / "plain.mp4")
    payloads = _gopro_payloads(GPS_CLOCK_ERROR_S, orientation=False)
    path = add_data_track(video, folder / "GX010043.MP4", b"gpmd", payloads, [1000] * len(payloads))
    return Clip(path, START_UTC, DURATION_S)


@pytest.fixture(scope="session")
def ppk_trajectory():
    """A precise (PPK-like) 10 Hz track of the same drive, true UTC, from 20 s before to 20 s after the clip."""
    from core.trajectory.model import Quality, Trajectory

    t_video = np.arange(-20.0, DURATION_S + 20.0, 0.1)
    lat, lon, height, _ = truth(t_video)
    n = len(t_video)
    return Trajectory(START_UTC + t_video, lat, lon, height, np.full(n, int(Quality.FIX)), np.full(n, 0.02),
                      np.full(n, 0.03), format="pos")
