"""GPS time (GPST) and UTC, through a table of leap seconds (never one hard-coded offset).

GPST runs without leap seconds from 1980-01-06 00:00:00 UTC; GPST - UTC grows by one second at every leap
second: 13 s from 1999-01-01 (so 13 s in 2005), 18 s since 2017-01-01.

Times here are float seconds on a POSIX-like count: a UTC instant is its POSIX time; a GPST *reading*
(what a receiver prints as `2005/04/02 00:00:00.000 GPST`) is the same calendar date and time counted as if it
were UTC. So `utc = gpst_reading - (GPST - UTC)`.
"""
from __future__ import annotations

import calendar
import datetime as dt
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

# (first UTC day of the new offset, GPST - UTC in seconds from that day on). Source: IERS Bulletin C history.
_LEAP_SECONDS = (
    ((1981, 7, 1), 1), ((1982, 7, 1), 2), ((1983, 7, 1), 3), ((1985, 7, 1), 4), ((1988, 1, 1), 5),
    ((1990, 1, 1), 6), ((1991, 1, 1), 7), ((1992, 7, 1), 8), ((1993, 7, 1), 9), ((1994, 7, 1), 10),
    ((1996, 1, 1), 11), ((1997, 7, 1), 12), ((1999, 1, 1), 13), ((2006, 1, 1), 14), ((2009, 1, 1), 15),
    ((2012, 7, 1), 16), ((2015, 7, 1), 17), ((2017, 1, 1), 18),
)
# The built-in table is known to be complete up to this UTC date: the expiry of the IETF/IANA `leap-seconds.list`
# that carries IERS Bulletin C 70 (July 2025, no leap second at the end of 2025). A newer `leap-seconds.list` on
# the machine (tzdata) takes over when it is valid for longer (`leap_table`).
BUILTIN_VALID_UNTIL_UTC = calendar.timegm((2026, 6, 28, 0, 0, 0))

GPS_EPOCH_UTC = calendar.timegm((1980, 1, 6, 0, 0, 0))  # POSIX seconds of GPS week 0, second 0
SECONDS_PER_WEEK = 604800.0

# Where systems keep the IERS/IANA list (Debian/Ubuntu/Fedora tzdata, some NTP setups).
LEAP_SECOND_FILES = ("/usr/share/zoneinfo/leap-seconds.list", "/etc/leap-seconds.list",
                     "/usr/share/zoneinfo-leaps/leap-seconds.list", "/var/lib/ntp/leap-seconds.list")
_NTP_MINUS_POSIX_S = 2208988800  # 1900-01-01 to 1970-01-01
_TAI_MINUS_GPST_S = 19


@dataclass(frozen=True)
class LeapTable:
    """GPST - UTC by UTC day (`utc_starts`, POSIX seconds; `offsets`, s), complete up to `valid_until_utc`."""

    utc_starts: np.ndarray
    offsets: np.ndarray
    valid_until_utc: float
    source: str

    @property
    def gpst_starts(self) -> np.ndarray:
        """The same instants as GPST readings: the new offset starts at utc_start + offset."""
        return self.utc_starts + self.offsets


def _builtin_table() -> LeapTable:
    starts = np.array([calendar.timegm((y, m, d, 0, 0, 0)) for (y, m, d), _ in _LEAP_SECONDS], dtype=np.float64)
    offsets = np.array([offset for _, offset in _LEAP_SECONDS], dtype=np.float64)
    return LeapTable(starts, offsets, float(BUILTIN_VALID_UNTIL_UTC), "built-in table (IERS Bulletin C 70)")


def read_leap_seconds_list(path: str | Path) -> LeapTable | None:
    """The IETF/IANA `leap-seconds.list` (NTP seconds, TAI - UTC; `#@` the expiry), or None when unreadable.

    Its format is three kinds of line, so it is read here rather than through a library: data lines
    `NTP_SECONDS TAI_MINUS_UTC # date`, `#@ NTP_SECONDS` (the expiry) and comments.
    """
    try:
        text = Path(path).read_text(encoding="ascii", errors="replace")
    except OSError:
        return None
    starts, offsets, expiry = [], [], None
    for line in text.splitlines():
        if line.startswith("#@"):
            fields = line[2:].split()
            expiry = float(fields[0]) - _NTP_MINUS_POSIX_S if fields and fields[0].isdigit() else None
            continue
        fields = line.split("#", 1)[0].split()
        if len(fields) >= 2 and fields[0].isdigit() and fields[1].lstrip("-").isdigit():
            gps_minus_utc = int(fields[1]) - _TAI_MINUS_GPST_S
            if gps_minus_utc > 0:  # TAI - UTC was 10..18 s before GPS time began
                starts.append(float(fields[0]) - _NTP_MINUS_POSIX_S)
                offsets.append(float(gps_minus_utc))
    if expiry is None or not starts:
        return None
    return LeapTable(np.array(starts), np.array(offsets), expiry, str(path))


@lru_cache(maxsize=1)
def leap_table() -> LeapTable:
    """The table valid for longest: the built-in one, or a newer `leap-seconds.list` installed on the machine."""
    best = _builtin_table()
    for path in LEAP_SECOND_FILES:
        table = read_leap_seconds_list(path)
        if table is not None and table.valid_until_utc > best.valid_until_utc:
            best = table
    return best


def leap_table_warning(t_utc) -> str | None:
    """The warning for times after the table's validity (one text for every file, so a command says it once)."""
    table = leap_table()
    if not np.any(np.asarray(t_utc, dtype=np.float64) > table.valid_until_utc):
        return None
    last = float(table.offsets[-1])
    until = dt.datetime.fromtimestamp(table.valid_until_utc, dt.timezone.utc).date().isoformat()
    return (f"GPST epochs after {until}, the date up to which the leap-second table ({table.source}) is known "
            f"complete: GPST - UTC taken as {last:g} s (install a newer tzdata or check IERS Bulletin C)")


def _lookup(starts: np.ndarray, offsets: np.ndarray, t) -> np.ndarray:
    index = np.searchsorted(starts, np.asarray(t, dtype=np.float64), side="right") - 1
    return np.where(index >= 0, offsets[np.clip(index, 0, None)], 0.0)


def gps_minus_utc_s(t_utc):
    """GPST - UTC (s) at UTC instants `t_utc` (POSIX seconds); 0 before 1981-07-01."""
    table = leap_table()
    return _lookup(table.utc_starts, table.offsets, t_utc)


def utc_from_gpst(t_gpst):
    """UTC POSIX seconds from GPST readings (calendar time in GPST counted as if UTC), arrays or scalars."""
    t_gpst = np.asarray(t_gpst, dtype=np.float64)
    table = leap_table()
    return t_gpst - _lookup(table.gpst_starts, table.offsets, t_gpst)


def gpst_from_utc(t_utc):
    """GPST readings (POSIX-like seconds) from UTC POSIX seconds."""
    t_utc = np.asarray(t_utc, dtype=np.float64)
    return t_utc + gps_minus_utc_s(t_utc)


def gpst_from_week_seconds(week, seconds_of_week):
    """GPST reading (POSIX-like seconds) from a full GPS week number and seconds of week."""
    return GPS_EPOCH_UTC + np.asarray(week, dtype=np.float64) * SECONDS_PER_WEEK + np.asarray(
        seconds_of_week, dtype=np.float64)


def week_seconds_from_gpst(t_gpst) -> tuple[np.ndarray, np.ndarray]:
    """(full GPS week, seconds of week) of GPST readings."""
    elapsed = np.asarray(t_gpst, dtype=np.float64) - GPS_EPOCH_UTC
    week = np.floor(elapsed / SECONDS_PER_WEEK)
    return week.astype(np.int64), elapsed - week * SECONDS_PER_WEEK
