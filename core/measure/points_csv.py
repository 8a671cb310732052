"""POINTS.csv, the output of `georig measure` (CONVENTIONS.md "Measured points").

Columns: `id, easting, northing, height_m, crs, lat, lon, cov_ee, cov_en, cov_eu, cov_nn, cov_nu, cov_uu` (m^2,
in the CRS), `n_rays, angle_spread_deg, status`, then `ellipse_major_m, ellipse_minor_m` (1-sigma semi-axes
of the horizontal error ellipse; x 2.4477 for 95 %), `ellipse_azimuth_deg` (grid azimuth of the major axis,
[0, 180)), `sigma_u_m`, `chi2, dof` (consistency of the rays), `method` (rays / plane / ground),
`rejected_images` (';'-separated), `notes`, `assumptions` (the error-model defaults in force).

Status: OK; NARROW_ANGLE (rays within `min_angle_deg` of each other: the point is weak along the line of
sight, seed 002); SINGLE_RAY (one ray met a plane); INCONSISTENT (the rays disagree beyond their
uncertainty and no single ray can be blamed); FAILED (no coordinates: see notes).
"""
from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.errors import GeorigInputError
from core.checks import parse_number
from core.fileio import atomic_write_text, read_text
from core.measure.ellipse import horizontal_ellipse

COLUMNS = ("id", "easting", "northing", "height_m", "crs", "lat", "lon", "cov_ee", "cov_en", "cov_eu", "cov_nn",
           "cov_nu", "cov_uu", "n_rays", "angle_spread_deg", "status", "ellipse_major_m", "ellipse_minor_m",
           "ellipse_azimuth_deg", "sigma_u_m", "chi2", "dof", "method", "rejected_images", "notes", "assumptions")
_COV_INDEX = {"cov_ee": (0, 0), "cov_en": (0, 1), "cov_eu": (0, 2), "cov_nn": (1, 1), "cov_nu": (1, 2),
              "cov_uu": (2, 2)}


@dataclass
class MeasuredPoint:
    point_id: str
    X: np.ndarray                 # (3,) E, N, h (m); NaN when FAILED
    cov: np.ndarray               # (3, 3) m^2
    crs: str
    n_rays: int
    angle_spread_deg: float
    status: str
    method: str = "rays"
    chi2: float = math.nan
    dof: int = 0
    rejected_images: list[str] = field(default_factory=list)
    notes: str = ""
    assumptions: str = ""
    lat: float = math.nan
    lon: float = math.nan

    @property
    def has_position(self) -> bool:
        return bool(np.all(np.isfinite(self.X)))


def _fmt(value: float, digits: int) -> str:
    return "" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def points_to_csv_text(points: list[MeasuredPoint]) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(COLUMNS)
    for p in points:
        major, minor, azimuth = horizontal_ellipse(p.cov)
        cov = np.asarray(p.cov, float)
        row = [p.point_id, _fmt(p.X[0], 4), _fmt(p.X[1], 4), _fmt(p.X[2], 4), p.crs, _fmt(p.lat, 9),
               _fmt(p.lon, 9)]
        row += ["" if not math.isfinite(cov[i, j]) else f"{cov[i, j]:.6e}" for i, j in _COV_INDEX.values()]
        row += [p.n_rays, _fmt(p.angle_spread_deg, 2), p.status, _fmt(major, 4), _fmt(minor, 4), _fmt(azimuth, 1),
                _fmt(math.sqrt(cov[2, 2]) if cov[2, 2] >= 0 else math.nan, 4), _fmt(p.chi2, 3), p.dof, p.method,
                ";".join(p.rejected_images), p.notes, p.assumptions]
        writer.writerow(row)
    return out.getvalue()


def write_points_csv(path: str | Path, points: list[MeasuredPoint]) -> Path:
    return atomic_write_text(path, points_to_csv_text(points))


def _num(row: dict, name: str, path: Path, line: int) -> float:
    """A cell; empty or `nan` is NaN (a point that could not be measured), anything else finite and plausible."""
    return parse_number(row.get(name), name, path, line, default=math.nan, allow_nan=True)


def read_points_csv(path: str | Path) -> list[MeasuredPoint]:
    """Read a POINTS.csv (only the CONVENTIONS columns are required; the rest default)."""
    path = Path(path)
    handle = io.StringIO(read_text(path, "CSV"), newline="")
    points = []
    with handle:
        reader = csv.DictReader(handle)
        reader.fieldnames = [name.strip() for name in (reader.fieldnames or [])]
        required = ("id", "easting", "northing", "height_m", *_COV_INDEX)
        missing = [c for c in required if c not in reader.fieldnames]
        if missing:
            raise GeorigInputError(f"not a points CSV: lacks {', '.join(missing)}", path, line=1)
        for line, row in enumerate(reader, start=2):
            X = np.array([_num(row, c, path, line) for c in ("easting", "northing", "height_m")])
            cov = np.full((3, 3), np.nan)
            for name, (i, j) in _COV_INDEX.items():
                cov[i, j] = cov[j, i] = _num(row, name, path, line)
            n_rays = _num(row, "n_rays", path, line)
            dof = _num(row, "dof", path, line)
            points.append(MeasuredPoint(
                point_id=(row.get("id") or "").strip(), X=X, cov=cov, crs=(row.get("crs") or "").strip(),
                n_rays=int(n_rays) if math.isfinite(n_rays) else 0,
                angle_spread_deg=_num(row, "angle_spread_deg", path, line),
                status=(row.get("status") or "OK").strip() or "OK", method=(row.get("method") or "").strip(),
                chi2=_num(row, "chi2", path, line), dof=int(dof) if math.isfinite(dof) else 0,
                rejected_images=[s for s in (row.get("rejected_images") or "").split(";") if s],
                notes=(row.get("notes") or "").strip(), assumptions=(row.get("assumptions") or "").strip(),
                lat=_num(row, "lat", path, line), lon=_num(row, "lon", path, line)))
    return points
