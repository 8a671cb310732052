"""Check-point truth CSV: `id,easting,northing,height` (in the CRS of the measured points) or `id,lat,lon,height`
(WGS84). Heights are WGS84 ellipsoidal, like everything Georig measures, unless the file has a `vertical_datum`
column (per point: egm96, egm2008 or ellipsoid) or the caller names the file's datum (`georig accuracy
--truth-datum egm96`): such heights are converted to ellipsoidal (h = H + N, core.geo.geoid) before any
comparison, never compared as they are. Optional 1-sigma columns of the survey itself: `sigma_h` (horizontal RMS, m: E and N each
sigma_h / sqrt 2, as GNSS receivers and the trajectory readers state it) and `sigma_v` (m); they enter the NEES
as the reference covariance (seed 002, eq. 5).

Read with the csv module: the file is a four-to-six column table (same reasons as the GCP reader).
"""
from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.checks import parse_number
from core.errors import GeorigInputError
from core.fileio import read_text
from core.geo.crs import ProjectedCRS
from core.geo.geoid import ELLIPSOID, from_datum, vertical_datum


@dataclass
class CheckPoint:
    point_id: str
    X: np.ndarray          # (3,) E, N, h in the CRS
    cov: np.ndarray        # (3, 3) m^2, the survey's own uncertainty (zeros if not given)
    line: int


def _number(row: dict, name: str, path: Path, line: int, required: bool = True) -> float:
    return parse_number(row.get(name), name, path, line, default=None if required else math.nan)


def read_checkpoints_csv(path: str | Path, crs: str, height_datum: str | None = None) -> dict[str, CheckPoint]:
    """Check points by id, heights ellipsoidal; lat/lon files are projected into `crs`. `height_datum`: the
    datum of the file's heights where it has no `vertical_datum` column (default ellipsoidal)."""
    path = Path(path)
    handle = io.StringIO(read_text(path, "CSV"), newline="")
    points: dict[str, CheckPoint] = {}
    with handle:
        reader = csv.DictReader(handle)
        header = [name.strip().lower() for name in (reader.fieldnames or [])]
        reader.fieldnames = header
        projected = {"easting", "northing"} <= set(header)
        geographic = {"lat", "lon"} <= set(header)
        height = "height" if "height" in header else "height_m" if "height_m" in header else None
        if "id" not in header or height is None or not (projected or geographic):
            raise GeorigInputError("expected the header id,easting,northing,height or id,lat,lon,height", path,
                                   line=1)
        transform = ProjectedCRS(crs)
        file_datum = ELLIPSOID if height_datum is None else vertical_datum(height_datum)
        for line, row in enumerate(reader, start=2):
            point_id = (row.get("id") or "").strip()
            if not point_id:
                raise GeorigInputError("empty id", path, line=line)
            if point_id in points:
                raise GeorigInputError(f"check point {point_id!r} appears twice", path, line=line)
            h = _number(row, height, path, line)
            if projected:
                e, n = _number(row, "easting", path, line), _number(row, "northing", path, line)
                lat, lon = (float(v) for v in transform.to_geographic(e, n))
            else:
                lat, lon = _number(row, "lat", path, line), _number(row, "lon", path, line)
                if not (-90 <= lat <= 90 and -180 <= lon <= 180):
                    raise GeorigInputError(f"lat/lon out of range: {lat}, {lon}", path, line=line)
                e, n = (float(v) for v in transform.to_projected(lat, lon))
            stated = (row.get("vertical_datum") or "").strip()
            try:
                datum = vertical_datum(stated) if stated else file_datum
            except GeorigInputError as exc:
                raise GeorigInputError(exc.message, path, line=line) from None
            h = float(from_datum(datum, lat, lon, h))
            sigma_h = _number(row, "sigma_h", path, line, required=False)
            sigma_v = _number(row, "sigma_v", path, line, required=False)
            sigma_h = 0.0 if math.isnan(sigma_h) else sigma_h
            sigma_v = 0.0 if math.isnan(sigma_v) else sigma_v
            points[point_id] = CheckPoint(point_id, np.array([e, n, h]),
                                          np.diag([sigma_h ** 2 / 2, sigma_h ** 2 / 2, sigma_v ** 2]), line)
    if not points:
        raise GeorigInputError("no check points", path)
    return points
