"""Hand-off files for the open-source pipeline, so OpenSfM and ODM start from Georig's lens and accuracies.

- `opensfm_camera_models_overrides.json` (OpenSfM's `camera_models_overrides.json`) and `odm_cameras.json`
  (ODM's `--cameras`): the calibrated lens of each camera, keyed by the camera id OpenSfM and ODM build from the
  EXIF (`opensfm/exif.py camera_id_`, `opendm/photo.py ODM_Photo.camera_id`: "v2 make model width height brown
  focal_ratio[:6]", lower case), in OpenSfM's normalised units (lengths / max(width, height), principal point
  from the image centre, OpenCV's k1 k2 p1 p2 k3 for "brown", k1..k4 for "fisheye_opencv").
- `opensfm_exif_overrides.json` (OpenSfM's `exif_overrides.json`): per image the `gps` block with its 1-sigma,
  since OpenSfM reads only GPSDOP (and then as metres) and otherwise assumes 15 m. OpenSfM replaces the whole
  `gps` entry, so latitude, longitude and altitude (the export's vertical datum) are repeated; `dop` is
  OpenSfM's isotropic per-axis standard deviation: the RMS of the three per-axis 1-sigmas,
  sqrt((sigma_h^2 + sigma_v^2) / 3) with sigma_h the horizontal RMS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.camera import CameraModel
from core.records.frames_csv import FrameRecord
from core.export.tags import FOCAL_PLANE_UNIT_CM, LensTags
from core.fileio import atomic_write_json

OPENSFM_CAMERAS = "opensfm_camera_models_overrides.json"
OPENSFM_EXIF_OVERRIDES = "opensfm_exif_overrides.json"
ODM_CAMERAS = "odm_cameras.json"
_MM_PER_UNIT = {2: 25.4, 3: 10.0, 4: 1.0, 5: 0.001}   # EXIF resolution units, as opensfm/exif.py get_mm_per_unit


@dataclass(frozen=True)
class ExportedCamera:
    """One camera of an export as its JPEGs describe it: EXIF make/model/size/lens and the images' lens model."""

    make: str
    model: str
    image_size: tuple[int, int]
    lens: LensTags
    image_model: CameraModel


def exif_focal_ratio(lens: LensTags, width: int) -> float:
    """FocalLength / sensor width, computed as OpenSfM's `extract_sensor_width` + `compute_focal` do from the
    rationals (same operations in the same order, so the camera id's digits are OpenSfM's)."""
    pixels_per_unit = float(lens.focal_plane_px_per_cm[0].numerator) / float(lens.focal_plane_px_per_cm[0].denominator)
    sensor_width = width * (1 / pixels_per_unit) * _MM_PER_UNIT[FOCAL_PLANE_UNIT_CM]
    focal = float(lens.focal_length_mm.numerator) / float(lens.focal_length_mm.denominator)
    return focal / sensor_width


def sfm_camera_id(camera: ExportedCamera) -> str:
    """The id OpenSfM and ODM give this camera when they read its JPEGs (no XMP projection type: "brown")."""
    make, model = camera.make, camera.model
    if make != "unknown":
        model = model.replace(make, "")
    width, height = camera.image_size
    parts = ["v2", make.strip(), model.strip(), str(int(width)), str(int(height)), "brown",
             str(float(exif_focal_ratio(camera.lens, width)))[:6]]
    return " ".join(parts).lower()


def opensfm_camera(model: CameraModel) -> dict:
    """The calibration in OpenSfM's camera-model format (normalised by max(width, height))."""
    width, height = model.image_size
    size = float(max(width, height))
    entry = {"projection_type": "fisheye_opencv" if model.model == "fisheye" else "brown",
             "width": int(width), "height": int(height),
             "focal_x": model.fx / size, "focal_y": model.fy / size,
             # OpenSfM's normalised x is (u + 0.5 - width / 2) / size for OpenCV's pixel u.
             "c_x": (model.cx + 0.5 - width / 2.0) / size, "c_y": (model.cy + 0.5 - height / 2.0) / size}
    dist = [float(v) for v in model.dist]
    if model.model == "fisheye":
        entry.update(zip(("k1", "k2", "k3", "k4"), dist[:4]))
    else:
        k1, k2, p1, p2, k3 = (dist + [0.0] * 5)[:5]
        entry.update(k1=k1, k2=k2, p1=p1, p2=p2, k3=k3)
    return entry


def unrepresentable_distortion(model: CameraModel) -> bool:
    """True for an OpenCV pinhole model with terms beyond k1 k2 p1 p2 k3 (rational / thin prism / tilted)."""
    return model.model != "fisheye" and bool(np.any(np.abs(model.dist[5:]) > 0))


def _dop(record: FrameRecord) -> float | None:
    values = [v for v in (record.sigma_h_m, record.sigma_v_m) if math.isfinite(v)]
    if not values:
        return None
    sigma_h = record.sigma_h_m if math.isfinite(record.sigma_h_m) else record.sigma_v_m
    sigma_v = record.sigma_v_m if math.isfinite(record.sigma_v_m) else record.sigma_h_m
    return math.sqrt((sigma_h ** 2 + sigma_v ** 2) / 3.0)


def opensfm_exif_overrides(records: list[FrameRecord]) -> dict:
    overrides = {}
    for r in records:
        gps = {"latitude": r.lat, "longitude": r.lon, "altitude": r.height_exported_m}
        dop = _dop(r)
        if dop is not None:
            gps["dop"] = dop
        overrides[r.image] = {"gps": gps}
    return overrides


def write_sfm_handoff(outdir: Path, records: list[FrameRecord], cameras: list[ExportedCamera]) -> list[Path]:
    """The OpenSfM / ODM files; the camera files only for cameras with a calibration OpenSfM can represent."""
    files = [atomic_write_json(outdir / OPENSFM_EXIF_OVERRIDES, opensfm_exif_overrides(records))]
    models = {sfm_camera_id(c): opensfm_camera(c.image_model) for c in cameras
              if not unrepresentable_distortion(c.image_model)}
    if models:
        files.append(atomic_write_json(outdir / OPENSFM_CAMERAS, models))
        files.append(atomic_write_json(outdir / ODM_CAMERAS, models))
    return files
