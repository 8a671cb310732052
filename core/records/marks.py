"""Image marks: `image,id,u,v`, the pixel where a control point appears in a distorted image.

Two optional columns, written by `georig marks propagate` (`core.marks.records`): `sigma_px`, the mark's own
1-sigma per coordinate (px; empty or absent: the measurement's default applies), and `status`: only rows whose
status is empty or `accepted` are marks; `needs_review` and `rejected` proposals are skipped by the reader so that
they never reach a solve.

One record, `Mark`, for the file, the project, the pose solvers and point measurement. Pixel origin at the
centre of the top-left pixel (OpenCV), u to the right, v down (CONVENTIONS.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

from core.errors import GeorigInputError
from core.fileio import atomic_write_text
from core.records.csv_rows import column_index, number, read_rows


@dataclass(frozen=True)
class Mark:
    """Control point `point_id` seen at distorted pixel (u, v) of `image` (a file name, maybe with folders).

    `line` is the mark's line in the file it was read from (None when it was not read from a file); it is not
    part of the mark's identity.
    """

    image: str
    point_id: str
    u: float
    v: float
    line: int | None = field(default=None, compare=False)
    sigma_px: float = field(default=math.nan, compare=False)  # its own 1-sigma per coordinate (px), NaN: not stated

ACCEPTED_STATUSES = ("", "accepted")


def read_marks(path: str | Path) -> list[Mark]:
    """The marks of a file in file order. Raises `GeorigInputError` naming the line of a bad row."""
    path = Path(path)
    header, rows = read_rows(path)
    columns = {name: column_index(header, (name,)) for name in ("image", "id", "u", "v")}
    missing = [name for name, index in columns.items() if index is None]
    if missing:
        raise GeorigInputError(f"marks header lacks {', '.join(missing)} (expected image,id,u,v)", path, line=1)
    status_col = column_index(header, ("status",))
    sigma_col = column_index(header, ("sigma_px",))
    marks: list[Mark] = []
    proposals = 0
    for line, cells in rows:
        if status_col is not None and status_col < len(cells):
            if cells[status_col].lower() not in ACCEPTED_STATUSES:
                proposals += 1
                continue
        image = cells[columns["image"]] if columns["image"] < len(cells) else ""
        point_id = cells[columns["id"]] if columns["id"] < len(cells) else ""
        if not image or not point_id:
            raise GeorigInputError("missing image name or point id", path, line=line)
        u = number(cells, columns["u"], "u", path, line)
        v = number(cells, columns["v"], "v", path, line)
        sigma = math.nan
        if sigma_col is not None and sigma_col < len(cells) and cells[sigma_col]:
            sigma = number(cells, sigma_col, "sigma_px", path, line)
            if sigma <= 0:
                raise GeorigInputError(f"sigma_px {sigma} must be positive", path, line=line)
        marks.append(Mark(image, point_id, u, v, line, sigma))
    if not marks:
        raise GeorigInputError("no accepted marks in the file" if proposals else "no marks in the file", path)
    return marks


def group_by_image(marks: Iterable[Mark]) -> dict[str, list[Mark]]:
    """The marks grouped per image name, in their order."""
    grouped: dict[str, list[Mark]] = {}
    for mark in marks:
        grouped.setdefault(mark.image, []).append(mark)
    return grouped


def write_marks(path: str | Path, marks: Iterable[Mark]) -> Path:
    """Write marks as `image,id,u,v` (atomic), pixels with 3 decimals, grouped per image."""
    lines = ["image,id,u,v"]
    for image, image_marks in group_by_image(marks).items():
        for mark in image_marks:
            lines.append(f"{_csv_cell(image)},{_csv_cell(mark.point_id)},{mark.u:.3f},{mark.v:.3f}")
    return atomic_write_text(path, "\n".join(lines) + "\n")


def _csv_cell(text: str) -> str:
    if any(ch in text for ch in ',"\n'):
        return '"' + text.replace('"', '""') + '"'
    return text
