"""Surveyed points (ground control and check points): the one reader of their CSV files.

A file is `id,easting,northing,height` in a projected CRS or `id,lat,lon,height` in WGS84, any column order and
the usual aliases (`name`/`point`, `e`/`x`, `latitude`, `h`/`z`/`elevation`, ...). Optional columns:
- `vertical_datum` (per point: `ellipsoid`, `egm96` or `egm2008`): the datum of that row's height;
- `sigma_h` (horizontal RMS, m: E and N each sigma_h / sqrt 2, as GNSS receivers state it) and `sigma_v` (m):
  the survey's own 1-sigma.

Heights leave this reader WGS84 ellipsoidal, like everything inside the core: a height in a geoid datum (from
its row's `vertical_datum`, else the caller's `height_datum`, else ellipsoidal) is converted with h = H + N
(core.geo.geoid) at the point's position, never used as it is. Geographic points are projected into the
caller's CRS (default: the UTM zone of their centroid); a projected file with heights to convert needs its CRS.

Read with the standard csv module through `core.records.csv_rows` (a small table whose errors name the line).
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
DATUM_COLUMNS = ("vertical_datum", "height_datum")
SIGMA_H_COLUMNS = ("sigma_h", "sigma_h_m")
SIGMA_V_COLUMNS = ("sigma_v", "sigma_v_m")


@dataclass
class SurveyPoint:
    point_id: str
    X: np.ndarray          # (3,) E, N (m, in the set's CRS) and the WGS84 ellipsoidal height h (m)
    sigma_h_m: float       # the survey's horizontal RMS (0 when not given)
    sigma_v_m: float       # the survey's vertical 1-sigma (0 when not given)
    line: int              # line of the file

    @property
    def cov(self) -> np.ndarray:
        """(3, 3) m^2: the survey's own covariance of (E, N, h)."""
        return np.diag([self.sigma_h_m ** 2 / 2, self.sigma_h_m ** 2 / 2, self.sigma_v_m ** 2])


@dataclass
class SurveyPoints:
    points: dict[str, SurveyPoint]
    crs: str | None                 # projected CRS of the coordinates (None: projected file, CRS not stated)
    source: Path
    geographic_input: bool
    datums: frozenset[str]          # the vertical datums the file's heights were given in


def read_survey_points(path: str | Path, crs: str | None = None, height_datum: str | None = None,
                       kind: str = "point") -> SurveyPoints:
    """Read a surveyed-points CSV (see the module docstring). `crs`: the projected CRS of easting/northing files
    and the target of lat/lon files; `height_datum`: the datum of heights in rows without a `vertical_datum`
    (None: ellipsoidal); `kind` names the points in messages ("control point", "check point")."""
    from core.geo.geoid import ELLIPSOID, vertical_datum

    path = Path(path)
    header, rows = read_rows(path)
    id_col = column_index(header, ID_COLUMNS)
    east_col, north_col = column_index(header, EASTING_COLUMNS), column_index(header, NORTHING_COLUMNS)
    lat_col, lon_col = column_index(header, LAT_COLUMNS), column_index(header, LON_COLUMNS)
    height_col = column_index(header, HEIGHT_COLUMNS)
    datum_col = column_index(header, DATUM_COLUMNS)
    sigma_h_col, sigma_v_col = column_index(header, SIGMA_H_COLUMNS), column_index(header, SIGMA_V_COLUMNS)
    projected = east_col is not None and north_col is not None
    geographic = lat_col is not None and lon_col is not None
    if id_col is None or height_col is None or projected == geographic:
        raise GeorigInputError(
            f"header {','.join(header)!r} not understood: expected id,easting,northing,height "
            "or id,lat,lon,height", path, line=1)
    try:
        file_datum = ELLIPSOID if height_datum is None else vertical_datum(height_datum)
    except GeorigInputError as exc:
        raise GeorigInputError(exc.message, path) from None
    first_col, second_col = (east_col, north_col) if projected else (lat_col, lon_col)
    names = ("easting", "northing") if projected else ("lat", "lon")
    ids, values, sigmas, lines, datums = [], [], [], {}, []
    for line, cells in rows:
        point_id = cells[id_col] if id_col < len(cells) else ""
        if not point_id:
            raise GeorigInputError("missing point id", path, line=line)
        if point_id in lines:
            raise GeorigInputError(f"{kind} {point_id!r} is listed twice (first on line {lines[point_id]})",
                                   path, line=line)
        a = number(cells, first_col, names[0], path, line)
        b = number(cells, second_col, names[1], path, line)
        h = number(cells, height_col, "height", path, line)
        if geographic and (abs(a) > 90.0 or abs(b) > 180.0):
            raise GeorigInputError(f"lat {a} / lon {b} out of range (degrees expected)", path, line=line)
        stated = cells[datum_col] if datum_col is not None and datum_col < len(cells) else ""
        try:
            datums.append(vertical_datum(stated) if stated else file_datum)
        except GeorigInputError as exc:
            raise GeorigInputError(exc.message, path, line=line) from None
        sigmas.append(tuple(_optional(cells, col, name, path, line)
                            for col, name in ((sigma_h_col, "sigma_h"), (sigma_v_col, "sigma_v"))))
        lines[point_id] = line
        ids.append(point_id)
        values.append((a, b, h))
    if not ids:
        raise GeorigInputError(f"no {kind}s in the file", path)
    values = np.array(values, dtype=np.float64)
    needs_geoid = any(not d.is_ellipsoidal for d in datums)
    if projected and not needs_geoid:   # no transform: pyproj only to refuse a CRS that is not projected
        if crs:
            from core.geo.crs import ProjectedCRS

            try:
                ProjectedCRS(crs)
            except GeorigInputError as exc:
                raise GeorigInputError(f"{exc.message}: the CRS of the easting/northing columns", path) from None
        enh, out_crs = values, crs
    else:
        if projected and crs is None:
            raise GeorigInputError("heights in a geoid datum need the points' CRS to be converted (give --crs)",
                                   path)
        from core.geo.crs import ProjectedCRS  # pyproj: only when positions must be transformed

        if projected:
            try:
                projection = ProjectedCRS(crs)
            except GeorigInputError as exc:
                raise GeorigInputError(exc.message, path) from None
            lat, lon = (np.asarray(v, float) for v in projection.to_geographic(values[:, 0], values[:, 1]))
            e, n = values[:, 0], values[:, 1]
        else:
            lat, lon = values[:, 0], values[:, 1]
            try:
                projection = ProjectedCRS.for_points(lat, lon, crs)
            except GeorigInputError as exc:
                raise GeorigInputError(exc.message, path) from None
            e, n = (np.asarray(v, float) for v in projection.to_projected(lat, lon))
        h = _ellipsoidal(values[:, 2], lat, lon, datums)
        enh, out_crs = np.column_stack([e, n, h]), projection.name
    points = {i: SurveyPoint(i, enh[k].copy(), sigmas[k][0], sigmas[k][1], lines[i]) for k, i in enumerate(ids)}
    return SurveyPoints(points=points, crs=out_crs, source=path,
                        geographic_input=geographic, datums=frozenset(d.name for d in datums))


def _ellipsoidal(heights: np.ndarray, lat: np.ndarray, lon: np.ndarray, datums: list) -> np.ndarray:
    """h = H + N per row, each row in its own datum."""
    from core.geo.geoid import from_datum

    out = np.array(heights, dtype=np.float64)
    for datum in {d.name: d for d in datums}.values():
        rows = np.array([d.name == datum.name for d in datums])
        out[rows] = from_datum(datum, lat[rows], lon[rows], heights[rows])
    return out


def _optional(cells: list[str], index: int | None, column: str, path: Path, line: int) -> float:
    """An optional non-negative number (0 when the column is absent or the cell empty)."""
    if index is None or index >= len(cells) or cells[index] == "":
        return 0.0
    value = number(cells, index, column, path, line)
    if value < 0:
        raise GeorigInputError(f"{column} {value} is negative (a 1-sigma in metres expected)", path, line=line)
    return value
