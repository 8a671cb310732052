"""Coordinate reference systems: WGS84 geographic (EPSG:4979) to and from the user's projected CRS.

Heights are ellipsoidal (WGS84) throughout and pass through the horizontal projection unchanged.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import pyproj

from core.errors import GeorigInputError

WGS84_GEOGRAPHIC = "EPSG:4979"


def utm_epsg_for(lat_deg: float, lon_deg: float) -> str:
    """The WGS84 UTM zone of a point: 'EPSG:326zz' north of the equator, 'EPSG:327zz' south."""
    zone = int(np.floor((lon_deg + 180.0) / 6.0)) % 60 + 1
    return f"EPSG:{32600 + zone if lat_deg >= 0 else 32700 + zone}"


@lru_cache(maxsize=32)
def _crs(crs: str) -> pyproj.CRS:
    try:
        parsed = pyproj.CRS.from_user_input(crs)
    except pyproj.exceptions.CRSError as exc:
        raise GeorigInputError(f"unknown CRS {crs!r}: {exc}") from None
    if not parsed.is_projected:
        raise GeorigInputError(f"CRS {crs!r} is not a projected CRS (easting/northing in metres)")
    return parsed


class ProjectedCRS:
    """A projected CRS with the transforms Georig needs. Axis order is always (E, N) / (lon, lat)."""

    def __init__(self, crs: str):
        self.name = crs
        self.crs = _crs(crs)
        self._forward = pyproj.Transformer.from_crs("EPSG:4326", self.crs, always_xy=True)
        self._inverse = pyproj.Transformer.from_crs(self.crs, "EPSG:4326", always_xy=True)
        self._proj = pyproj.Proj(self.crs)

    @classmethod
    def for_points(cls, lat_deg, lon_deg, crs: str | None = None) -> "ProjectedCRS":
        """The user's CRS, or by default the UTM zone of the points' centroid."""
        if crs:
            return cls(crs)
        return cls(utm_epsg_for(float(np.mean(lat_deg)), float(np.mean(lon_deg))))

    def to_projected(self, lat_deg, lon_deg, height_m=None):
        """(lat, lon[, h]) in degrees to (E, N[, h]) in metres; arrays or scalars."""
        e, n = self._forward.transform(lon_deg, lat_deg)
        if height_m is None:
            return e, n
        return e, n, height_m

    def to_geographic(self, easting_m, northing_m, height_m=None):
        """(E, N[, h]) to (lat, lon[, h]) in degrees."""
        lon, lat = self._inverse.transform(easting_m, northing_m)
        if height_m is None:
            return lat, lon
        return lat, lon, height_m

    def meridian_convergence_deg(self, lat_deg, lon_deg):
        """gamma (degrees) at a point: grid azimuth = true azimuth - gamma (CONVENTIONS.md)."""
        if np.ndim(lat_deg) and np.size(lat_deg) == 0:   # PROJ refuses empty arrays ("must be same size")
            return np.zeros(0)
        return self._proj.get_factors(lon_deg, lat_deg).meridian_convergence

    def grid_from_true_azimuth(self, azimuth_true_deg, lat_deg, lon_deg):
        return np.mod(np.asarray(azimuth_true_deg) - self.meridian_convergence_deg(lat_deg, lon_deg), 360.0)

    def true_from_grid_azimuth(self, azimuth_grid_deg, lat_deg, lon_deg):
        return np.mod(np.asarray(azimuth_grid_deg) + self.meridian_convergence_deg(lat_deg, lon_deg), 360.0)

    def scale_factor(self, lat_deg, lon_deg):
        """Point scale factor of the projection (grid distance / ellipsoid distance)."""
        return self._proj.get_factors(lon_deg, lat_deg).meridional_scale


def crs_choices() -> list[tuple[str, str]]:
    """Every EPSG projected, geographic 2D and compound CRS pyproj's database knows, as (code, label) with
    labels like "WGS 84 / UTM zone 17N — EPSG:32617", sorted by name; deprecated ones left out. For a CRS picker
    that finds a CRS by name or by code."""
    from pyproj.database import query_crs_info
    from pyproj.enums import PJType

    infos = query_crs_info(auth_name="EPSG", pj_types=[PJType.PROJECTED_CRS, PJType.GEOGRAPHIC_2D_CRS,
                                                        PJType.COMPOUND_CRS], allow_deprecated=False)
    choices = [(f"EPSG:{info.code}", f"{info.name} \u2014 EPSG:{info.code}") for info in infos]
    return sorted(choices, key=lambda choice: choice[1].lower())
