"""Small helpers shared by the CSV readers of the core (GCPs, marks, frames.csv).

The files are tiny (tens to thousands of rows) and their errors must name the line, so they are read with the
standard `csv` module row by row rather than with a dataframe library that reports failures per column.
"""
from __future__ import annotations

import csv
from pathlib import Path
from typing import Iterator

from core.checks import parse_number
from core.errors import GeorigInputError
from core.fileio import read_text


def read_rows(path: str | Path) -> tuple[list[str], Iterator[tuple[int, list[str]]]]:
    """(lower-cased header, iterator of (1-based line number, cells)) of a CSV file.

    Blank lines and lines starting with `#` are skipped. A file that is not UTF-8 text or has no header is a
    `GeorigInputError`.
    """
    path = Path(path)
    text = read_text(path, "CSV")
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
    return parse_number(cells[index], column, path, line)
