"""Small independent writers of GoPro GPMF payloads and CAMM samples for the tests, from the published specs
(gopro/gpmf-parser README; developers.google.com/streetview/publish/camm-spec), sharing no code with
`core.telemetry`."""
from __future__ import annotations

import datetime as dt
import struct

import numpy as np

GPS_EPOCH = dt.datetime(1980, 1, 6, tzinfo=dt.timezone.utc)
GPS_MINUS_UTC_2024_S = 18.0  # leap seconds since 2017-01-01 (IERS Bulletin C)


def klv(key: str, type_char: str, size: int, repeat: int, data: bytes) -> bytes:
    assert len(data) == size * repeat, (key, len(data), size, repeat)
    return struct.pack(">4scBH", key.encode(), type_char.encode("latin-1"), size, repeat) + data + \
        b"\x00" * (-len(data) % 4)


def nested(key: str, *items: bytes) -> bytes:
    body = b"".join(items)
    return struct.pack(">4scBH", key.encode(), b"\x00", 1, len(body)) + body


def text(key: str, value: str) -> bytes:
    data = value.encode()
    return klv(key, "c", len(data), 1, data)


def gpsu(t_utc: float) -> bytes:
    moment = dt.datetime.fromtimestamp(t_utc, tz=dt.timezone.utc)
    return klv("GPSU", "U", 16, 1, (moment.strftime("%y%m%d%H%M%S.") + f"{moment.microsecond // 1000:03d}").encode())


def gps5_payload(t_utc_first: float, lat, lon, alt, speed, fix: int = 3, dop: float = 1.5,
                 device: str = "HERO9 Black", cori=None, grav=None, with_gpsu: bool = True) -> bytes:
    """One 1-second GPMF payload: a DEVC with a GPS5 stream (GPSU = UTC of the first sample unless not
    `with_gpsu`, GPSF, GPSP) and,
    when given, CORI (N, 4 quaternions w x y z) and GRAV (N, 3) streams."""
    scal = np.array([1e7, 1e7, 1e3, 1e3, 1e2])
    values = np.column_stack([lat, lon, alt, speed, speed]) * scal
    rows = np.round(values).astype(">i4")
    gps = nested("STRM", text("STNM", "GPS (Lat., Long., Alt., 2D speed, 3D speed)"),
                 klv("GPSF", "L", 4, 1, struct.pack(">I", fix)), gpsu(t_utc_first) if with_gpsu else b"",
                 klv("GPSP", "S", 2, 1, struct.pack(">H", int(round(dop * 100)))),
                 klv("SCAL", "l", 4, 5, scal.astype(">i4").tobytes()),
                 klv("GPS5", "l", 20, len(rows), rows.tobytes()))
    streams = [gps]
    if cori is not None:
        q = np.round(np.asarray(cori) * 32767).astype(">i2")
        streams.append(nested("STRM", text("STNM", "CameraOrientation"),
                              klv("SCAL", "s", 2, 1, struct.pack(">h", 32767)), klv("CORI", "s", 8, len(q), q.tobytes())))
    if grav is not None:
        g = np.round(np.asarray(grav) * 32767).astype(">i2")
        streams.append(nested("STRM", text("STNM", "Gravity Vector"),
                              klv("SCAL", "s", 2, 1, struct.pack(">h", 32767)), klv("GRAV", "s", 6, len(g), g.tobytes())))
    return nested("DEVC", klv("DVID", "L", 4, 1, struct.pack(">I", 1)), text("DVNM", device), *streams)


def gps9_payload(t_utc, lat, lon, alt, speed, fix: int = 3, dop: float = 1.2) -> bytes:
    """One GPMF payload with a GPS9 stream (per-sample UTC as days since 2000 and seconds since midnight)."""
    epoch2000 = dt.datetime(2000, 1, 1, tzinfo=dt.timezone.utc).timestamp()
    days = np.floor((np.asarray(t_utc) - epoch2000) / 86400.0)
    seconds = np.asarray(t_utc) - epoch2000 - days * 86400.0
    scal = [1e7, 1e7, 1e3, 1e3, 1e2, 1, 1e3, 1e2, 1]
    dtype = np.dtype([("lat", ">i4"), ("lon", ">i4"), ("alt", ">i4"), ("s2", ">i4"), ("s3", ">i4"),
                      ("days", ">i4"), ("secs", ">i4"), ("dop", ">u2"), ("fix", ">u2")])
    records = np.zeros(len(lat), dtype=dtype)
    for name, values, s in zip(dtype.names, (lat, lon, alt, speed, speed, days, seconds,
                                             np.full(len(lat), dop), np.full(len(lat), fix)), scal):
        records[name] = np.round(np.asarray(values) * s)
    gps = nested("STRM", text("STNM", "GPS (Lat., Long., Alt., 2D, 3D, days, secs, DOP, fix)"),
                 text("TYPE", "lllllllSS"), klv("SCAL", "l", 4, 9, np.array(scal).astype(">i4").tobytes()),
                 klv("GPS9", "?", 32, len(records), records.tobytes()))
    return nested("DEVC", klv("DVID", "L", 4, 1, struct.pack(">I", 1)), text("DVNM", "HERO11 Black"), gps)


def camm_gps(t_utc: float, lat: float, lon: float, alt: float, v_east: float, v_north: float, fix: int = 3,
             sigma_h: float = 2.5, sigma_v: float = 4.0) -> bytes:
    gps_time = t_utc + GPS_MINUS_UTC_2024_S - GPS_EPOCH.timestamp()
    return struct.pack("<HHdiddfffffff", 0, 6, gps_time, fix, lat, lon, alt, sigma_h, sigma_v, v_east, v_north,
                       0.0, 0.3)


def camm_vector(kind: int, x: float, y: float, z: float) -> bytes:
    return struct.pack("<HH3f", 0, kind, x, y, z)
