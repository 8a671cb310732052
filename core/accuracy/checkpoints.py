"""Check-point truth CSV: `id,easting,northing,height` (in the CRS of the measured points) or `id,lat,lon,height`
(WGS84), read by the one surveyed-points reader (`core.records.survey_points`, shared with the GCPs). Heights are
WGS84 ellipsoidal, like everything Georig measures, unless the file has a `vertical_datum` column (per point:
egm96, egm2008 or ellipsoid) or the caller names the file's datum (`georig accuracy --truth-datum egm96`): such
heights are converted to ellipsoidal (h = H + N, core.geo.geoid) before any comparison, never compared as they
are. Optional 1-sigma columns of the survey itself: `sigma_h` (horizontal RMS, m: E and N each sigma_h / sqrt 2,
as GNSS receivers and the trajectory readers state it) and `sigma_v` (m); they enter the NEES as the reference
covariance (seed 002, eq. 5).
"""
from __future__ import annotations

from pathlib import Path

from core.records.survey_points import SurveyPoint, read_survey_points

# A check point is a surveyed point: its id, (E, N, h), the survey's own 1-sigma and `cov`, its line.
CheckPoint = SurveyPoint


def read_checkpoints_csv(path: str | Path, crs: str, height_datum: str | None = None) -> dict[str, CheckPoint]:
    """Check points by id, heights ellipsoidal; lat/lon files are projected into `crs`. `height_datum`: the
    datum of the file's heights where it has no `vertical_datum` column (default ellipsoidal)."""
    return read_survey_points(path, crs, height_datum, kind="check point").points
