"""XMP packet layout, OpenDroneMap's reading of geo.txt, and the EXIF/XMP writers on known values."""
from __future__ import annotations

import csv
import math
import struct
import xml.etree.ElementTree as ET

import numpy as np
import pyproj
import pytest

from core.export.tags import XMP_HEADER, FrameTags, exif_bytes, lens_tags, tag_jpeg, xmp_packet
from core.geo.rotations import R_CV_PATB, R_enu_true_from_grid, R_world_camera_from_opk
from exif_readers import READERS, gps_utc, original_utc, read_records

# The session's rendered drive is shared: keep these tests on one xdist worker.
pytestmark = pytest.mark.xdist_group("export")

RDF = "{http://www.w3.org/1999/02/22-rdf-syntax-ns#}"
CAMERA = "{http://pix4d.com/camera/1.0}"


def _app1_segments(jpeg: bytes) -> list[bytes]:
    assert jpeg[:2] == b"\xff\xd8"
    segments, pos = [], 2
    while jpeg[pos] == 0xFF and jpeg[pos + 1] != 0xDA:
        marker = jpeg[pos + 1]
        length = struct.unpack(">H", jpeg[pos + 2:pos + 4])[0]
        if marker == 0xE1:
            segments.append(jpeg[pos + 4:pos + 2 + length])
        pos += 2 + length
    return segments


def test_first_rdf_description_carries_the_camera_attributes(exported_turn, xmp_records):
    name = sorted(xmp_records)[10]
    jpeg = (exported_turn.outdir / name).read_bytes()
    segments = _app1_segments(jpeg)
    assert segments[0].startswith(b"Exif\x00\x00")
    xmp = [s for s in segments if s.startswith(XMP_HEADER)]
    assert len(xmp) == 1
    packet = xmp[0][len(XMP_HEADER):]
    assert b"<x:xmpmeta" in packet  # what OpenSfM / ODM search for
    root = ET.fromstring(packet.decode("utf-8").split("?>", 1)[1].rsplit("<?xpacket", 1)[0])
    first = root.find(f"{RDF}RDF").find(f"{RDF}Description")
    record = xmp_records[name]
    for attribute in ("GPSXYAccuracy", "GPSZAccuracy"):
        assert f"{CAMERA}{attribute}" in first.attrib
        assert float(first.attrib[f"{CAMERA}{attribute}"]) == record[f"XMP:{attribute}"]
    # By default no angles where OpenSfM and ODM misread them (tests/export/test_sfm_readers.py has the option).
    assert not any(f"{CAMERA}{a}" in first.attrib for a in ("Yaw", "Pitch", "Roll"))


def _odm_geo_entries(path):
    """OpenDroneMap's opendm/geo.py GeoFile reading, re-implemented: CRS line, `#` lines skipped, then
    x y z [yaw pitch roll [horizontal vertical]] (angles only with 7 fields or more, accuracies with 9)."""
    lines = [line.strip() for line in path.read_text().replace("\ufeff", "").strip().split("\n")]
    srs = pyproj.CRS.from_user_input(lines[0])
    to_lonlat = pyproj.Transformer.from_crs(srs, "EPSG:4326", always_xy=True)
    entries = {}
    for line in lines[1:]:
        if not line or line[0] == "#":
            continue
        parts = line.split()
        assert len(parts) >= 3
        x, y = float(parts[1]), float(parts[2])
        z = float(parts[3]) if len(parts) >= 4 else None
        lon, lat = to_lonlat.transform(x, y)
        yaw = pitch = roll = horizontal = vertical = None
        if len(parts) >= 7:
            yaw, pitch, roll = (float(p) for p in parts[4:7])
        if len(parts) >= 9:
            horizontal, vertical = (float(p) for p in parts[7:9])
        entries[parts[0]] = (lat, lon, z, yaw, pitch, roll, horizontal, vertical)
    return entries


def test_geo_txt_reads_in_opendronemap_as_our_position_without_angles(exported_turn):
    text = (exported_turn.outdir / "geo.txt").read_text().splitlines()
    assert text[0] == "EPSG:32617" and text[1].startswith("#") and "EGM96 height (EPSG:5773)" in text[1]
    entries = _odm_geo_entries(exported_turn.outdir / "geo.txt")
    with open(exported_turn.outdir / "frames.csv", newline="") as handle:
        rows = {r["image"]: r for r in csv.DictReader(handle)}
    assert set(entries) == set(rows)
    for name, (lat, lon, z, yaw, pitch, roll, horizontal, vertical) in entries.items():
        row = rows[name]
        assert abs(lat - float(row["lat"])) < 1e-8 and abs(lon - float(row["lon"])) < 1e-8
        assert abs(z - float(row["height_exported_m"])) < 1e-3
        # Columbus, Ohio: EGM96 N = -34.4 m, so the exported (orthometric) height is 34.4 m above the ellipsoidal.
        assert abs(float(row["height_exported_m"]) - float(row["height_m"]) - 34.40) < 0.02
        assert yaw is None and horizontal is None  # ODM derives no rotation from this file


def _odm_R_enu_camera(yaw, pitch, roll):
    """ODM's Photo.compute_opk rotation (camera PATB axes to local ENU, true north) from yaw/pitch/roll, with a
    local NED frame where ODM builds one from ECEF axes: what the angles mean (CONVENTIONS.md)."""
    y, p, r = (math.radians(v) for v in (yaw, pitch, roll))
    cnb = np.array([
        [math.cos(y) * math.cos(p), math.cos(y) * math.sin(p) * math.sin(r) - math.sin(y) * math.cos(r),
         math.cos(y) * math.sin(p) * math.cos(r) + math.sin(y) * math.sin(r)],
        [math.sin(y) * math.cos(p), math.sin(y) * math.sin(p) * math.sin(r) + math.cos(y) * math.cos(r),
         math.sin(y) * math.sin(p) * math.cos(r) - math.cos(y) * math.sin(r)],
        [-math.sin(p), math.cos(p) * math.sin(r), math.cos(p) * math.cos(r)]])
    cbb = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]])
    cen = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]]).T  # north, east, down as ENU columns
    return cen @ cnb @ cbb


def test_frames_csv_angles_are_our_pose_in_the_local_frame(exported_turn):
    with open(exported_turn.outdir / "frames.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    crs = exported_turn.truth.crs
    for row in rows:
        # The yaw/pitch/roll rotation (true ENU) is ours (grid ENU) turned by the meridian convergence.
        R_world_patb = R_world_camera_from_opk(float(row["omega_deg"]), float(row["phi_deg"]),
                                           float(row["kappa_deg"])) @ R_CV_PATB
        gamma = crs.meridian_convergence_deg(float(row["lat"]), float(row["lon"]))
        expected = R_enu_true_from_grid(gamma) @ R_world_patb
        got = _odm_R_enu_camera(float(row["yaw_deg"]), float(row["pitch_deg"]), float(row["roll_deg"]))
        assert np.abs(got - expected).max() < 1e-5
        assert abs(float(row["pitch_deg"]) - 87.0) < 0.5  # level camera, boresight 3 deg down


def _tags(**overrides):
    base = dict(utc_s=1718206200.9996, lat=-33.5, lon=151.25, altitude_m=-12.3456, img_direction_true_deg=359.9996,
                sigma_h_m=0.0123, sigma_v_m=float("nan"), yaw_deg=20.0, pitch_deg=90.0, roll_deg=0.0,
                image_size=(640, 480), make="Tesla", model="front", lens=lens_tags(500.0, 500.0, (640, 480)),
                differential=True)
    base.update(overrides)
    return FrameTags(**base)


@pytest.mark.parametrize("reader", READERS)
def test_exif_writer_rounds_and_signs_like_a_reader_expects(tmp_path, reader):
    import datetime as dt

    import cv2

    ok, jpeg = cv2.imencode(".jpg", np.zeros((480, 640, 3), np.uint8))
    tags = _tags()
    path = tmp_path / "t.jpg"
    path.write_bytes(tag_jpeg(jpeg.tobytes(), exif_bytes(tags), xmp_packet(tags)))
    record = read_records([path], reader)[path.name]
    assert record["EXIF:GPSLatitudeRef"] == "S" and abs(record["EXIF:GPSLatitude"] - 33.5) < 1e-9
    assert record["EXIF:GPSLongitudeRef"] == "E" and abs(record["EXIF:GPSLongitude"] - 151.25) < 1e-9
    assert record["EXIF:GPSAltitudeRef"] == 1 and abs(record["EXIF:GPSAltitude"] - 12.346) < 1e-9
    # 0.9996 s rounds up to the next whole second: the carry reaches the seconds field.
    expected = dt.datetime(2024, 6, 12, 15, 30, 1, tzinfo=dt.timezone.utc)
    assert gps_utc(record) == expected and original_utc(record) == expected
    assert original_utc(record, "EXIF:SubSecTime", "EXIF:OffsetTime") == expected
    # fx = 500 px on a 640 px wide image: 500 * 36 / 640 = 28.125 mm on a 36 mm sensor, and no rounded 35 mm tag.
    assert "EXIF:FocalLengthIn35mmFormat" not in record
    assert abs(record["EXIF:FocalLength"] - 28.125) < 1e-3
    assert record["EXIF:FocalPlaneResolutionUnit"] == 3
    assert abs(record["EXIF:FocalLength"] * record["EXIF:FocalPlaneXResolution"] / 10 - 500.0) < 1e-3
    assert record["EXIF:SubSecTime"] == record["EXIF:SubSecTimeOriginal"] == "000"  # ints with -n: see readers
    assert record["EXIF:OffsetTime"] == record["EXIF:OffsetTimeOriginal"] == "+00:00"
    assert "XMP:GPSZAccuracy" not in record  # unknown vertical sigma: no tag rather than a made-up one


def _comment_then_rows(path):
    lines = path.read_text().splitlines()
    assert lines[0].startswith("#") and "CRS EPSG:32617, heights EGM96 height (EPSG:5773)" in lines[0]
    comments = [line for line in lines if line.startswith("#")]
    return comments, {parts[0]: parts for parts in csv.reader(line for line in lines if not line.startswith("#"))}


def test_pix4d_metashape_and_colmap_sidecars_agree_with_frames_csv(exported_turn):
    out = exported_turn.outdir
    with open(out / "frames.csv", newline="") as handle:
        rows = {r["image"]: r for r in csv.DictReader(handle)}
    _, matic = _comment_then_rows(out / "pix4dmatic_geolocation.csv")
    comments, mapper = _comment_then_rows(out / "pix4d_geolocation.csv")
    assert len(comments) == 1  # PIX4Dmatic and PIX4Dmapper: one `#` comment line, no header row
    comments, metashape = _comment_then_rows(out / "metashape_reference.csv")
    assert comments[1] == "#label,easting,northing,altitude,omega,phi,kappa,sx,sy,sz"
    colmap = {parts[0]: parts[1:] for parts in
              (line.split() for line in (out / "colmap_ref_images.txt").read_text().splitlines()
               if not line.startswith("#"))}
    assert set(rows) == set(matic) == set(mapper) == set(metashape) == set(colmap) and len(rows) == 100
    for name, row in rows.items():
        for value in (matic[name][1], mapper[name][1], metashape[name][1], colmap[name][0]):
            assert abs(float(value) - float(row["easting"])) < 1e-3
        for value in (matic[name][3], mapper[name][3], metashape[name][3], colmap[name][2]):
            assert abs(float(value) - float(row["height_exported_m"])) < 1e-3
        assert abs(float(matic[name][4]) - float(row["yaw_deg"])) < 1e-5
        assert abs(float(matic[name][5]) - float(row["pitch_deg"])) < 1e-5
        assert abs(float(mapper[name][6]) - float(row["kappa_deg"])) < 1e-5
        assert abs(float(metashape[name][4]) - float(row["omega_deg"])) < 1e-5
        assert abs(float(metashape[name][7]) * np.sqrt(2) - float(row["sigma_h_m"])) < 1e-3
        assert abs(float(mapper[name][7]) - float(row["sigma_h_m"])) < 1e-4
