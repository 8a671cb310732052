"""Files written beside the JPEGs for people and SfM software; each states its CRS and vertical datum.

Heights: every sidecar's z is `FrameRecord.height_exported_m`, the camera centre in the export's vertical datum
(EGM96 by default, core.geo.geoid), as in EXIF GPSAltitude; frames.csv keeps the ellipsoidal `height_m` as well.

- `frames.csv`: one row per JPEG (`core.records.frames_csv`, the format's one owner).
- `geo.txt` (OpenDroneMap, opendm/geo.py `GeoFile`): first line the CRS (`EPSG:xxxx`), a `#` line with the
  datum (ODM skips `#` lines), then `image x y z`. Fields 4-6 would be read as yaw/pitch/roll and ODM turns them
  into a rotation 40-61 degrees wrong for a forward-looking camera (core/export/tags.py), so they, and with them
  the accuracies ODM reads only as fields 7-8, are written only with `include_angles`.
- `pix4dmatic_geolocation.csv` (PIX4Dmatic, File > Import image geolocations and orientations): a `#` comment as
  first line (PIX4Dmatic refuses any other header), then `image,X,Y,Z,yaw,pitch,roll,accuracy_horz,accuracy_vert`
  in the projected CRS; yaw/pitch/roll are the XMP `Camera:` angles (CONVENTIONS.md).
- `pix4d_geolocation.csv` (PIX4Dmapper, Image Properties Editor > Geolocation and Orientation > From File,
  format "X, Y, Z, Omega, Phi, Kappa, Accuracy Horz, Accuracy Vert"): the same `#` comment line, then
  `image,X,Y,Z,omega,phi,kappa,accuracy_horz,accuracy_vert` (omega/phi/kappa of CONVENTIONS.md: grid north).
- `metashape_reference.csv` (Metashape, File > Import > Import Reference or `metashape_import.py`): two `#` lines
  (what the file holds; the column names), then `label,easting,northing,altitude,omega,phi,kappa,sx,sy,sz`:
  rotation angles Omega/Phi/Kappa, per-axis 1-sigma (sx = sy = sigma_h / sqrt 2). Metashape's importer reads no
  CRS from a CSV, so `metashape_import.py` (run in Metashape's Python console) imports it with the CRS as WKT.
- `colmap_ref_images.txt`: a `#` line, then `image X Y Z` in the projected CRS: the `--ref_images_path` file of
  COLMAP's `model_aligner`, which must be told `--ref_is_gps 0 --alignment_type custom` (import guide).
"""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from core.fileio import atomic_write_text
from core.geo.geoid import VerticalDatum
from core.records.frames_csv import FrameRecord, write_frames_csv

ODM_GEO_TXT = "geo.txt"
PIX4DMATIC_CSV = "pix4dmatic_geolocation.csv"
PIX4D_CSV = "pix4d_geolocation.csv"
METASHAPE_CSV = "metashape_reference.csv"
METASHAPE_SCRIPT = "metashape_import.py"
COLMAP_REF = "colmap_ref_images.txt"
METASHAPE_COLUMNS = "nxyzabcXYZ"   # Metashape's importReference column codes for the CSV's columns, in order


def _number(value: float, digits: int) -> str:
    return f"{value:.{digits}f}" if math.isfinite(value) else "nan"


def _csv_text(header, rows) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    if header is not None:
        writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()


def _where(crs_name: str, datum: VerticalDatum) -> str:
    return f"CRS {crs_name}, heights {datum.label}"


def write_odm_geo(outdir: Path, records: list[FrameRecord], crs_name: str, datum: VerticalDatum,
                  include_angles: bool = False) -> Path:
    columns = "image x y z yaw pitch roll horizontal_1sigma vertical_1sigma" if include_angles else "image x y z"
    lines = [crs_name, f"# Georig: {_where(crs_name, datum)}; columns {columns}"]
    for r in records:
        fields = [r.image, _number(r.easting, 4), _number(r.northing, 4), _number(r.height_exported_m, 4)]
        if include_angles:
            fields += [_number(r.yaw_deg, 6), _number(r.pitch_deg, 6), _number(r.roll_deg, 6),
                       _number(r.sigma_h_m, 4), _number(r.sigma_v_m, 4)]
        lines.append(" ".join(fields))
    return atomic_write_text(outdir / ODM_GEO_TXT, "\n".join(lines) + "\n")


def _write_pix4d(path: Path, records: list[FrameRecord], crs_name: str, datum: VerticalDatum,
                 angle_names: tuple[str, str, str], angles) -> Path:
    """A Pix4D image geolocation file: one `#` comment line, then image,X,Y,Z,3 angles,accuracy_horz,accuracy_vert."""
    comment = (f"#imagename,X,Y,Z,{','.join(angle_names)},accuracy_horz,accuracy_vert ({_where(crs_name, datum)}; "
               "angles deg; accuracies 1-sigma m)\n")
    rows = [[r.image, _number(r.easting, 4), _number(r.northing, 4), _number(r.height_exported_m, 4),
             *(_number(a, 6) for a in angles(r)), _number(r.sigma_h_m, 4), _number(r.sigma_v_m, 4)]
            for r in records]
    return atomic_write_text(path, comment + _csv_text(None, rows))


def write_pix4dmatic_csv(outdir: Path, records: list[FrameRecord], crs_name: str, datum: VerticalDatum) -> Path:
    return _write_pix4d(outdir / PIX4DMATIC_CSV, records, crs_name, datum, ("yaw", "pitch", "roll"),
                        lambda r: (r.yaw_deg, r.pitch_deg, r.roll_deg))


def write_pix4d_csv(outdir: Path, records: list[FrameRecord], crs_name: str, datum: VerticalDatum) -> Path:
    return _write_pix4d(outdir / PIX4D_CSV, records, crs_name, datum, ("omega", "phi", "kappa"),
                        lambda r: (r.omega_deg, r.phi_deg, r.kappa_deg))


def write_metashape_csv(outdir: Path, records: list[FrameRecord], crs_name: str, datum: VerticalDatum) -> Path:
    rows = []
    for r in records:
        per_axis = r.sigma_h_m / math.sqrt(2.0) if math.isfinite(r.sigma_h_m) else float("nan")
        rows.append([r.image, _number(r.easting, 4), _number(r.northing, 4), _number(r.height_exported_m, 4),
                     _number(r.omega_deg, 6), _number(r.phi_deg, 6), _number(r.kappa_deg, 6),
                     _number(per_axis, 4), _number(per_axis, 4), _number(r.sigma_v_m, 4)])
    head = (f"# Georig camera reference: {_where(crs_name, datum)}; rotation angles Omega/Phi/Kappa (deg); "
            "accuracies 1-sigma per axis (m)\n"
            "#label,easting,northing,altitude,omega,phi,kappa,sx,sy,sz\n")
    return atomic_write_text(outdir / METASHAPE_CSV, head + _csv_text(None, rows))


def metashape_script(crs_wkt: str) -> str:
    """A script for Metashape's Python console that imports the reference CSV with its CRS and angle convention."""
    return f'''"""Import {METASHAPE_CSV} into the active Metashape chunk (Tools > Run Script, with this folder's photos added).

Written by Georig for this export: the CSV's columns, its angle convention and its CRS (as WKT, since Metashape
reads none from a CSV).
"""
import os

import Metashape

CRS_WKT = {crs_wkt!r}

chunk = Metashape.app.document.chunk
chunk.crs = Metashape.CoordinateSystem(CRS_WKT)
chunk.euler_angles = Metashape.EulerAnglesOPK
chunk.importReference(path=os.path.join(os.path.dirname(os.path.abspath(__file__)), "{METASHAPE_CSV}"),
                      format=Metashape.ReferenceFormatCSV, columns="{METASHAPE_COLUMNS}", delimiter=",",
                      skip_rows=2, crs=chunk.crs, items=Metashape.ReferenceItemsCameras)
print("Georig: camera reference imported")
'''


def write_metashape_script(outdir: Path, crs_wkt: str) -> Path:
    return atomic_write_text(outdir / METASHAPE_SCRIPT, metashape_script(crs_wkt))


def write_colmap_ref(outdir: Path, records: list[FrameRecord], crs_name: str, datum: VerticalDatum) -> Path:
    lines = [f"# Georig: image X Y Z, {_where(crs_name, datum)}"]
    lines += [f"{r.image} {_number(r.easting, 4)} {_number(r.northing, 4)} {_number(r.height_exported_m, 4)}"
              for r in records]
    return atomic_write_text(outdir / COLMAP_REF, "\n".join(lines) + "\n")


def write_sidecars(outdir: Path, records: list[FrameRecord], crs_name: str, datum: VerticalDatum, crs_wkt: str,
                   include_angles: bool = False) -> list[Path]:
    return [write_frames_csv(outdir, records), write_odm_geo(outdir, records, crs_name, datum, include_angles),
            write_pix4dmatic_csv(outdir, records, crs_name, datum),
            write_pix4d_csv(outdir, records, crs_name, datum),
            write_metashape_csv(outdir, records, crs_name, datum), write_metashape_script(outdir, crs_wkt),
            write_colmap_ref(outdir, records, crs_name, datum)]
