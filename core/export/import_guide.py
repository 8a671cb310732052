"""IMPORT.md: the import guide written into every export folder, for that export (CRS, vertical datum, accuracies,
which file each program takes and the exact steps or commands).

What each program does with Georig's files was read from its source or manual (the test file
tests/export/test_sfm_readers.py re-implements the OpenSfM and ODM functions and names them); the guide says
where a reader's own handling would mislead and how the export avoids it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.export import sfm_handoff, sidecars
from core.numbers import signed
from core.records.frames_csv import FrameRecord
from core.fileio import atomic_write_text
from core.geo.geoid import VerticalDatum

IMPORT_GUIDE = "IMPORT.md"


@dataclass(frozen=True)
class GuideFacts:
    """What the guide states about one export."""

    crs: str
    crs_compound: str          # the projected CRS with the vertical datum, e.g. "EPSG:32617+5773"
    datum: VerticalDatum
    records: list[FrameRecord]
    camera_ids: dict[str, str]  # rig camera name -> OpenSfM/ODM camera id (calibrated cameras only)
    include_angles: bool


def _percentile(values: list[float], q: float) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.percentile(finite, q)) if finite else float("nan")


def _cm(value: float) -> str:
    return f"{value * 100:.1f} cm" if math.isfinite(value) else "unknown"


def _odm_accuracy(records: list[FrameRecord]) -> float:
    """A value for ODM's --gps-accuracy: the median of ODM's own figure, max(sigma_h, sigma_v)."""
    values = [max(r.sigma_h_m, r.sigma_v_m) for r in records if math.isfinite(r.sigma_h_m)
              and math.isfinite(r.sigma_v_m)]
    return float(np.median(values)) if values else 10.0


def guide_text(facts: GuideFacts) -> str:
    records, datum = facts.records, facts.datum
    cameras = sorted({r.camera for r in records})
    sigma_h = [r.sigma_h_m for r in records]
    sigma_v = [r.sigma_v_m for r in records]
    first = min((r.utc_s for r in records), default=float("nan"))
    last = max((r.utc_s for r in records), default=float("nan"))
    undulation = [r.height_m - r.height_exported_m for r in records]
    alignment_error = max(0.1, 3.0 * _percentile(sigma_h, 95)) if records else 1.0
    odm_accuracy = _odm_accuracy(records)
    angles_in_jpeg = ("yes (exported with --xmp-angles: see the warning below)" if facts.include_angles
                      else "no (on purpose, see Orientation)")
    lines = [
        "# Importing this export into SfM software",
        "",
        f"Written by Georig for this folder: {len(records)} images from {len(cameras)} camera(s) "
        f"({', '.join(cameras)}), {len(records) and (last - first):.1f} s of drive.",
        "",
        "## What the files hold",
        "",
        f"- **Horizontal CRS** of every sidecar: `{facts.crs}` (easting, northing in metres). The JPEGs' EXIF GPS "
        "is WGS84 latitude/longitude.",
        f"- **Vertical datum**: {datum.label}. EXIF `GPSAltitude` and the z of every sidecar are the camera "
        f"centre's height in this datum" + ("" if datum.is_ellipsoidal else
                                             f" (geoid undulation here {signed(np.nanmedian(undulation), 2)} m: "
                                             "ellipsoidal height = this height + undulation)") +
        f". frames.csv has both: `height_m` (WGS84 ellipsoidal) and `height_exported_m` ({datum.name}). "
        f"As a compound CRS: `{facts.crs_compound}`.",
        f"- **Accuracy** (1-sigma, from the trajectory, lever arm and sync budget): horizontal RMS median "
        f"{_cm(_percentile(sigma_h, 50))}, 95th percentile {_cm(_percentile(sigma_h, 95))}; vertical median "
        f"{_cm(_percentile(sigma_v, 50))}. Per image in EXIF `GPSHPositioningError`, XMP "
        "`Camera:GPSXYAccuracy/GPSZAccuracy` and the sidecars.",
        "- **Time**: UTC, to the millisecond (EXIF GPS date/time stamps; DateTimeOriginal + SubSecTimeOriginal + "
        "OffsetTimeOriginal `+00:00`).",
        "- **Focal length**: EXIF FocalLength x FocalPlaneXResolution = the calibrated fx (no 35 mm equivalent, "
        "which readers round or scale differently).",
        f"- **Angles in the JPEGs**: {angles_in_jpeg}.",
        "",
        "## Orientation",
        "",
        "Yaw/pitch/roll and omega/phi/kappa of every image are in the Pix4D and Metashape sidecars, which those "
        "programs read as intended. The JPEGs' XMP and geo.txt carry no angles by default: OpenSfM "
        "(`opensfm/exif.py` extract_opk) and OpenDroneMap (`opendm/photo.py` compute_opk) turn `Camera:Yaw/Pitch/"
        "Roll` (and geo.txt's yaw pitch roll) into a rotation with a frame built from ECEF axes, 40-61 degrees "
        "wrong for a forward-looking vehicle camera. Without angles they derive no rotation prior and solve it "
        "from the images.",
    ]
    if facts.include_angles:
        lines += ["", "**Warning**: this export was made with `--xmp-angles`: OpenSfM and ODM (including ODM's "
                  "`--sfm-algorithm triangulation`) will start from that wrong rotation. Re-export without "
                  "`--xmp-angles` for them, or delete geo.txt's angle columns and the XMP angles."]
    lines += [
        "",
        "## PIX4Dmatic",
        "",
        f"1. Add the JPEGs. Image positions come from EXIF, heights {datum.label}"
        + (" (PIX4Dmatic's default for images)." if datum.name == "egm96" else
           ": set the images' vertical coordinate system to it (PIX4Dmatic assumes EGM96)."),
        f"2. File > Import image geolocations and orientations... > `{sidecars.PIX4DMATIC_CSV}` (its first line "
        "is a `#` comment; columns image, X, Y, Z, yaw, pitch, roll, accuracy horizontal, accuracy vertical).",
        f"3. Coordinate system: `{facts.crs}` (axes X = easting, Y = northing), vertical: {datum.label}.",
        "",
        "## PIX4Dmapper",
        "",
        f"1. New project, add the JPEGs. Image Properties Editor > Geolocation and Orientation > From File > "
        f"`{sidecars.PIX4D_CSV}`, file format \"X, Y, Z, Omega, Phi, Kappa, Accuracy Horz, Accuracy Vert\".",
        f"2. Image coordinate system: `{facts.crs}`; Advanced > vertical: {datum.label}"
        + (" (\"Geoid height above the ellipsoid: 0\" for ellipsoidal)." if datum.is_ellipsoidal else "."),
        "",
        "## Agisoft Metashape",
        "",
        f"1. Add the JPEGs to a chunk, then Tools > Run Script > `{sidecars.METASHAPE_SCRIPT}` (imports "
        f"`{sidecars.METASHAPE_CSV}` with the CRS `{facts.crs_compound}` as WKT and the angles as Omega/Phi/Kappa).",
        f"2. By hand instead: File > Import > Import Reference > `{sidecars.METASHAPE_CSV}`: start at row 3, "
        "delimiter comma, columns label 1, easting 2, northing 3, altitude 4, omega 5, phi 6, kappa 7, accuracy "
        f"8-10 (X, Y, Z); Rotation angles: Omega, Phi, Kappa; Coordinate System: `{facts.crs}` with "
        f"{datum.label}" + (" (Metashape needs its EGM2008 geoid file for this)." if datum.name == "egm2008"
                            else "."),
        "",
        "## OpenDroneMap / WebODM",
        "",
        "1. Upload the JPEGs (positions and heights from EXIF). Do not add geo.txt unless you need projected "
        f"coordinates: ODM then drops the XMP accuracies{'' if facts.include_angles else ' (geo.txt has none)'}.",
        "2. ODM doubles the XMP accuracies (\"over-estimation\") and uses max(horizontal, vertical) as one figure; "
        f"to give it Georig's 1-sigma instead: `--gps-accuracy {odm_accuracy:.3f}`.",
    ]
    if facts.camera_ids:
        lines.append(f"3. Calibrated lens: `--cameras {sfm_handoff.ODM_CAMERAS}` (WebODM: the \"cameras\" option, "
                     "upload the file).")
    lines += [
        "4. Times: ODM reads SubSecTime but drops its leading zeros (\"045\" becomes 0.45 s), so images taken "
        "in the first 100 ms of a second get a time up to 0.9 s late inside ODM; positions are unaffected.",
        "",
        "```",
        f"docker run -ti --rm -v \"$PWD\":/datasets/code/images opendronemap/odm --project-path /datasets "
        f"--gps-accuracy {odm_accuracy:.3f}" + (f" --cameras /datasets/code/images/{sfm_handoff.ODM_CAMERAS}"
                                                 if facts.camera_ids else ""),
        "```",
        "",
        "## OpenSfM",
        "",
        "```",
        "mkdir -p dataset && ln -s \"$PWD\" dataset/images",
        f"cp {sfm_handoff.OPENSFM_EXIF_OVERRIDES} dataset/exif_overrides.json",
    ]
    if facts.camera_ids:
        lines.append(f"cp {sfm_handoff.OPENSFM_CAMERAS} dataset/camera_models_overrides.json")
    lines += [
        "bin/opensfm_run_all dataset",
        "```",
        "",
        "exif_overrides.json gives each image its 1-sigma (`dop`, the per-axis RMS) where OpenSfM would assume "
        "15 m; camera_models_overrides.json gives the calibrated lens, keyed by the camera id OpenSfM builds from "
        "the EXIF" + (": " + ", ".join(f"`{cid}` ({name})" for name, cid in sorted(facts.camera_ids.items()))
                      if facts.camera_ids else " (no calibrated camera in this export)") + ".",
        "",
        "## COLMAP",
        "",
        "COLMAP reads the calibrated fx from the EXIF. To georegister a reconstruction made without priors, "
        f"`{sidecars.COLMAP_REF}` holds `image X Y Z` in `{facts.crs}` ({datum.label}); COLMAP must be told the "
        "coordinates are not GPS (its default `--ref_is_gps 1` would read easting/northing as latitude/longitude):",
        "",
        "```",
        f"colmap model_aligner --input_path sparse/0 --output_path sparse_georef --ref_images_path "
        f"{sidecars.COLMAP_REF} --ref_is_gps 0 --alignment_type custom "
        f"--alignment_max_error {alignment_error:.2f}",
        "```",
        "",
        "(`--alignment_max_error` is 3 x the 95th percentile of the horizontal 1-sigma.) Without "
        "`--ref_images_path`, COLMAP 3.10+ stores the EXIF GPS (latitude, longitude, GPSAltitude) as position "
        "priors when it extracts features (used by `colmap pose_prior_mapper`).",
        "",
    ]
    return "\n".join(lines)


def write_import_guide(outdir: Path, facts: GuideFacts) -> Path:
    return atomic_write_text(outdir / IMPORT_GUIDE, guide_text(facts))
