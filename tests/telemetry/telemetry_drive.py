"""The telemetry tests' known drive and clocks, in a module of its own (test modules import it; `from conftest
import` finds another folder's conftest under xdist)."""
from __future__ import annotations

import calendar

import numpy as np

START_UTC = calendar.timegm((2024, 6, 12, 15, 30, 0)) + 0.25   # true UTC of t_video = 0
LOCAL_AS_UTC_S = -7 * 3600.0                                    # a camera set to PDT writing it as UTC
DURATION_S = 6.0
FPS = 10.0
GPS_HZ = 18
LAT0, LON0 = 37.80, -122.40
RADIUS_M = 60.0
SPEED_MPS = 12.0


def truth(t_video):
    """The drive: a circle of RADIUS_M at SPEED_MPS, as (lat, lon, height, speed) at video times (s)."""
    t = np.asarray(t_video, dtype=np.float64)
    angle = SPEED_MPS / RADIUS_M * t
    east, north = RADIUS_M * np.sin(angle), RADIUS_M * (1.0 - np.cos(angle))
    lat = LAT0 + np.degrees(north / 6_378_137.0)
    lon = LON0 + np.degrees(east / (6_378_137.0 * np.cos(np.radians(LAT0))))
    return lat, lon, 20.0 + 0.5 * t, np.full_like(t, SPEED_MPS)


CAMM_BORESIGHT_DEG = {"yaw": 10.0, "pitch": -5.0, "roll": 1.5}   # the 360 camera's mount on the car


def camera_rotvec(t: float) -> np.ndarray:
    """CAMM angle_axis of the camera at video time t: R_world_camera (ENU, OpenCV axes) of a camera mounted with
    CAMM_BORESIGHT_DEG on the car driving `truth` (heading 90 deg - turned angle, pitch from the climb). Built
    with `core.synthetic.independent`, not the rotations the attitude code under test uses."""
    from scipy.spatial.transform import Rotation

    from core.synthetic.independent import boresight_axes, vehicle_axes

    heading = 90.0 - np.degrees(SPEED_MPS / RADIUS_M * t)
    pitch = np.degrees(np.arctan2(0.5, SPEED_MPS))
    R_world_camera = vehicle_axes(heading, pitch) @ boresight_axes(
        CAMM_BORESIGHT_DEG["yaw"], CAMM_BORESIGHT_DEG["pitch"], CAMM_BORESIGHT_DEG["roll"])
    return Rotation.from_matrix(R_world_camera).as_rotvec()


GPS_CLOCK_ERROR_S = 0.3   # the camera's GPSU runs this far ahead of true UTC (a receiver's timing, or GPSU tie)
