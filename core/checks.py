"""Numbers from the user, checked once: finite and in range, or a one-line `GeorigInputError` that names the
option (or the file and line) and prints the value at a sensible precision (never 300 digits).

Used for command-line options, app fields and numbers read from files (CSV cells, JSON values).
"""
from __future__ import annotations

import math
from pathlib import Path

from core.errors import GeorigInputError


def show(value) -> str:
    """A number as a person reads it: `nan`, `inf`, `1e+300`, `12.5`, `0.000123`."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        return repr(value)
    return f"{number:.6g}"


def check_finite(value, name: str, path: str | Path | None = None, line: int | None = None) -> float:
    """`value` as a finite float, else a `GeorigInputError` naming `name` (and `path`/`line`)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise GeorigInputError(f"{name} must be a number, not {value!r}", path, line=line) from None
    if not math.isfinite(number):
        raise GeorigInputError(f"{name} must be a finite number, not {show(number)}", path, line=line)
    return number


def check_range(value, name: str, low: float | None = None, high: float | None = None, *,
                low_open: bool = False, high_open: bool = False, unit: str = "",
                path: str | Path | None = None, line: int | None = None) -> float:
    """`value` finite and within [low, high] (open ends with `low_open`/`high_open`), else an error that states
    the allowed range."""
    number = check_finite(value, name, path, line)
    too_low = low is not None and (number <= low if low_open else number < low)
    too_high = high is not None and (number >= high if high_open else number > high)
    if too_low or too_high:
        raise GeorigInputError(f"{name} must be {_describe(low, high, low_open, high_open, unit)}, not "
                               f"{show(number)}{unit}", path, line=line)
    return number


def check_positive(value, name: str, **where) -> float:
    return check_range(value, name, 0.0, low_open=True, **where)


def check_not_negative(value, name: str, **where) -> float:
    return check_range(value, name, 0.0, **where)


def _describe(low, high, low_open, high_open, unit) -> str:
    if low is not None and high is not None:
        return (f"{'more than' if low_open else 'at least'} {show(low)}{unit} and "
                f"{'less than' if high_open else 'at most'} {show(high)}{unit}")
    if low is not None:
        if low == 0:
            return "positive" if low_open else "zero or positive"
        return f"{'more than' if low_open else 'at least'} {show(low)}{unit}"
    return f"{'less than' if high_open else 'at most'} {show(high)}{unit}"


# Plausible values of the numbers Georig reads from files, by column name: outside them a value is a typo or a
# unit mix-up (northing 1e300), not a place, and is refused with the file and line before it reaches a solver.
PLAUSIBLE = {
    "easting": (-1e8, 1e8), "northing": (-1e8, 1e8), "e": (-1e8, 1e8), "n": (-1e8, 1e8), "x": (-1e8, 1e8),
    "y": (-1e8, 1e8), "height": (-1.2e4, 1e5), "height_m": (-1.2e4, 1e5), "h": (-1.2e4, 1e5), "z": (-1.2e4, 1e5),
    "lat": (-90.0, 90.0), "lon": (-180.0, 360.0),
    "omega_deg": (-360.0, 360.0), "phi_deg": (-360.0, 360.0), "kappa_deg": (-360.0, 360.0),
    "u": (-1e6, 1e6), "v": (-1e6, 1e6),
    "sigma_h": (0.0, 1e6), "sigma_v": (0.0, 1e6), "sigma_h_m": (0.0, 1e6), "sigma_v_m": (0.0, 1e6),
    "sigma_attitude_deg": (0.0, 180.0), "sigma_time_s": (0.0, 1e6),
    "utc_s": (0.0, 4.2e9), "time_offset_s": (-1e6, 1e6),
    **{f"cov_{axes}": (-1e8, 1e8) for axes in ("ee", "en", "eu", "nn", "nu", "uu")},  # m^2
}


def parse_number(text, column: str, path: str | Path | None, line: int | None, default: float | None = None,
                 allow_nan: bool = False) -> float:
    """The number in a file's cell `text` (column `column`), finite and plausible for that column.

    Empty: `default` when given, else an error. `allow_nan`: an explicit `nan` means "unknown" (e.g. the
    covariance of a point that could not be measured). Errors name the file, the line and the column.
    """
    text = "" if text is None else str(text).strip()
    if text == "":
        if default is not None:
            return default
        raise GeorigInputError(f"{column} is empty", path, line=line)
    try:
        value = float(text)
    except ValueError:
        raise GeorigInputError(f"{column} {text[:40]!r} is not a number", path, line=line) from None
    if math.isnan(value) and allow_nan:
        return value
    if not math.isfinite(value):
        raise GeorigInputError(f"{column} {text[:40]!r} is not a finite number", path, line=line)
    low, high = PLAUSIBLE.get(column.lower(), (None, None))
    if (low is not None and value < low) or (high is not None and value > high):
        raise GeorigInputError(f"{column} {show(value)} is out of range ({show(low)} to {show(high)})", path,
                               line=line)
    return value
