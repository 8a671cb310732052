"""Files written beside the JPEGs for people and SfM software: frames.csv, geo.txt, Pix4D and Metashape CSVs.

- `frames.csv`: one row per JPEG (`core.records.frames_csv`, the format's one owner).
- `geo.txt` (OpenDroneMap): first line the CRS (`EPSG:xxxx`), then `image x y z yaw pitch roll horz vert`.
  This follows ODM's own parser (opendm/geo.py `GeoFile`): fields 1-3 are coordinates in the header's CRS, 4-6
  are read as yaw/pitch/roll (degrees; ODM turns them into omega/phi/kappa with its `compute_opk`: NED, true
  north, a nadir camera with the image top forward is 0/0/0, i.e. the XMP `Camera:` angles), 7-8 accuracies (m).
- `pix4d_geolocation.csv`: `imagename,X,Y,Z,omega,phi,kappa,accuracy_horz,accuracy_vert` in the projected CRS
  (Pix4D's image geolocation file; omega/phi/kappa as CONVENTIONS.md defines them).
- `metashape_reference.csv`: `label,easting,northing,altitude,omega,phi,kappa,sx,sy,sz` with a `# CRS` line
  (Metashape's Import Reference, rotation angles set to Omega/Phi/Kappa).
- `colmap_ref_images.txt`: `image X Y Z` per line in the projected CRS, the `--ref_images_path` file of
  COLMAP's `model_aligner` (georegisters a reconstruction made without priors).
"""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from core.fileio import atomic_write_text
from core.records.frames_csv import FrameRecord, write_frames_csv

ODM_GEO_TXT = "geo.txt"
PIX4D_CSV = "pix4d_geolocation.csv"
METASHAPE_CSV = "metashape_reference.csv"
COLMAP_REF = "colmap_ref_images.txt"


def _number(value: float, digits: int) -> str:
    return f"{value:.{digits}f}" if math.isfinite(value) else "nan"


def _csv_text(header, rows) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()


def write_odm_geo(outdir: Path, records: list[FrameRecord], crs_name: str) -> Path:
    lines = [crs_name]
    for r in records:
        lines.append(" ".join([r.image, _number(r.easting, 4), _number(r.northing, 4), _number(r.height_m, 4),
                               _number(r.yaw_deg, 6), _number(r.pitch_deg, 6), _number(r.roll_deg, 6),
                               _number(r.sigma_h_m, 4), _number(r.sigma_v_m, 4)]))
    return atomic_write_text(outdir / ODM_GEO_TXT, "\n".join(lines) + "\n")


def write_pix4d_csv(outdir: Path, records: list[FrameRecord]) -> Path:
    rows = [[r.image, _number(r.easting, 4), _number(r.northing, 4), _number(r.height_m, 4),
             _number(r.omega_deg, 6), _number(r.phi_deg, 6), _number(r.kappa_deg, 6), _number(r.sigma_h_m, 4),
             _number(r.sigma_v_m, 4)] for r in records]
    header = ["imagename", "X", "Y", "Z", "omega", "phi", "kappa", "accuracy_horz", "accuracy_vert"]
    return atomic_write_text(outdir / PIX4D_CSV, _csv_text(header, rows))


def write_metashape_csv(outdir: Path, records: list[FrameRecord], crs_name: str) -> Path:
    rows = []
    for r in records:
        per_axis = r.sigma_h_m / math.sqrt(2.0) if math.isfinite(r.sigma_h_m) else float("nan")
        rows.append([r.image, _number(r.easting, 4), _number(r.northing, 4), _number(r.height_m, 4),
                     _number(r.omega_deg, 6), _number(r.phi_deg, 6), _number(r.kappa_deg, 6),
                     _number(per_axis, 4), _number(per_axis, 4), _number(r.sigma_v_m, 4)])
    header = ["label", "easting", "northing", "altitude", "omega", "phi", "kappa", "sx", "sy", "sz"]
    return atomic_write_text(outdir / METASHAPE_CSV, f"# CRS: {crs_name}\n" + _csv_text(header, rows))


def write_colmap_ref(outdir: Path, records: list[FrameRecord]) -> Path:
    lines = [f"{r.image} {_number(r.easting, 4)} {_number(r.northing, 4)} {_number(r.height_m, 4)}" for r in records]
    return atomic_write_text(outdir / COLMAP_REF, "\n".join(lines) + "\n")


def write_sidecars(outdir: Path, records: list[FrameRecord], crs_name: str) -> list[Path]:
    return [write_frames_csv(outdir, records), write_odm_geo(outdir, records, crs_name),
            write_pix4d_csv(outdir, records), write_metashape_csv(outdir, records, crs_name),
            write_colmap_ref(outdir, records)]
