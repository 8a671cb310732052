"""Proposed marks and the propagation's output file.

`MARKS.csv` from `georig marks propagate`: `image,id,u,v,score,status,sigma_px,reason`, a superset of the marks
file (`image,id,u,v`, CONVENTIONS.md), so every command that reads marks reads it. The marks reader keeps only
the rows whose `status` is `accepted` (or empty: a mark a person placed or confirmed), so a `needs_review` or
`rejected` proposal never reaches a solve; `sigma_px` (the mark's own 1-sigma, px) weights it in `measure`.
"""
from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

from core.fileio import atomic_write_text

ACCEPTED = "accepted"
NEEDS_REVIEW = "needs_review"
REJECTED = "rejected"
STATUSES = (ACCEPTED, NEEDS_REVIEW, REJECTED)
COLUMNS = ("image", "id", "u", "v", "score", "status", "sigma_px", "reason")


@dataclass
class ProposedMark:
    """A mark found (or not) by propagation. `u, v`: distorted pixel of the candidate (for a rejected point with
    coordinates: where it was predicted); `score`: the normalized cross-correlation of the match (1 for the
    seed); `sigma_px`: 1-sigma of each coordinate (NaN when rejected)."""

    image: str
    point_id: str
    u: float
    v: float
    score: float
    status: str
    sigma_px: float = math.nan
    reason: str = ""
    frame_time_s: float = math.nan   # UTC of the frame (for ordering; not written)

    @property
    def accepted(self) -> bool:
        return self.status == ACCEPTED


def _number(value: float, digits: int) -> str:
    return "" if not math.isfinite(value) else f"{value:.{digits}f}"


def marks_csv_text(marks: list[ProposedMark]) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(COLUMNS)
    for m in marks:
        writer.writerow([m.image, m.point_id, _number(m.u, 3), _number(m.v, 3), _number(m.score, 3), m.status,
                         _number(m.sigma_px, 3), m.reason])
    return out.getvalue()


def write_proposed_marks(path: str | Path, marks: list[ProposedMark]) -> Path:
    """Write the proposals (atomic: a failed run leaves the file as it was)."""
    return atomic_write_text(path, marks_csv_text(marks))
