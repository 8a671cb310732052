"""Google Camera Motion Metadata (CAMM): the samples of a 'camm' track, parsed by type.

Why a hand-written parser: CAMM is eight fixed little-endian records (developers.google.com/streetview/
publish/camm-spec) with no Python library beyond application code (mapillary_tools, which the tests use as the
independent reader). Each sample: uint16 reserved (0), uint16 type, then the payload:

0 angle_axis float[3] (rad: rotation from the camera to the local world frame), 1 exposure (int32 pixel
exposure and rolling-shutter skew, ns), 2 gyro float[3] (rad/s, camera frame), 3 acceleration float[3]
(m/s^2, camera frame), 4 position float[3] (m, local), 5 min GPS double[3] (lat, lon deg, altitude m),
6 GPS: double time_gps_epoch (s since 1980-01-06, GPS time), int32 fix type (0 none, 2 2D, 3 3D), double lat,
double lon, float altitude (m, WGS84 ellipsoid), float horizontal and vertical accuracy (m), float velocity
east, north, up (m/s), float speed accuracy (m/s); 7 magnetic field float[3] (microtesla).

A sample's time is its PTS on the video timeline (the spec: "the sample time is the time of the measurement").
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from core.telemetry.mp4track import CAMM_PAYLOAD_BYTES

CAMM_TYPE_NAMES = {0: "angle_axis", 1: "exposure", 2: "gyro", 3: "acceleration", 4: "position", 5: "min_gps",
                   6: "gps", 7: "magnetic_field"}
_FORMATS = {0: "<3f", 1: "<2i", 2: "<3f", 3: "<3f", 4: "<3f", 5: "<3d", 6: "<didd7f", 7: "<3f"}
GPS_FIELDS = ("time_gps_epoch", "gps_fix_type", "latitude", "longitude", "altitude", "horizontal_accuracy",
              "vertical_accuracy", "velocity_east", "velocity_north", "velocity_up", "speed_accuracy")


@dataclass
class CammTelemetry:
    """Per CAMM type present: (t_video_s (N,), values (N, k) float64); `gps` columns are `GPS_FIELDS`,
    `min_gps` lat, lon, alt. `damaged` lists the samples that did not parse (index in the track)."""

    records: dict[str, tuple[np.ndarray, np.ndarray]]
    samples: int
    damaged: list[int]


def parse_sample(payload: bytes) -> tuple[int, tuple]:
    """(type, values) of one CAMM sample. ValueError when it is not one."""
    if len(payload) < 4:
        raise ValueError(f"{len(payload)} bytes, a CAMM sample has at least 4")
    reserved, kind = struct.unpack_from("<HH", payload, 0)
    if reserved != 0 or kind not in _FORMATS:
        raise ValueError(f"not a CAMM sample (header {reserved}, type {kind})")
    if len(payload) != 4 + CAMM_PAYLOAD_BYTES[kind]:
        raise ValueError(f"CAMM type {kind} sample of {len(payload)} bytes, expected {4 + CAMM_PAYLOAD_BYTES[kind]}")
    return kind, struct.unpack_from(_FORMATS[kind], payload, 4)


def parse_samples(t_s: np.ndarray, payloads: list[bytes]) -> CammTelemetry:
    """Every sample of a 'camm' track (`t_s`: their PTS on the video timeline) by type."""
    rows: dict[int, tuple[list[float], list[tuple]]] = {}
    damaged: list[int] = []
    for index, payload in enumerate(payloads):
        try:
            kind, values = parse_sample(payload)
        except (ValueError, struct.error):
            damaged.append(index)
            continue
        times, data = rows.setdefault(kind, ([], []))
        times.append(float(t_s[index]))
        data.append(values)
    records = {CAMM_TYPE_NAMES[k]: (np.asarray(t, dtype=np.float64), np.asarray(v, dtype=np.float64))
               for k, (t, v) in sorted(rows.items())}
    return CammTelemetry(records=records, samples=len(payloads), damaged=damaged)
