"""`--time-offset auto` for a clip with its own GNSS (GoPro GPMF, CAMM) when a precise trajectory (PPK) is
given: the camera's GNSS is then only a clock, matched against the trajectory by `core.sync.offset`."""
from __future__ import annotations

import numpy as np

from core.progress import Progress
from core.telemetry.mp4track import read_data_track
from core.telemetry.reader import UERE_SIGMA_M, require_fixes, telemetry_from_track
from core.trajectory.model import Trajectory
from core.video.reader import VideoInfo


def estimate_video_offset(info: VideoInfo, frame_times_utc: np.ndarray, trajectory: Trajectory,
                          progress: Progress | None = None, max_offset_s: float | None = None):
    """A clip's clock offset against `trajectory` from whatever the clip carries: its own GNSS (GPMF, CAMM:
    `estimate_telemetry_offset`), else a Tesla clip's SEI (`core.sync.offset.estimate_clip_offset`)."""
    from core.sync.offset import MAX_OFFSET_S, estimate_clip_offset

    limit = MAX_OFFSET_S if max_offset_s is None else max_offset_s
    estimate = estimate_telemetry_offset(info, frame_times_utc, trajectory, limit)
    if estimate is not None:
        return estimate
    return estimate_clip_offset(info.path, frame_times_utc, trajectory, progress=progress, max_offset_s=limit)


def estimate_telemetry_offset(info: VideoInfo, frame_times_utc: np.ndarray, trajectory: Trajectory,
                              max_offset_s: float):
    """The clip's `SyncResult` from its camera GNSS against `trajectory`, or None for a clip without a camera
    telemetry track (a Tesla clip: `core.sync.offset.estimate_clip_offset` then). `frame_times_utc`: every
    frame's UTC on the clip's chosen clock; the GNSS samples are put on the same clock by their PTS."""
    from core.sync.offset import estimate_gnss_offset

    track = read_data_track(info.path)
    if track is None:
        return None
    telemetry = telemetry_from_track(track)
    gnss = require_fixes(telemetry)
    keep = gnss.has_fix
    clip_start = float(frame_times_utc[0] - info.frame_times_s[0])
    sigma = float(np.nanmedian(gnss.sigma_h[keep])) if np.isfinite(gnss.sigma_h[keep]).any() else UERE_SIGMA_M
    result = estimate_gnss_offset(info.path, clip_start + gnss.t_video_s[keep], gnss.lat[keep], gnss.lon[keep],
                                  gnss.speed_mps[keep], trajectory, receiver_sigma_m=sigma, max_offset_s=max_offset_s)
    result.warnings[:0] = telemetry.warnings
    return result
