"""Surveyed ground control points: `id,easting,northing,height` (projected CRS) or `id,lat,lon,height` (WGS84).

Heights are WGS84 ellipsoidal; a file's heights in a geoid datum (a `vertical_datum` column, or the caller's
`height_datum`, e.g. `--gcp-datum egm96`) are converted on reading. Geographic points are projected into the
user's CRS (`--crs`) or, by default, the UTM zone of their centroid (CONVENTIONS.md).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.records.survey_points import read_survey_points


@dataclass
class GcpSet:
    """Control points in one projected CRS: `points[id]` is (E, N, h) in metres."""

    points: dict[str, np.ndarray]
    crs: str | None        # the projected CRS of `points` (None: projected input without a stated CRS)
    source: Path | None = None
    geographic_input: bool = False

    def __len__(self) -> int:
        return len(self.points)

    def __contains__(self, point_id: str) -> bool:
        return point_id in self.points

    def array(self, ids) -> np.ndarray:
        """(N, 3) coordinates of the given ids, in order."""
        return np.array([self.points[i] for i in ids], dtype=np.float64).reshape(-1, 3)


def read_gcps(path: str | Path, crs: str | None = None, height_datum: str | None = None) -> GcpSet:
    """Read a GCP CSV file (header `id,easting,northing,height` or `id,lat,lon,height`, any column order; the
    one reader is `core.records.survey_points`).

    `crs`: the projected CRS of easting/northing files, and the target CRS of lat/lon files (default: the UTM
    zone of their centroid). `height_datum`: the vertical datum of heights in rows without a `vertical_datum`
    column (None: ellipsoidal); heights come back ellipsoidal. Raises `GeorigInputError` naming the line of a
    bad value or duplicated id.
    """
    survey = read_survey_points(path, crs, height_datum, kind="control point")
    return GcpSet(points={i: p.X for i, p in survey.points.items()}, crs=survey.crs, source=survey.source,
                  geographic_input=survey.geographic_input)
