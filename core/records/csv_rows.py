"""Small helpers shared by the CSV readers of the core (GCPs, marks, frames.csv).

The files are tiny (tens to thousands of rows) and their errors must name the line, so they are read with the
standard `csv` module row by row rather than with a dataframe library that reports failures per column.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Iterator

from core.errors import GeorigInputError


def read_rows(path: str | Path) -> tuple[list[str], Iterator[tuple[int, list[str]]]]:
    """(lower-cased header, iterator of (1-based line number, cells)) of a CSV file.

    Blank lines and lines starting with `#` are skipped. A file that is not UTF-8 text or has no header is a
    `GeorigInputError`.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise GeorigInputError("file not found", path) from None
    except UnicodeDecodeError:
        raise GeorigInputError("not a UTF-8 text file (expected CSV)", path) from None
    except OSError as exc:
        raise GeorigInputError(f"cannot read: {exc.strerror or exc}", path) from None
    if "\x00" in text:
        raise GeorigInputError("binary data, not a CSV text file", path)
    numbered = [(number, line) for number, line in enumerate(text.splitlines(), start=1)
                if line.strip() and not line.lstrip().startswith("#")]
    if not numbered:
        raise GeorigInputError("empty file (expected a CSV header line)", path)
    try:
        parsed = list(csv.reader([line for _, line in numbered]))
    except csv.Error as exc:
        raise GeorigInputError(f"not a readable CSV file ({exc})", path) from None
    header = [cell.strip().lower() for cell in parsed[0]]
    rows = ((number, [cell.strip() for cell in cells]) for (number, _), cells in zip(numbered[1:], parsed[1:]))
    return header, rows


def column_index(header: list[str], names: tuple[str, ...]) -> int | None:
    """Index of the first of `names` present in `header`, else None."""
    for name in names:
        if name in header:
            return header.index(name)
    return None


def number(cells: list[str], index: int, column: str, path: Path, line: int) -> float:
    """The finite float in `cells[index]`, or a `GeorigInputError` naming the line and the column."""
    if index >= len(cells) or cells[index] == "":
        raise GeorigInputError(f"missing {column}", path, line=line)
    try:
        value = float(cells[index])
    except ValueError:
        raise GeorigInputError(f"{column} {cells[index]!r} is not a number", path, line=line) from None
    if not math.isfinite(value):
        raise GeorigInputError(f"{column} {cells[index]!r} is not a finite number", path, line=line)
    return value
