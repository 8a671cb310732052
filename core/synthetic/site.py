"""Where every synthetic drive and scene is, and the cameras it carries unless told otherwise.

`SITE`: the paper's campus near Columbus, Ohio, in UTM 17N (EPSG:32617): eastings near 3.3e5 and northings near
4.43e6 (large coordinates, so the centring of object coordinates matters), a meridian convergence of about
-1.3 deg (grid and true headings differ). `START_UTC`: when a drive starts unless told otherwise.
`default_camera_model`: the default pinhole (~60 deg horizontal field of view, moderate barrel distortion) or
fisheye (Kannala-Brandt) camera, at any image size.
"""
from __future__ import annotations

import calendar
from dataclasses import dataclass

import numpy as np

from core.camera import CameraModel
from core.geo.crs import ProjectedCRS

# 2024-06-12 15:30:00.137 UTC: not on a GNSS epoch, so frames fall between epochs.
START_UTC = calendar.timegm((2024, 6, 12, 15, 30, 0)) + 0.137


@dataclass(frozen=True)
class Site:
    """A place: a projected CRS and the geographic point (degrees) where drives start, at an ellipsoidal height
    (m) of the GNSS antenna."""

    crs: str = "EPSG:32617"
    lat_deg: float = 40.0011
    lon_deg: float = -83.0154
    antenna_height_m: float = 190.0

    def projected(self) -> ProjectedCRS:
        return ProjectedCRS(self.crs)

    def origin_enh(self) -> np.ndarray:
        """The start point (E, N, ellipsoidal h) in the site's CRS (m)."""
        e, n = self.projected().to_projected(self.lat_deg, self.lon_deg)
        return np.array([float(e), float(n), self.antenna_height_m])


SITE = Site()


def default_camera_model(image_size=(1280, 960), model: str = "pinhole") -> CameraModel:
    """The default camera at `image_size` (intrinsics scale with the width): a pinhole with fx = fy = 1100 px at
    1280 px wide and Brown-Conrady distortion, or a fisheye (f = 520 px at 1280) with Kannala-Brandt distortion.
    The principal point is a pixel or so off the centre, as a real one is."""
    w, h = int(image_size[0]), int(image_size[1])
    scale = w / 1280.0
    if model == "fisheye":
        f, dist = 520.0, [0.05, -0.01, 0.003, -0.001]
    elif model == "pinhole":
        f, dist = 1100.0, [-0.12, 0.05, 0.0005, -0.0003, 0.0]
    else:
        raise ValueError(f"unknown camera model {model!r} (pinhole or fisheye)")
    K = np.array([[f * scale, 0.0, w / 2.0 + 1.3 * scale], [0.0, f * scale, h / 2.0 - 1.1 * scale], [0.0, 0.0, 1.0]])
    return CameraModel(model, (w, h), K, np.array(dist))
