"""The issue's "done when" figures on the 20 s turn drive, read back from the JPEGs by every independent reader
(exiftool where installed, exiv2, exifread)."""
from __future__ import annotations

import csv

import numpy as np
import pytest

from core.geo.geoid import egm96_grid
from core.geo.rotations import R_world_camera_from_opk, optical_axis_azimuth_true
from exif_readers import gps_utc, original_utc

# The session's rendered drive is shared: keep these tests on one xdist worker.
pytestmark = pytest.mark.xdist_group("export")

CONVENTIONS_TAGS = (
    "EXIF:GPSLatitude", "EXIF:GPSLatitudeRef", "EXIF:GPSLongitude", "EXIF:GPSLongitudeRef", "EXIF:GPSAltitude",
    "EXIF:GPSAltitudeRef", "EXIF:GPSDateStamp", "EXIF:GPSTimeStamp", "EXIF:GPSImgDirection",
    "EXIF:GPSImgDirectionRef", "EXIF:GPSHPositioningError", "EXIF:DateTimeOriginal", "EXIF:SubSecTimeOriginal",
    "EXIF:OffsetTimeOriginal", "EXIF:SubSecTime", "EXIF:OffsetTime", "EXIF:FocalLength",
    "EXIF:FocalPlaneXResolution", "EXIF:FocalPlaneYResolution", "EXIF:FocalPlaneResolutionUnit", "EXIF:Make",
    "EXIF:Model", "EXIF:ExifImageWidth", "EXIF:ExifImageHeight")
# No XMP:Yaw/Pitch/Roll by default: OpenSfM and ODM misread them (tests/export/test_sfm_readers.py).
XMP_TAGS = ("XMP:GPSXYAccuracy", "XMP:GPSZAccuracy")


def _frames(exported):
    with open(exported.outdir / "frames.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def _true_times(exported, rows):
    times = exported.paths.frame_times_utc["front"]
    return np.array([times[int(r["frame_index"])] for r in rows])


def test_100_frames_at_5_fps(exported_turn, exif_records):
    rows = _frames(exported_turn)
    assert len(rows) == 100
    assert len(exif_records) == 100 and set(exif_records) == {r["image"] for r in rows}
    spacing = np.diff([float(r["video_time_s"]) for r in rows])
    assert np.all(np.abs(spacing - 0.2) < 1.0 / 36.0)


def test_camera_centres_from_exif_within_3cm_horizontal_5cm_vertical(exported_turn, exif_records):
    rows = _frames(exported_turn)
    truth = exported_turn.truth.truth_at(_true_times(exported_turn, rows))
    crs = exported_turn.truth.crs
    exif = [exif_records[r["image"]] for r in rows]
    lat = np.array([e["EXIF:GPSLatitude"] * (1 if e["EXIF:GPSLatitudeRef"] == "N" else -1) for e in exif])
    lon = np.array([e["EXIF:GPSLongitude"] * (1 if e["EXIF:GPSLongitudeRef"] == "E" else -1) for e in exif])
    alt = np.array([e["EXIF:GPSAltitude"] * (1 if e["EXIF:GPSAltitudeRef"] == 0 else -1) for e in exif])
    e, n = crs.to_projected(lat, lon)
    C_true = truth.cameras["front"].C_world
    horizontal = np.hypot(e - C_true[:, 0], n - C_true[:, 1])
    # GPSAltitude is the height above EGM96 (tests/export/test_sfm_geoid.py checks the geoid itself).
    vertical = np.abs(alt - (C_true[:, 2] - egm96_grid().undulation(lat, lon)))
    assert horizontal.max() < 0.03, horizontal.max()
    assert vertical.max() < 0.05, vertical.max()
    # The antenna alone (no lever arm) would be ~1.9 m away: the figure tests the lever arm.
    antenna_offset = np.hypot(truth.antenna[:, 0] - C_true[:, 0], truth.antenna[:, 1] - C_true[:, 1])
    assert antenna_offset.min() > 1.8


def test_utc_within_2ms(exported_turn, exif_records):
    rows = _frames(exported_turn)
    true_t = _true_times(exported_turn, rows)
    for row, t in zip(rows, true_t):
        record = exif_records[row["image"]]
        assert abs(gps_utc(record).timestamp() - t) < 0.002
        assert abs(original_utc(record).timestamp() - t) < 0.002


def test_heading_within_half_degree(exported_turn, exif_records):
    rows = _frames(exported_turn)
    truth = exported_turn.truth.truth_at(_true_times(exported_turn, rows))
    heading = np.array([float(r["heading_deg"]) for r in rows])
    error = np.abs((heading - truth.heading_true_deg + 180.0) % 360.0 - 180.0)
    assert error.max() < 0.5, error.max()
    # The turn is in the clip: the heading changes by 90 degrees.
    assert np.ptp(np.unwrap(np.radians(truth.heading_true_deg))) > np.radians(89.0)
    # GPSImgDirection of a camera with yaw 0 is the heading (true north).
    direction = np.array([exif_records[r["image"]]["EXIF:GPSImgDirection"] for r in rows])
    error = np.abs((direction - truth.heading_true_deg + 180.0) % 360.0 - 180.0)
    assert error.max() < 0.5, error.max()


def test_every_conventions_tag_is_found_by_each_reader(exif_records):
    for name, record in exif_records.items():
        missing = [tag for tag in CONVENTIONS_TAGS if tag not in record]
        assert not missing, f"{name}: {missing}"
        assert record["EXIF:GPSImgDirectionRef"] == "T"
        assert record["EXIF:OffsetTimeOriginal"] == record["EXIF:OffsetTime"] == "+00:00"
        assert "EXIF:FocalLengthIn35mmFormat" not in record and "XMP:Yaw" not in record
        assert record["EXIF:ExifImageWidth"] == 320 and record["EXIF:ExifImageHeight"] == 240
        if "File:ImageWidth" in record:   # exifread does not read the JPEG frame header
            assert record["File:ImageWidth"] == 320


def test_every_conventions_xmp_tag_is_found_by_each_xmp_reader(xmp_records):
    for name, record in xmp_records.items():
        missing = [tag for tag in XMP_TAGS if tag not in record]
        assert not missing, f"{name}: {missing}"
        assert not any(f"XMP:{a}" in record for a in ("Yaw", "Pitch", "Roll"))


def test_omega_phi_kappa_put_the_optical_axis_on_the_heading(exported_turn):
    rows = _frames(exported_turn)
    truth = exported_turn.truth.truth_at(_true_times(exported_turn, rows))
    crs = exported_turn.truth.crs
    with open(exported_turn.outdir / "pix4d_geolocation.csv", newline="") as handle:
        # PIX4Dmapper's file: a `#` comment line, then image,X,Y,Z,omega,phi,kappa,accuracy_horz,accuracy_vert.
        names = ["imagename", "X", "Y", "Z", "omega", "phi", "kappa", "accuracy_horz", "accuracy_vert"]
        pix4d = {r["imagename"]: r for r in csv.DictReader((line for line in handle if not line.startswith("#")),
                                                           fieldnames=names)}
    for row, heading_true, R_true in zip(rows, truth.heading_true_deg, truth.cameras["front"].R_world_camera):
        p = pix4d[row["image"]]
        R = R_world_camera_from_opk(float(p["omega"]), float(p["phi"]), float(p["kappa"]))
        gamma = crs.meridian_convergence_deg(float(row["lat"]), float(row["lon"]))
        azimuth = optical_axis_azimuth_true(R, gamma)
        assert abs((azimuth - heading_true + 180.0) % 360.0 - 180.0) < 0.5
        # The boresight tilts the front camera 3 degrees down: the axis elevation follows.
        elevation = np.degrees(np.arcsin(R[2, 2]))
        assert abs(elevation - np.degrees(np.arcsin(R_true[2, 2]))) < 0.5
        assert abs(elevation + 3.0) < 0.5


def test_cli_reports_the_sync_budget_per_clip(exported_turn):
    lines = exported_turn.cli_output.strip().splitlines()
    assert lines[-1].startswith("exported 100 frames from 1 clip(s)")
    assert any("sync budget" in line and "front.mp4" in line for line in lines)


def test_spline_interpolation_option_through_the_cli(turn_drive, tmp_path):
    from cli.main import main

    truth, paths = turn_drive
    outdir = tmp_path / "spline"
    assert main(["export", str(paths.videos["front"]), "--trajectory", str(paths.trajectory_pos), "--rig",
                 str(paths.rig_json), "--interp", "spline", "-o", str(outdir)]) == 0
    with open(outdir / "frames.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    times = paths.frame_times_utc["front"][[int(r["frame_index"]) for r in rows]]
    C_true = truth.truth_at(times).cameras["front"].C_world
    C = np.array([[float(r["easting"]), float(r["northing"])] for r in rows])
    assert np.hypot(*(C - C_true[:, :2]).T).max() < 0.01
