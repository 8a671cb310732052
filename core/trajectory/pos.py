"""RTKLIB / Emlid Studio `.pos` solutions: lat/lon/height, ECEF x/y/z, or e/n/u baseline from a reference.

Layout (RTKLIB `outsolheads`/`outsols`): `%` comment lines, then a column line such as
`%  GPST  latitude(deg) longitude(deg)  height(m)  Q  ns  sdn(m) sde(m) sdu(m) sdne(m) sdeu(m) sdun(m) age(s) ratio`
whose first word is the time scale (GPST, UTC; JST, BJT or BDST from some builds), then one epoch per line.
The legend line `(lat/lon/height=WGS84/ellipsoidal,...)` gives the datum and the height type. The time column is either
`yyyy/mm/dd hh:mm:ss.sss` or `week seconds-of-week` (two words either way); fields are separated by spaces or
by commas. The signed cross terms are RTKLIB's `sign(c) * sqrt(|c|)` of the covariances.

Accuracy definitions (1-sigma, m): sigma_h = sqrt(sdn^2 + sde^2) (horizontal RMS, the root of the trace of the
horizontal covariance), sigma_v = sdu. For ECEF solutions the covariance is rotated into the local ENU frame
first. All-zero sigmas (RTKLIB's "no covariance") read as NaN. `extra` per epoch: `sdn, sde, sdu, sdne, sdeu,
sdun` (m, local north/east/up, cross terms signed as RTKLIB writes them), `ns`, `age` (s), `ratio`.

Hand-written parser: no maintained Python library reads every `.pos` variant with its header semantics.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from core.errors import GeorigInputError
from core.progress import Progress
from core.timing.gpstime import gpst_from_week_seconds, leap_table_warning, utc_from_gpst
from core.trajectory.ecef import R_ecef_enu, ecef_from_geodetic, geodetic_from_ecef
from core.trajectory.model import Quality, Trajectory
from core.trajectory.parsing import BadLines, check_lat_lon, finite_float, posix_from_calendar, strict_int

TIME_SCALES = ("GPST", "UTC", "JST", "BJT", "BDST", "BDT")
# Local clock scales some RTKLIB builds write: offsets from UTC (s). BeiDou time runs 14 s behind GPST.
_LOCAL_MINUS_UTC_S = {"JST": 9 * 3600.0, "BJT": 8 * 3600.0}
_GPST_MINUS_BDT_S = 14.0
_LEGEND = re.compile(r"lat/lon/height=([A-Za-z0-9]+)/([A-Za-z]+)")


# Column names (lower case, units dropped) -> canonical names, per position type.
_POSITION_COLUMNS = {
    "llh": ("latitude", "longitude", "height"),
    "xyz": ("x-ecef", "y-ecef", "z-ecef"),
    "enu": ("e-baseline", "n-baseline", "u-baseline"),
}
# RTKLIB's default column order after the time, used when a file has no column line.
_DEFAULT_LLH = ["latitude", "longitude", "height", "q", "ns", "sdn", "sde", "sdu", "sdne", "sdeu", "sdun", "age",
                "ratio"]
_DEFAULT_XYZ = ["x-ecef", "y-ecef", "z-ecef", "q", "ns", "sdx", "sdy", "sdz", "sdxy", "sdyz", "sdzx", "age", "ratio"]
_NUMBER = re.compile(r"[-+]?\d+(?:\.\d*)?")
_DATA_START = re.compile(r"^\s*(\d{4}/\d{1,2}/\d{1,2}[\s,]+\d{1,2}:\d{1,2}:\d|\d{1,4}[\s,]+\d+(\.\d*)?[\s,]+[-+]?\d)")


def looks_like_pos(lines: list[str]) -> bool:
    """True if the first non-empty lines look like a `.pos` (a `%` header or RTKLIB-style epoch lines)."""
    content = [line for line in lines if line.strip()][:40]
    if not content:
        return False
    if any(line.startswith("%") and re.search(r"(latitude|x-ecef|e-baseline)\(", line) for line in content):
        return True
    if content[0].startswith("%") and any("rtklib" in line.lower() or "rnx2rtkp" in line.lower() for line in content):
        return True
    data = [line for line in content if not line.startswith("%")]
    return bool(data) and sum(bool(_DATA_START.match(line)) for line in data) >= max(1, len(data) // 2)


def _column_name(word: str) -> str:
    return re.sub(r"\(.*\)$", "", word.strip().lower())


def _parse_header(header: list[str]):
    """(time scale or None, column names after the time or None, the `ref pos` line: an ECEF position, the
    reason it cannot be read (only an error for a baseline solution, which needs it), or None, and the legend's
    (datum, height type) such as ("WGS84", "ellipsoidal") or None)."""
    scale, columns, ref, legend = None, None, None, None
    for line in header:
        legend = legend or _LEGEND.search(line)
        body = line[1:].replace(",", " ")
        words = body.split()
        if not words:
            continue
        lowered = [_column_name(word) for word in words]
        if any(name in lowered for names in _POSITION_COLUMNS.values() for name in names) or \
                any(w.startswith("latitude(d'") for w in (word.lower() for word in words)):
            if words[0].upper() in TIME_SCALES:
                scale = words[0].upper()
                words, lowered = words[1:], lowered[1:]
            columns = []
            for word, name in zip(words, lowered):
                if word.lower().startswith(("latitude(d'", "longitude(d'")):
                    columns += [f"{name}_d", f"{name}_m", f"{name}_s"]
                else:
                    columns.append(name)
        elif body.strip().lower().startswith("ref pos"):
            ref = _reference_position(body)
    return scale, columns, ref, (legend.group(1), legend.group(2)) if legend else None


def _reference_position(body: str) -> np.ndarray | str:
    """The `% ref pos : lat lon h` (or ECEF x y z) line as ECEF (m), or why it cannot be read. RTKLIB may glue a
    negative longitude to the latitude (`40.086179918-105.206044414`), so numbers are found, not split."""
    numbers = [float(value) for value in _NUMBER.findall(body.split(":", 1)[-1])]
    if len(numbers) < 3:
        return f"cannot read the reference position {body.strip()!r}"
    a, b, c = numbers[:3]
    if max(abs(a), abs(b), abs(c)) > 1e5 and 5e6 < math.sqrt(a * a + b * b + c * c) < 8e6:
        return np.array([a, b, c])
    if -90 <= a <= 90 and -180 <= b <= 180 and abs(c) < 1e5:
        return np.array([float(v) for v in ecef_from_geodetic(a, b, c)])
    return f"reference position {body.strip()!r} is neither lat/lon/height nor ECEF near the Earth"


def _infer_columns(path: Path, data_words: list[str]) -> list[str]:
    """Columns of a file without a column line, from its first epoch: lat/lon/height or ECEF, else an error."""
    try:
        a, b, c = (finite_float(word) for word in data_words[2:5])
    except ValueError:
        raise GeorigInputError("no column header and the first epoch is not numbers: not a readable .pos",
                               path) from None
    if math.sqrt(a * a + b * b + c * c) > 5e6:
        return _DEFAULT_XYZ
    if abs(a) <= 90 and abs(b) <= 180:
        return _DEFAULT_LLH
    raise GeorigInputError("no column header and the first epoch is neither lat/lon/height nor ECEF", path)


def _epoch_time(words: list[str]) -> float:
    """The time column (two words) as a reading on the file's own scale, POSIX-like seconds."""
    first, second = words[0], words[1]
    if "/" in first:
        year, month, day = (strict_int(part) for part in first.split("/"))
        hh, mm, ss = second.split(":")
        return posix_from_calendar(year, month, day, strict_int(hh), strict_int(mm), finite_float(ss))
    week, seconds = strict_int(first), finite_float(second)
    if not (0 <= week < 10000 and 0.0 <= seconds <= 604800.0):
        raise ValueError(f"GPS week/seconds {first} {second} out of range")
    return float(gpst_from_week_seconds(week, seconds))


def _legend_warnings(path: Path, legend: tuple[str, str] | None) -> list[str]:
    """The legend line `(lat/lon/height=DATUM/HEIGHT,...)`: a Tokyo-datum solution is refused (hundreds of
    metres from WGS84), CGCS2000 is taken as WGS84 (a few cm), geodetic heights are kept with a warning."""
    if legend is None:
        return []
    datum, height = legend
    warnings = []
    if datum.lower() == "tokyo":
        raise GeorigInputError("positions are in the Tokyo datum, hundreds of metres from WGS84: re-run the "
                               "solution with datum WGS84", path)
    if datum.upper() not in ("WGS84", "CGCS2000"):
        raise GeorigInputError(f"positions are in the {datum} datum; Georig reads WGS84 solutions", path)
    if datum.upper() == "CGCS2000":
        warnings.append(f"{path}: CGCS2000 positions taken as WGS84 (they agree to a few centimetres)")
    if height.lower() == "geodetic":
        warnings.append(f"{path}: heights are geodetic (above the geoid, as RTKLIB's height=geodetic option writes "
                        "them), not ellipsoidal: taken as given; re-run with height=ellipsoidal")
    return warnings


def _signed_square(value: np.ndarray) -> np.ndarray:
    """RTKLIB writes covariances c as sign(c) * sqrt(|c|); this undoes it."""
    return np.sign(value) * value * value


def read_pos(path: Path, text: str, gnss_time: str | None = None, progress: Progress | None = None) -> Trajectory:
    lines = text.splitlines()
    header = [line for line in lines[:400] if line.startswith("%")]
    scale, columns, ref_ecef, legend = _parse_header(header)
    # With a column line every epoch has exactly its fields (two time words + one per column): a line with
    # fewer was cut, one with more is two lines run together (a write interrupted, then resumed).
    exact_fields = len(columns) + 2 if columns is not None else None
    warnings = _legend_warnings(path, legend)
    if gnss_time is not None:
        wanted = gnss_time.upper()
        if scale is not None and scale != wanted:
            warnings.append(f"{path}: the header says {scale} but --gnss-time {gnss_time} was given: using {wanted}")
        scale = wanted
    if scale is None:
        raise GeorigInputError("the .pos header does not say whether its times are GPST or UTC; "
                               "give --gnss-time gpst|utc", path)

    bad = BadLines()
    rows: list[list[float]] = []
    row_lines: list[int] = []
    index: dict[str, int] | None = None
    last_needed = 0
    if progress is not None:
        progress.start(len(lines), f"reading {path.name}")
    for number, line in enumerate(lines, start=1):
        if progress is not None and number % 2000 == 0:
            progress.advance(2000)
        if not line.strip() or line.startswith("%"):
            continue
        words = line.replace(",", " ").split()
        if index is None:
            if columns is None:
                columns = _infer_columns(path, words)
            index = {name: i + 2 for i, name in enumerate(columns)}
            kind = next((k for k, names in _POSITION_COLUMNS.items()
                         if all(name in index for name in names)), None)
            if kind is None and "latitude_d" in index:
                kind = "dms"
            if kind is None:
                raise GeorigInputError("the .pos column line names no position columns "
                                       "(latitude/longitude/height, x/y/z-ecef or e/n/u-baseline)", path)
            if kind == "enu" and ref_ecef is None:
                raise GeorigInputError("e/n/u-baseline solution without a '% ref pos' header line: "
                                       "the positions cannot be placed on the Earth", path)
            if kind == "enu" and isinstance(ref_ecef, str):
                raise GeorigInputError(ref_ecef, path)
            last_needed = max(index[name] for name in _required(kind))
        try:
            if exact_fields is not None and len(words) != exact_fields:
                raise ValueError(f"{len(words)} fields, expected {exact_fields}")
            if len(words) <= last_needed:
                raise ValueError(f"{len(words)} fields, expected at least {last_needed + 1}")
            t = _epoch_time(words)
            values = _epoch_values(kind, index, words)
        except (ValueError, IndexError) as exc:
            bad.add(number, str(exc))
            continue
        rows.append([t, *values])
        row_lines.append(number)
    if progress is not None:
        progress.advance(len(lines) % 2000)
    if not rows:
        if bad.entries:
            line, reason = bad.entries[0]
            raise GeorigInputError(f"no readable epoch in this .pos ({len(bad)} broken lines; first: {reason})",
                                   path, line=line)
        raise GeorigInputError("the .pos file holds no epochs", path)

    data = np.array(rows, dtype=np.float64)
    t_scale = data[:, 0]
    if scale == "GPST":
        t_utc = utc_from_gpst(t_scale)
        leap_warning = leap_table_warning(t_utc)
        if leap_warning:
            warnings.append(leap_warning)
    elif scale in _LOCAL_MINUS_UTC_S:
        t_utc = t_scale - _LOCAL_MINUS_UTC_S[scale]
    elif scale in ("BDST", "BDT"):
        t_utc = utc_from_gpst(t_scale + _GPST_MINUS_BDT_S)
    else:
        t_utc = t_scale
    lat, lon, height, q, extra, sigma_h, sigma_v = _positions(kind, data, ref_ecef)
    keep = np.isin(q, [int(v) for v in Quality])
    if not np.all(keep):
        warnings.append(f"{path}: dropped {int(np.sum(~keep))} epochs with no solution or an unknown Q "
                        f"(first at line {row_lines[int(np.argmin(keep))]})")
    bad_warning = bad.warning(path)
    if bad_warning:
        warnings.insert(0, bad_warning)
    trajectory = Trajectory(t_utc, lat, lon, height, q, sigma_h, sigma_v, path, f"rtklib-pos-{kind}", scale,
                            warnings, extra)
    return trajectory.select(keep)


def _required(kind: str) -> tuple[str, ...]:
    if kind == "dms":
        return ("latitude_d", "latitude_m", "latitude_s", "longitude_d", "longitude_m", "longitude_s", "height")
    return _POSITION_COLUMNS[kind]


_SIGMA_NAMES = {
    "llh": ("sdn", "sde", "sdu", "sdne", "sdeu", "sdun"),
    "dms": ("sdn", "sde", "sdu", "sdne", "sdeu", "sdun"),
    "enu": ("sdn", "sde", "sdu", "sden", "sdue", "sdnu"),  # stored in the llh order: n, e, u, ne, eu, un
    "xyz": ("sdx", "sdy", "sdz", "sdxy", "sdyz", "sdzx"),
}
_OPTIONAL = ("q", "ns", "age", "ratio")


def _dms(words: list[str], index: dict[str, int], name: str) -> float:
    degrees = finite_float(words[index[f"{name}_d"]])
    minutes = finite_float(words[index[f"{name}_m"]])
    seconds = finite_float(words[index[f"{name}_s"]])
    if not (0 <= minutes < 60 and 0 <= seconds < 60):
        raise ValueError(f"bad {name} {degrees} {minutes} {seconds}")
    sign = -1.0 if words[index[f"{name}_d"]].strip().startswith("-") else 1.0
    return sign * (abs(degrees) + minutes / 60.0 + seconds / 3600.0)


def _epoch_values(kind: str, index: dict[str, int], words: list[str]) -> list[float]:
    """[p1, p2, p3, q, ns, age, ratio, 6 sigmas] of one epoch; optional columns NaN when absent."""
    if kind == "dms":
        position = [_dms(words, index, "latitude"), _dms(words, index, "longitude"), finite_float(words[index["height"]])]
    else:
        position = [finite_float(words[index[name]]) for name in _POSITION_COLUMNS[kind]]
    if kind in ("llh", "dms"):
        check_lat_lon(position[0], position[1])
        if abs(position[2]) > 1e5:
            raise ValueError(f"height {position[2]} m out of range")
    elif kind == "xyz" and not (5e6 < math.sqrt(sum(v * v for v in position)) < 8e6):
        raise ValueError("ECEF position is not near the Earth's surface")
    elif kind == "enu" and max(abs(v) for v in position) > 1e7:
        raise ValueError("baseline longer than 10000 km")
    optional = []
    for name in _OPTIONAL:
        if name in index and index[name] < len(words):
            value = finite_float(words[index[name]])
            if name == "q" and not (value == int(value) and 0 <= value <= 99):
                raise ValueError(f"Q {value} is not a solution quality")
            optional.append(value)
        else:
            optional.append(1.0 if name == "q" else math.nan)
    sigmas = [finite_float(words[index[name]]) if name in index and index[name] < len(words) else math.nan
              for name in _SIGMA_NAMES[kind]]
    if any(abs(value) > 1e5 for value in sigmas):
        raise ValueError("sigma larger than 100 km")
    return position + optional + sigmas


def _positions(kind: str, data: np.ndarray, ref_ecef: np.ndarray | None):
    p1, p2, p3 = data[:, 1], data[:, 2], data[:, 3]
    q = data[:, 4].astype(np.int64)
    ns, age, ratio = data[:, 5], data[:, 6], data[:, 7]
    sig = data[:, 8:14]
    if kind == "xyz":
        lat, lon, height = geodetic_from_ecef(p1, p2, p3)
        cov_xyz = np.zeros((len(data), 3, 3))
        for i in range(3):
            cov_xyz[:, i, i] = sig[:, i] ** 2
        for (i, j), column in zip(((0, 1), (1, 2), (2, 0)), (3, 4, 5)):
            cov_xyz[:, i, j] = cov_xyz[:, j, i] = _signed_square(sig[:, column])
        R = R_ecef_enu(lat, lon)
        cov_enu = np.einsum("nji,njk,nkl->nil", R, cov_xyz, R)
        var_e, var_n, var_u = cov_enu[:, 0, 0], cov_enu[:, 1, 1], cov_enu[:, 2, 2]

        def signed_root(value):
            return np.sign(value) * np.sqrt(np.abs(value))
        sig = np.column_stack([np.sqrt(var_n), np.sqrt(var_e), np.sqrt(var_u), signed_root(cov_enu[:, 1, 0]),
                               signed_root(cov_enu[:, 0, 2]), signed_root(cov_enu[:, 2, 1])])
    elif kind == "enu":
        ref_lat, ref_lon, _ = geodetic_from_ecef(*ref_ecef)
        R = R_ecef_enu(float(ref_lat), float(ref_lon))
        ecef = ref_ecef[None, :] + np.column_stack([p1, p2, p3]) @ R.T
        lat, lon, height = geodetic_from_ecef(ecef[:, 0], ecef[:, 1], ecef[:, 2])
    else:
        lat, lon, height = p1, p2, p3
    sigma_h = np.hypot(sig[:, 0], sig[:, 1])
    sigma_v = np.abs(sig[:, 2])
    unknown = np.all(sig[:, :3] == 0.0, axis=1)
    sigma_h = np.where(unknown, np.nan, sigma_h)
    sigma_v = np.where(unknown, np.nan, sigma_v)
    extra = {name: sig[:, i] for i, name in enumerate(("sdn", "sde", "sdu", "sdne", "sdeu", "sdun"))}
    extra.update(ns=ns, age=age, ratio=ratio)
    return lat, lon, height, q, extra, sigma_h, sigma_v
