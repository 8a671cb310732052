"""Clips of the known drive (`telemetry_drive`) with their own telemetry, written into a folder: the telemetry
tests' session fixtures and the app tests build them with these (a module of its own, importable from either)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mp4_muxer import add_data_track
from telemetry_drive import DURATION_S, FPS, RADIUS_M, SPEED_MPS, START_UTC, camera_rotvec, truth
from telemetry_writers import camm_gps, camm_vector


def write_plain_video(path: Path) -> Path:
    """A DURATION_S clip at FPS of grey frames (48 x 64), no data track."""
    from core.video.writer import write_video

    n = int(DURATION_S * FPS)
    frames = [np.full((48, 64, 3), (i * 5) % 255, np.uint8) for i in range(n)]
    return write_video(path, frames, np.arange(n) / FPS, FPS)


def write_camm_clip(folder: Path, orientation: bool = True) -> Path:
    """The drive as a CAMM clip: GPS (true UTC), the camera's angle_axis (mount CAMM_BORESIGHT_DEG; left out
    unless `orientation`), acceleration and gyro every 100 ms, 25 ms apart."""
    video = write_plain_video(folder / "plain.mp4")
    samples, deltas = [], []
    step_ms = 25
    for k in range(int(DURATION_S * 10)):
        t = k / 10.0
        lat, lon, height, _ = truth(t)
        angle = SPEED_MPS / RADIUS_M * t
        v_east, v_north = SPEED_MPS * np.cos(angle), SPEED_MPS * np.sin(angle)
        samples += [camm_gps(START_UTC + t, float(lat), float(lon), float(height), v_east, v_north),
                    *([camm_vector(0, *camera_rotvec(t))] if orientation else []),
                    camm_vector(3, 0.0, 0.0, 9.81), camm_vector(2, 0.0, 0.0, 0.2)]
        deltas += [step_ms] * 4 if orientation else [step_ms, step_ms, 2 * step_ms]   # GPS every 100 ms
    return add_data_track(video, folder / "VID_20240612_153000.mp4", b"camm", samples, deltas)
