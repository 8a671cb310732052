"""Plain CSV trajectories, such as `write_trajectory_csv` writes: a header row, then one epoch per row.

Columns (case-insensitive; comma, semicolon or tab separated):
- time: `utc`/`t_utc` (ISO 8601, or POSIX seconds) or `gpst` (ISO 8601 read as a GPST reading, converted to
  UTC): the column's name states the scale, so an ISO time without an offset is read in it. A column named
  `time`/`timestamp`/`datetime` states no scale: its ISO times need an offset (`Z`, `+02:00`), or the user
  chooses the scale (`gnss_time`, `--gnss-time utc|gpst`); a time without either is an error, never a guess
  (CONVENTIONS.md). Separate `date` and `time` columns (spreadsheet exports) are joined.
- `lat`/`latitude`, `lon`/`lng`/`longitude` (WGS84 degrees), `height_m`/`height`/`h`/`ellipsoidal_height`
  (ellipsoidal, m). A file whose only height column is `alt`/`altitude`/`ele`/`elevation` is read with a
  warning that such heights are often MSL.
- optional `sigma_h_m`/`sigma_h`, `sigma_v_m`/`sigma_v` (1-sigma, m), `q`/`quality` (1-7 or a name such as
  `fix`; default ESTIMATED).
Rows that cannot be read are skipped with a warning naming their line.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from core.errors import GeorigInputError
from core.timing.gpstime import utc_from_gpst
from core.timing.utc import parse_iso_utc
from core.trajectory.model import Quality, Trajectory
from core.trajectory.parsing import BadLines, check_lat_lon, finite_float, strict_int

_TIME = ("utc", "gpst", "time", "timestamp", "datetime", "t_utc")
_LAT = ("lat", "latitude", "lat_deg")
_LON = ("lon", "lng", "long", "longitude", "lon_deg")
_HEIGHT = ("height_m", "height", "h", "ellipsoidal_height", "h_m", "height_ellipsoidal_m")
_MSL_LIKE = ("alt", "altitude", "ele", "elevation", "alt_m", "altitude_m")
_SIGMA_H = ("sigma_h_m", "sigma_h", "sdh")
_SIGMA_V = ("sigma_v_m", "sigma_v", "sdv")
_Q = ("q", "quality", "gnss_q")


def _delimiter(header_line: str) -> str:
    return max((",", ";", "\t"), key=header_line.count)


def _names(header_line: str) -> list[str]:
    return [name.strip().strip('"').lower() for name in header_line.split(_delimiter(header_line))]


def _find(names: list[str], choices: tuple[str, ...]) -> int | None:
    return next((names.index(choice) for choice in choices if choice in names), None)


def looks_like_csv(lines: list[str]) -> bool:
    first = next((line for line in lines if line.strip() and not line.startswith("#")), "")
    names = _names(first)
    return (_find(names, _TIME) is not None and _find(names, _LAT) is not None
            and _find(names, _LON) is not None)


_SCALE_OF_COLUMN = {"utc": "UTC", "t_utc": "UTC", "gpst": "GPST"}


def _time(text: str, scale: str, naive_allowed: bool) -> float:
    """POSIX seconds or ISO 8601 in `scale` to UTC POSIX seconds. A time without a zone raises
    `GeorigInputError` unless `naive_allowed` (the column or the user states the scale)."""
    text = text.strip()
    try:
        t = finite_float(text)
    except ValueError:
        t = parse_iso_utc(text, naive_is_utc=naive_allowed, what="time")
    if scale == "GPST":
        t = float(utc_from_gpst(t))
    if not (0.0 < t < 1e10):
        raise ValueError(f"time {text!r} out of range")
    return t


def _quality(text: str) -> int:
    text = text.strip()
    if not text:
        return int(Quality.ESTIMATED)
    if text.isalpha():
        return int(Quality.parse(text))
    value = strict_int(text)
    return int(Quality(value))  # ValueError for an unknown number


def read_csv(path: Path, text: str, gnss_time: str | None = None) -> Trajectory:
    lines = text.splitlines()
    header_index = next((i for i, line in enumerate(lines) if line.strip() and not line.startswith("#")), None)
    if header_index is None:
        raise GeorigInputError("empty CSV", path)
    names = _names(lines[header_index])
    t_col, lat_col, lon_col = _find(names, _TIME), _find(names, _LAT), _find(names, _LON)
    if t_col is None or lat_col is None or lon_col is None:
        raise GeorigInputError("CSV header needs utc, lat and lon columns", path, line=header_index + 1)
    h_col = _find(names, _HEIGHT)
    warnings: list[str] = []
    if h_col is None:
        h_col = _find(names, _MSL_LIKE)
        if h_col is None:
            raise GeorigInputError("CSV header has no height column (height_m, ellipsoidal)", path,
                                   line=header_index + 1)
        warnings.append(f"{path}: height taken from column {names[h_col]!r}: such heights are often MSL, "
                        "not ellipsoidal")
    stated = _SCALE_OF_COLUMN.get(names[t_col])
    if stated is not None:
        scale, naive_allowed = stated, True
        if gnss_time is not None and gnss_time.upper() != scale:
            warnings.append(f"{path}: the time column is {names[t_col]!r}; --gnss-time {gnss_time} ignored")
    else:
        scale, naive_allowed = (gnss_time or "utc").upper(), gnss_time is not None
    sh_col, sv_col, q_col = _find(names, _SIGMA_H), _find(names, _SIGMA_V), _find(names, _Q)
    date_col = names.index("date") if "date" in names and names[t_col] == "time" else None
    reader = csv.reader(lines[header_index + 1:], delimiter=_delimiter(lines[header_index]))
    rows, bad = [], BadLines()
    for offset, fields in enumerate(reader):
        number = header_index + 2 + offset
        if not fields or (len(fields) == 1 and not fields[0].strip()) or fields[0].startswith("#"):
            continue
        try:
            if len(fields) < len(names):
                raise ValueError(f"{len(fields)} fields, expected {len(names)}")
            lat, lon = finite_float(fields[lat_col]), finite_float(fields[lon_col])
            check_lat_lon(lat, lon)
            height = finite_float(fields[h_col])
            if abs(height) > 1e5:
                raise ValueError(f"height {height} out of range")
            sigma_h = _optional_sigma(fields, sh_col)
            sigma_v = _optional_sigma(fields, sv_col)
            quality = _quality(fields[q_col]) if q_col is not None else int(Quality.ESTIMATED)
            stamp = fields[t_col] if date_col is None else f"{fields[date_col].strip()}T{fields[t_col].strip()}"
            try:
                t = _time(stamp, scale, naive_allowed)
            except GeorigInputError as exc:
                if "no time zone" in exc.message:  # a file-wide question, not a bad row: stop and say so
                    raise GeorigInputError(f"{exc.message}, and the column {names[t_col]!r} does not say which "
                                           "scale: add the zone (Z) or choose --gnss-time utc|gpst", path,
                                           line=number) from None
                raise ValueError(exc.message) from None
            rows.append((t, lat, lon, height, quality, sigma_h, sigma_v))
        except (ValueError, OverflowError, OSError) as exc:
            bad.add(number, str(exc))
    warning = bad.warning(path)
    if warning:
        warnings.insert(0, warning)
    if not rows:
        where = bad.entries[0][0] if bad.entries else None
        raise GeorigInputError("no readable row in this CSV trajectory", path, line=where)
    data = np.array(rows, dtype=np.float64)
    return Trajectory(data[:, 0], data[:, 1], data[:, 2], data[:, 3], data[:, 4].astype(np.int64), data[:, 5],
                      data[:, 6], path, "csv", scale, warnings)


def _optional_sigma(fields: list[str], column: int | None) -> float:
    if column is None or not fields[column].strip() or fields[column].strip().lower() == "nan":
        return math.nan
    value = finite_float(fields[column])
    if value < 0:
        raise ValueError(f"negative sigma {value}")
    return value
