"""Marks for point measurement: the marks CSV `image,id,u,v` as a flat list of `core.records.marks.Mark`.

The file is read by `core.records.marks.read_marks` (the project's one marks reader); measurement adds one rule:
a point marked twice in the same image is an error naming both lines, since it would count as two rays.
"""
from __future__ import annotations

from pathlib import Path

from core.errors import GeorigInputError
from core.records.marks import Mark, read_marks


def read_marks_csv(path: str | Path) -> list[Mark]:
    """The marks of `path` in file order; a point marked twice in one image is a `GeorigInputError`."""
    return checked_marks(read_marks(path), path)


def checked_marks(marks: list[Mark], path: str | Path | None = None) -> list[Mark]:
    """`marks`, refused (naming `path` and the line) when a point is marked twice in one image."""
    first_line: dict[tuple[str, str], int | None] = {}
    for mark in marks:
        key = (mark.image, mark.point_id)
        if key in first_line:
            raise GeorigInputError(f"point {mark.point_id!r} is marked twice in {mark.image} (first on line "
                                   f"{first_line[key]})", path, line=mark.line)
        first_line[key] = mark.line
    return marks
