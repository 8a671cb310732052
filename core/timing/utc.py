"""UTC instants as text: ISO 8601 with milliseconds and Z (CONVENTIONS.md), both ways.

Inside the core a time is UTC POSIX seconds (float64); files (frames.csv, trajectory CSVs, telemetry CSVs,
export.json) carry it as `2024-06-12T15:30:00.137Z`.
"""
from __future__ import annotations

import datetime as dt
from pathlib import Path

from core.errors import GeorigInputError


def iso_utc_ms(t_utc: float) -> str:
    """UTC POSIX seconds as ISO 8601 with milliseconds and Z: `2024-06-12T15:30:00.137Z` (rounded to the ms)."""
    seconds, ms = divmod(int(round(float(t_utc) * 1000.0)), 1000)
    return f"{dt.datetime.fromtimestamp(seconds, tz=dt.timezone.utc):%Y-%m-%dT%H:%M:%S}.{ms:03d}Z"


def parse_iso_utc(text: str, path: str | Path | None = None, line: int | None = None, *,
                  naive_is_utc: bool = False, what: str = "utc") -> float:
    """ISO 8601 with a time zone (`...Z` or `+hh:mm`) to UTC POSIX seconds. Errors name `path` and `line`.

    A time without a zone is refused: it could be local time (CONVENTIONS.md: never a naive time), unless
    `naive_is_utc`, which only a format that defines its times as UTC (GPX) or a user's explicit choice may set.
    `what` names the value in messages.
    """
    value = (text or "").strip()
    try:
        moment = dt.datetime.fromisoformat(value[:-1] + "+00:00" if value[-1:] in ("Z", "z") else value)
    except ValueError:
        raise GeorigInputError(f"{what} {text!r} is not an ISO 8601 time", path, line=line) from None
    if moment.tzinfo is None:
        if not naive_is_utc:
            raise GeorigInputError(f"{what} {text!r} has no time zone (expected ...Z)", path, line=line)
        moment = moment.replace(tzinfo=dt.timezone.utc)
    return moment.timestamp()
