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
