"""GoPro GPMF telemetry: the KLV payloads of a 'gpmd' track, parsed into GNSS and IMU samples.

Why a hand-written parser: GPMF is a small, fully specified KLV format (gopro/gpmf-parser's README: 8-byte
header = FourCC, type char, structure size, big-endian repeat count; data padded to 4 bytes; type 0 nests) and
GoPro's reference parser is C with no maintained Python binding. mapillary_tools (PyPI) parses it too but as
an application, not a library with a stable API; the tests check this parser against it point for point.

What is read, per device (`DEVC`), stream (`STRM`) by stream, with the sticky keys before the data applying to
it (`SCAL` divisors, `TYPE` for complex structures, `ORIN`/`ORIO` axis order):
- GPS9 (HERO11+): lat, lon, alt, 2D speed, 3D speed, days since 2000, seconds since midnight (UTC), DOP, fix
  per sample. GPS5 (HERO5-10): lat, lon, alt, 2D speed, 3D speed per sample, with per payload `GPSU` (UTC of
  the payload's first sample, yymmddhhmmss.sss), `GPSF` (0 no lock, 2 2D, 3 3D) and `GPSP` (DOP x 100);
  `GPSA` 'MSLV' marks altitudes above mean sea level (else WGS84 ellipsoid, as the spec states for GPS5).
- ACCL (m/s^2), GYRO (rad/s), in the camera's sensor axes as stored; CORI (camera orientation quaternion
  w, x, y, z relative to the first frame) and GRAV (gravity direction, unit vector, camera axes).
Timing: a payload covers its packet's [PTS, PTS + duration) on the video timeline and its n samples of a
stream are spread evenly over it (sample i at PTS + i * duration / n), as GoPro's documentation and
mapillary_tools do. The first device with GPS gives the GNSS, from its first stream with GPS9 or GPS5 in each
payload (as mapillary_tools chooses).
"""
from __future__ import annotations

import datetime as dt
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.errors import GeorigInputError

_NUMERIC = {"b": ">i1", "B": ">u1", "s": ">i2", "S": ">u2", "l": ">i4", "L": ">u4", "j": ">i8", "J": ">u8",
            "f": ">f4", "d": ">f8", "q": ">i4", "Q": ">i8"}
_Q_SCALE = {"q": 65536.0, "Q": 4294967296.0}  # Q15.16 and Q31.32 fixed point
_GPS_EPOCH_2000 = dt.datetime(2000, 1, 1, tzinfo=dt.timezone.utc).timestamp()
IMU_KEYS = ("ACCL", "GYRO", "CORI", "GRAV")


@dataclass
class Klv:
    key: str
    type: str            # one character; "\x00" for nested
    size: int            # structure size, bytes
    repeat: int
    data: bytes          # size * repeat bytes, padding removed
    children: list["Klv"] = field(default_factory=list)

    def text(self) -> str:
        return self.data.split(b"\x00", 1)[0].decode("latin-1")

    def values(self, type_string: str | None = None) -> np.ndarray:
        """(repeat, elements) float64 for numeric types; a complex ('?') one needs its `TYPE` string."""
        if self.type == "?":
            if not type_string:
                raise ValueError(f"{self.key}: complex type without TYPE")
            dtype = np.dtype([(f"f{i}", _NUMERIC[c]) for i, c in enumerate(type_string)])
            if dtype.itemsize != self.size:
                raise ValueError(f"{self.key}: TYPE {type_string!r} is {dtype.itemsize} bytes, samples {self.size}")
            records = np.frombuffer(self.data, dtype=dtype, count=self.repeat)
            return np.column_stack([records[name].astype(np.float64) for name in dtype.names])
        if self.type not in _NUMERIC:
            raise ValueError(f"{self.key}: type {self.type!r} is not numeric")
        item = np.dtype(_NUMERIC[self.type])
        per_sample = self.size // item.itemsize
        out = np.frombuffer(self.data, dtype=item, count=self.repeat * per_sample).astype(np.float64)
        out = out.reshape(self.repeat, per_sample)
        return out / _Q_SCALE[self.type] if self.type in _Q_SCALE else out


def parse_klv(data: bytes, offset: int = 0, end: int | None = None) -> list[Klv]:
    """The KLV items of `data[offset:end]` (nested ones parsed into `children`). ValueError when damaged."""
    end = len(data) if end is None else end
    items: list[Klv] = []
    while offset + 8 <= end:
        key, type_byte, size, repeat = struct.unpack_from(">4scBH", data, offset)
        if key == b"\x00\x00\x00\x00":
            break  # zero padding at the end of a payload
        if not all(32 <= c < 127 for c in key):
            raise ValueError(f"bad FourCC {key!r} at byte {offset}")
        length = size * repeat
        start = offset + 8
        if start + length > end:
            raise ValueError(f"{key.decode()} at byte {offset} runs past the end ({start + length} > {end})")
        item = Klv(key.decode("ascii"), type_byte.decode("latin-1"), size, repeat, data[start:start + length])
        if type_byte == b"\x00":
            item.children = parse_klv(data, start, start + length)
        items.append(item)
        offset = start + length + (-length % 4)
    return items


@dataclass
class GpmfGnss:
    """GNSS samples of the whole track (one row per sample, on the video timeline)."""

    t_video_s: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    alt: np.ndarray
    speed_2d_mps: np.ndarray
    speed_3d_mps: np.ndarray
    fix: np.ndarray          # 0 none, 2 2D, 3 3D
    dop: np.ndarray          # dilution of precision (GPSP / 100, or GPS9's), NaN unknown
    utc: np.ndarray          # UTC of the sample where the data has it (GPS9 every sample, GPSU the first of a payload)
    payload: np.ndarray      # index of the payload the sample came from
    key: str                 # "GPS5" or "GPS9"
    altitude_msl: bool       # GPSA 'MSLV': altitudes above mean sea level


@dataclass
class GpmfTelemetry:
    devices: dict[int, str]                       # DVID -> DVNM
    gnss: GpmfGnss | None
    gnss_device: str
    gnss_device_id: int | None                    # DVID; 1 is the camera itself (GPMF spec)
    imu: dict[str, tuple[np.ndarray, np.ndarray]]  # key -> (t_video_s (N,), values (N, k)) for IMU_KEYS present
    payloads: int
    damaged_payloads: list[int]


def _gpsu_utc(text: str) -> float:
    return dt.datetime.strptime(text, "%y%m%d%H%M%S.%f").replace(tzinfo=dt.timezone.utc).timestamp()


def _scaled(values: np.ndarray, scal: np.ndarray | None) -> np.ndarray:
    if scal is None:
        return values
    divisor = scal.ravel()
    divisor = np.where(divisor == 0, 1.0, divisor)
    if divisor.size == 1 or divisor.size == values.shape[1]:
        return values / divisor
    return values


def _axis_matrix(orin: str, orio: str) -> np.ndarray:
    """ORIN (output axes) from ORIO (input axes): +-1 entries, as GoPro's spec builds it ('y' is -Y)."""
    matrix = np.zeros((len(orin), len(orio)))
    for i, out in enumerate(orin):
        for j, inp in enumerate(orio):
            if inp == out:
                matrix[i, j] = 1.0
            elif inp.upper() == out.upper():
                matrix[i, j] = -1.0
    return matrix


def _streams(device: Klv):
    """(data key, data KLV, sticky dict) of each stream of a device: the last non-metadata key is the data."""
    for strm in device.children:
        if strm.key != "STRM":
            continue
        sticky: dict[str, Klv] = {}
        for item in strm.children:
            sticky[item.key] = item
        for key in ("GPS9", "GPS5") + IMU_KEYS:
            if key in sticky:
                yield key, sticky[key], sticky
                break


def parse_payloads(t_s: np.ndarray, duration_s: np.ndarray, payloads: list[bytes]) -> GpmfTelemetry:
    """GNSS and IMU samples from a 'gpmd' track's payloads (`t_s`, `duration_s`: the packets' PTS and durations
    on the video timeline). A payload that does not parse is skipped and listed in `damaged_payloads`."""
    devices: dict[int, str] = {}
    gnss_rows: list[dict] = []
    gnss_device_id: int | None = None
    imu: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    damaged: list[int] = []
    msl = False
    for index, payload in enumerate(payloads):
        try:
            items = parse_klv(payload)
        except (ValueError, UnicodeDecodeError):
            damaged.append(index)
            continue
        start, length = float(t_s[index]), float(duration_s[index])
        for device in (item for item in items if item.key == "DEVC"):
            dvid_item = next((c for c in device.children if c.key == "DVID"), None)
            dvid = int(dvid_item.values()[0, 0]) if dvid_item is not None and dvid_item.type in _NUMERIC else 2 ** 32
            name = next((c.text() for c in device.children if c.key == "DVNM"), "")
            devices.setdefault(dvid, name)
            gps_done = False
            for key, data, sticky in _streams(device):
                try:
                    if key in ("GPS9", "GPS5"):
                        if gps_done or (gnss_device_id is not None and dvid != gnss_device_id):
                            continue
                        row = _gps_rows(key, data, sticky, start, length, index)
                        if row is None:
                            continue
                        gps_done = True
                        gnss_device_id = dvid
                        msl = msl or ("GPSA" in sticky and sticky["GPSA"].data[:4] == b"MSLV")
                        gnss_rows.append(row)
                    elif dvid == min(devices):
                        values = _scaled(data.values(), sticky["SCAL"].values() if "SCAL" in sticky else None)
                        if key in ("ACCL", "GYRO") and "ORIN" in sticky and "ORIO" in sticky:
                            values = values @ _axis_matrix(sticky["ORIN"].text(), sticky["ORIO"].text()).T
                        n = values.shape[0]
                        imu.setdefault(key, []).append((start + np.arange(n) * (length / n), values))
                except (ValueError, KeyError, IndexError):
                    damaged.append(index)
    gnss = _stack_gnss(gnss_rows, msl) if gnss_rows else None
    return GpmfTelemetry(devices=devices, gnss=gnss,
                         gnss_device=devices.get(gnss_device_id, "") if gnss_device_id is not None else "",
                         gnss_device_id=gnss_device_id,
                         imu={k: (np.concatenate([t for t, _ in v]), np.vstack([x for _, x in v]))
                              for k, v in imu.items()},
                         payloads=len(payloads), damaged_payloads=sorted(set(damaged)))


def _gps_rows(key: str, data: Klv, sticky: dict[str, Klv], start: float, length: float, index: int) -> dict | None:
    scal = sticky["SCAL"].values() if "SCAL" in sticky else None
    if scal is None or np.any(scal == 0):
        return None
    type_string = sticky["TYPE"].text() if "TYPE" in sticky else None
    values = _scaled(data.values(type_string), scal)
    n = values.shape[0]
    if n == 0:
        return None
    t = start + np.arange(n) * (length / n)
    if key == "GPS9":
        if values.shape[1] != 9:
            raise ValueError(f"GPS9 with {values.shape[1]} values")
        utc = _GPS_EPOCH_2000 + values[:, 5] * 86400.0 + values[:, 6]
        fix, dop = values[:, 8], values[:, 7]
    else:
        if values.shape[1] != 5:
            raise ValueError(f"GPS5 with {values.shape[1]} values")
        utc = np.full(n, np.nan)
        if "GPSU" in sticky:
            try:
                utc[0] = _gpsu_utc(sticky["GPSU"].text())
            except ValueError:
                pass
        fix = np.full(n, float(sticky["GPSF"].values()[0, 0]) if "GPSF" in sticky else np.nan)
        dop = np.full(n, float(sticky["GPSP"].values()[0, 0]) / 100.0 if "GPSP" in sticky else np.nan)
    return {"t": t, "lat": values[:, 0], "lon": values[:, 1], "alt": values[:, 2], "s2": values[:, 3],
            "s3": values[:, 4], "fix": fix, "dop": dop, "utc": utc, "payload": np.full(n, index), "key": key}


def _stack_gnss(rows: list[dict], msl: bool) -> GpmfGnss:
    def cat(name):
        return np.concatenate([r[name] for r in rows]).astype(np.float64)

    return GpmfGnss(t_video_s=cat("t"), lat=cat("lat"), lon=cat("lon"), alt=cat("alt"), speed_2d_mps=cat("s2"),
                    speed_3d_mps=cat("s3"), fix=cat("fix"), dop=cat("dop"), utc=cat("utc"),
                    payload=np.concatenate([r["payload"] for r in rows]).astype(np.int64), key=rows[0]["key"],
                    altitude_msl=msl)


def read_gpmf_raw(path: str | Path) -> GpmfTelemetry:
    """One raw GPMF payload file (as gpmf-parser's samples), timed as one payload of 1 s from 0."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise GeorigInputError(f"cannot read: {exc.strerror or exc}", path) from None
    return parse_payloads(np.zeros(1), np.ones(1), [data])
