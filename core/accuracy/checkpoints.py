"""Check-point truth CSV: `id,easting,northing,height` (in the CRS of the measured points) or `id,lat,lon,height`
(WGS84, ellipsoidal). Optional 1-sigma columns of the survey itself: `sigma_h` (horizontal RMS, m: E and N each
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


@dataclass
class CheckPoint:
    point_id: str
    X: np.ndarray          # (3,) E, N, h in the CRS
    cov: np.ndarray        # (3, 3) m^2, the survey's own uncertainty (zeros if not given)
    line: int


def _number(row: dict, name: str, path: Path, line: int, required: bool = True) -> float:
    return parse_number(row.get(name), name, path, line, default=None if required else math.nan)


def read_checkpoints_csv(path: str | Path, crs: str) -> dict[str, CheckPoint]:
    """Check points by id; lat/lon files are projected into `crs`."""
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
        transform = None if projected else ProjectedCRS(crs)
        for line, row in enumerate(reader, start=2):
            point_id = (row.get("id") or "").strip()
            if not point_id:
                raise GeorigInputError("empty id", path, line=line)
            if point_id in points:
                raise GeorigInputError(f"check point {point_id!r} appears twice", path, line=line)
            h = _number(row, height, path, line)
            if projected:
                e, n = _number(row, "easting", path, line), _number(row, "northing", path, line)
            else:
                lat, lon = _number(row, "lat", path, line), _number(row, "lon", path, line)
                if not (-90 <= lat <= 90 and -180 <= lon <= 180):
                    raise GeorigInputError(f"lat/lon out of range: {lat}, {lon}", path, line=line)
                e, n = (float(v) for v in transform.to_projected(lat, lon))
            sigma_h = _number(row, "sigma_h", path, line, required=False)
            sigma_v = _number(row, "sigma_v", path, line, required=False)
            sigma_h = 0.0 if math.isnan(sigma_h) else sigma_h
            sigma_v = 0.0 if math.isnan(sigma_v) else sigma_v
            points[point_id] = CheckPoint(point_id, np.array([e, n, h]),
                                          np.diag([sigma_h ** 2 / 2, sigma_h ** 2 / 2, sigma_v ** 2]), line)
    if not points:
        raise GeorigInputError("no check points", path)
    return points
