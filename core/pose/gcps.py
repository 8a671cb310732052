"""Surveyed ground control points: `id,easting,northing,height` (projected CRS) or `id,lat,lon,height` (WGS84).

Heights are ellipsoidal (WGS84) unless the user's CRS says otherwise; geographic points are projected into the
user's CRS (`--crs`) or, by default, the UTM zone of their centroid (CONVENTIONS.md).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.errors import GeorigInputError
from core.records.csv_rows import column_index, number, read_rows

ID_COLUMNS = ("id", "name", "point", "gcp")
EASTING_COLUMNS = ("easting", "east", "e", "x")
NORTHING_COLUMNS = ("northing", "north", "n", "y")
LAT_COLUMNS = ("lat", "latitude")
LON_COLUMNS = ("lon", "long", "longitude", "lng")
HEIGHT_COLUMNS = ("height", "height_m", "h", "z", "alt", "altitude", "elevation")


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


def read_gcps(path: str | Path, crs: str | None = None) -> GcpSet:
    """Read a GCP CSV file (header `id,easting,northing,height` or `id,lat,lon,height`, any column order).

    `crs`: the projected CRS of easting/northing files, and the target CRS of lat/lon files (default: the UTM
    zone of their centroid). Raises `GeorigInputError` naming the line of a bad value or duplicated id.
    """
    path = Path(path)
    header, rows = read_rows(path)
    id_col = column_index(header, ID_COLUMNS)
    east_col, north_col = column_index(header, EASTING_COLUMNS), column_index(header, NORTHING_COLUMNS)
    lat_col, lon_col = column_index(header, LAT_COLUMNS), column_index(header, LON_COLUMNS)
    height_col = column_index(header, HEIGHT_COLUMNS)
    projected = east_col is not None and north_col is not None
    geographic = lat_col is not None and lon_col is not None
    if id_col is None or height_col is None or projected == geographic:
        raise GeorigInputError(
            f"GCP header {','.join(header)!r} not understood: expected id,easting,northing,height "
            "or id,lat,lon,height", path, line=1)
    first_col, second_col = (east_col, north_col) if projected else (lat_col, lon_col)
    names = ("easting", "northing") if projected else ("lat", "lon")
    ids, values, lines = [], [], {}
    for line, cells in rows:
        point_id = cells[id_col] if id_col < len(cells) else ""
        if not point_id:
            raise GeorigInputError("missing point id", path, line=line)
        if point_id in lines:
            raise GeorigInputError(f"point {point_id!r} is listed twice (first on line {lines[point_id]})",
                                   path, line=line)
        a = number(cells, first_col, names[0], path, line)
        b = number(cells, second_col, names[1], path, line)
        h = number(cells, height_col, "height", path, line)
        if geographic and (abs(a) > 90.0 or abs(b) > 180.0):
            raise GeorigInputError(f"lat {a} / lon {b} out of range (degrees expected)", path, line=line)
        lines[point_id] = line
        ids.append(point_id)
        values.append((a, b, h))
    if not ids:
        raise GeorigInputError("no control points in the file", path)
    values = np.array(values, dtype=np.float64)
    from core.geo.crs import ProjectedCRS  # pyproj: only where a CRS is given or needed

    if projected:
        if crs:   # eastings/northings in a geographic or unknown CRS: refused, not labelled with it
            try:
                ProjectedCRS(crs)
            except GeorigInputError as exc:
                raise GeorigInputError(f"{exc.message}: the CRS of the easting/northing columns", path) from None
        points = {i: v for i, v in zip(ids, values)}
        return GcpSet(points=points, crs=crs, source=path)

    projection = ProjectedCRS.for_points(values[:, 0], values[:, 1], crs)
    e, n = projection.to_projected(values[:, 0], values[:, 1])
    enh = np.column_stack([np.asarray(e, float), np.asarray(n, float), values[:, 2]])
    return GcpSet(points={i: v for i, v in zip(ids, enh)}, crs=projection.name, source=path,
                  geographic_input=True)
