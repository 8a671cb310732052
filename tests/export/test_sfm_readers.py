"""SfM programs read Georig's exports right (issue 14): position, height in the stated datum, time, fx, rotation
and accuracy, as each reader derives them, on the 20 s turn drive and on a TeslaCam front+back export.

Readers: exiv2 (pyexiv2), exifread, COLMAP's own EXIF code (pycolmap's Bitmap), exiftool -validate where it is
installed, and small faithful re-implementations of the OpenSfM and OpenDroneMap functions that decide these
numbers; each names its upstream file and function. They are written from the upstream source, not from
Georig's writer, and use exifread as upstream does.
"""
from __future__ import annotations

import csv
import datetime as dt
import json
import math
import shutil
import subprocess
import xml.parsers.expat
from dataclasses import dataclass
from pathlib import Path

import exifread
import numpy as np
import pytest

from core.export import export_frames
from core.geo.crs import ProjectedCRS
from core.geo.rotations import R_CV_PATB, R_enu_true_from_grid, R_world_camera_from_opk
from core.rig import Rig
from core.timing.utc import iso_utc_ms

# The session's rendered drives are shared: keep these tests on one xdist worker.
pytestmark = pytest.mark.xdist_group("export")

WGS84_A, WGS84_B = 6378137.0, 6356752.314245
FX_TOLERANCE = 0.002   # the issue: every reader derives the calibrated fx within 0.2 %


# --- XMP as OpenSfM and ODM read it ---------------------------------------------------------------------------
def _xmltodict(text: str) -> dict:
    """What `xmltodict.parse` returns for a document (expat without namespace processing, so keys are the
    qualified names as written: '@Camera:Yaw'), for the element/attribute shapes of an XMP packet."""
    root: dict = {}
    stack = [root]

    def start(name, attributes):
        node = {f"@{k}": v for k, v in attributes.items()}
        parent = stack[-1]
        if name in parent:
            parent[name] = parent[name] if isinstance(parent[name], list) else [parent[name]]
            parent[name].append(node)
        else:
            parent[name] = node
        stack.append(node)

    parser = xml.parsers.expat.ParserCreate()
    parser.StartElementHandler = start
    parser.EndElementHandler = lambda name: stack.pop()
    parser.Parse(text, True)
    return root


def upstream_get_xmp(data: bytes) -> list[dict]:
    """opensfm/exif.py `get_xmp` (= opendm/photo.py `get_xmp`): the text from '<x:xmpmeta' to '</x:xmpmeta',
    parsed, its rdf:Description entries as a list."""
    start, end = data.find(b"<x:xmpmeta"), data.find(b"</x:xmpmeta")
    if not start < end:
        return []
    xdict = _xmltodict(data[start:end + 12].decode("utf8"))
    xdict = xdict.get("x:xmpmeta", {}).get("rdf:RDF", {}).get("rdf:Description", {})
    return xdict if isinstance(xdict, list) else [xdict]


def _frac(value) -> float:
    return float(value.num) / float(value.den)


def upstream_focal_ratio(tags, width: int, default: float) -> float:
    """FocalLength / sensor width as opensfm/exif.py `extract_sensor_width` + `compute_focal` and
    opendm/photo.py `extract_focal` compute it (the same code): FocalLengthIn35mmFilm / 36 when present, else
    FocalLength / (width / FocalPlaneXResolution x mm per unit); `default` without either (0 / 0.85)."""
    sensor_width = None
    if "EXIF FocalPlaneResolutionUnit" in tags and "EXIF FocalPlaneXResolution" in tags:
        mm_per_unit = {2: 25.4, 3: 10, 4: 1, 5: 0.001}.get(int(tags["EXIF FocalPlaneResolutionUnit"].values[0]))
        sensor_width = width * (1 / _frac(tags["EXIF FocalPlaneXResolution"].values[0])) * mm_per_unit
    focal_35 = float(tags["EXIF FocalLengthIn35mmFilm"].values[0]) if "EXIF FocalLengthIn35mmFilm" in tags else None
    focal = _frac(tags["EXIF FocalLength"].values[0]) if "EXIF FocalLength" in tags else None
    if focal_35 is not None and focal_35 > 0:
        return focal_35 / 36.0
    return focal / sensor_width if sensor_width and focal else default


def opensfm_ecef_from_lla(lat, lon, alt):
    """opensfm/geo.py `ecef_from_lla`."""
    a2, b2 = WGS84_A ** 2, WGS84_B ** 2
    lat, lon = np.radians(lat), np.radians(lon)
    L = 1.0 / np.sqrt(a2 * np.cos(lat) ** 2 + b2 * np.sin(lat) ** 2)
    return ((a2 * L + alt) * np.cos(lat) * np.cos(lon), (a2 * L + alt) * np.cos(lat) * np.sin(lon),
            (b2 * L + alt) * np.sin(lat))


def upstream_ypr_to_opk(yaw, pitch, roll, lat, lon, alt):
    """The yaw/pitch/roll to omega/phi/kappa of opensfm/exif.py `EXIF.extract_opk` and opendm/photo.py
    `ODM_Photo.compute_opk` (the same code): Baeumker's YPR matrix, the body-to-image swap, and a "north, east,
    down" frame whose north is an ECEF difference vector and whose down is the ECEF -Z axis."""
    y, p, r = np.radians([yaw, pitch, roll])
    cnb = np.array([[np.cos(y) * np.cos(p), np.cos(y) * np.sin(p) * np.sin(r) - np.sin(y) * np.cos(r),
                     np.cos(y) * np.sin(p) * np.cos(r) + np.sin(y) * np.sin(r)],
                    [np.sin(y) * np.cos(p), np.sin(y) * np.sin(p) * np.sin(r) + np.cos(y) * np.cos(r),
                     np.sin(y) * np.sin(p) * np.cos(r) - np.cos(y) * np.sin(r)],
                    [-np.sin(p), np.cos(p) * np.sin(r), np.cos(p) * np.cos(r)]])
    cbb = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]])
    delta = 1e-7
    xnp = np.array(opensfm_ecef_from_lla(lat + delta, lon, alt)) - np.array(opensfm_ecef_from_lla(lat - delta, lon,
                                                                                                   alt))
    xnp /= np.linalg.norm(xnp)
    znp = np.array([0, 0, -1]).T
    ynp = np.cross(znp, xnp)
    ceb = np.array([xnp, ynp, znp]).T.dot(cnb).dot(cbb)
    return (np.degrees(np.arctan2(-ceb[1][2], ceb[2][2])), np.degrees(np.arcsin(ceb[0][2])),
            np.degrees(np.arctan2(-ceb[0][1], ceb[0][0])))


# --- OpenSfM: opensfm/exif.py EXIF.extract_exif ---------------------------------------------------------------
def opensfm_extract_exif(path: Path) -> dict:
    """opensfm/exif.py `EXIF.extract_exif`: size, make/model, focal_ratio, gps (with dop), capture_time, opk,
    camera id; with `extract_metadata`'s exif_overrides applied when given."""
    data = path.read_bytes()
    with open(path, "rb") as handle:
        tags = exifread.process_file(handle, details=False)
    xmp = upstream_get_xmp(data)
    width, height = int(tags["EXIF ExifImageWidth"].values[0]), int(tags["EXIF ExifImageLength"].values[0])
    make = tags["EXIF LensMake"].values if "EXIF LensMake" in tags else tags["Image Make"].values
    model = tags["EXIF LensModel"].values if "EXIF LensModel" in tags else tags["Image Model"].values
    focal_ratio = upstream_focal_ratio(tags, width, 0.0)   # extract_focal
    # extract_geo
    reflat, reflon = tags["GPS GPSLatitudeRef"].values, tags["GPS GPSLongitudeRef"].values
    lat = (1 if reflat in "NE" else -1) * sum(_frac(v) / 60 ** i for i, v in enumerate(tags["GPS GPSLatitude"].values))
    lon = (1 if reflon in "NE" else -1) * sum(_frac(v) / 60 ** i for i, v in enumerate(tags["GPS GPSLongitude"].values))
    altitude = _frac(tags["GPS GPSAltitude"].values[0])
    if tags["GPS GPSAltitudeRef"].values[0] == 1:
        altitude = -altitude
    geo = {"latitude": lat, "longitude": lon, "altitude": min(1e4, altitude)}
    if "GPS GPSDOP" in tags:
        geo["dop"] = _frac(tags["GPS GPSDOP"].values[0])
    # extract_capture_time: the GPS stamps first
    stamp = tags["GPS GPSTimeStamp"].values
    text = "{0:s} {1:02d}:{2:02d}:{3:02f}".format(tags["GPS GPSDate"].values, int(_frac(stamp[0])),
                                                  int(_frac(stamp[1])), _frac(stamp[2]))
    capture_time = (dt.datetime.strptime(text, "%Y:%m:%d %H:%M:%S.%f") - dt.datetime(1970, 1, 1)).total_seconds()
    opk = None
    if xmp and all(f"@Camera:{a}" in xmp[0] for a in ("Yaw", "Pitch", "Roll")):
        omega, phi, kappa = upstream_ypr_to_opk(*(float(xmp[0][f"@Camera:{a}"]) for a in ("Yaw", "Pitch", "Roll")),
                                                lat, lon, geo["altitude"])
        opk = {"omega": omega, "phi": phi, "kappa": kappa}
    camera_model = model.replace(make, "") if make != "unknown" else model
    camera = " ".join(["v2", make.strip(), camera_model.strip(), str(int(width)), str(int(height)), "brown",
                       str(float(focal_ratio))[:6]]).lower()
    return {"width": width, "height": height, "focal_ratio": focal_ratio, "gps": geo,
            "capture_time": capture_time, "opk": opk, "camera": camera}


# --- ODM: opendm/photo.py ODM_Photo ----------------------------------------------------------------------------
@dataclass
class OdmPhoto:
    latitude: float
    longitude: float
    altitude: float
    utc_time_s: float | None
    focal_ratio: float
    gps_xy_stddev: float | None
    gps_z_stddev: float | None
    opk: tuple | None
    camera_id: str

    def get_gps_dop(self):
        """`ODM_Photo.get_gps_dop`: max of the two figures; None (ODM then uses 10 m) without any."""
        values = [v for v in (self.gps_xy_stddev, self.gps_z_stddev) if v is not None]
        return max(values) if values and max(values) > 0 else None


def odm_photo(path: Path, geo_entry: tuple | None = None) -> OdmPhoto:
    """opendm/photo.py `ODM_Photo.parse_exif_values` (+ `update_with_geo_entry` for a geo.txt line, as
    opendm/types.py applies it after parsing): position, utc_time, focal_ratio, accuracies, compute_opk."""
    with open(path, "rb") as handle:
        tags = exifread.process_file(handle, details=True, extract_thumbnail=False)
    xtags = upstream_get_xmp(path.read_bytes())
    make, model = tags["Image Make"].values.strip(), tags["Image Model"].values.strip()
    altitude = _frac(tags["GPS GPSAltitude"].values[0])
    if int(tags["GPS GPSAltitudeRef"].values[0]) > 0:
        altitude *= -1
    lat = (-1 if tags["GPS GPSLatitudeRef"].values[0] in "SWsw" else 1) * sum(
        _frac(v) / 60 ** i for i, v in enumerate(tags["GPS GPSLatitude"].values))
    lon = (-1 if tags["GPS GPSLongitudeRef"].values[0] in "SWsw" else 1) * sum(
        _frac(v) / 60 ** i for i, v in enumerate(tags["GPS GPSLongitude"].values))
    utc = None
    if "EXIF DateTimeOriginal" in tags:
        utc_time = dt.datetime.strptime(tags["EXIF DateTimeOriginal"].values, "%Y:%m:%d %H:%M:%S")
        subsec = int(tags["EXIF SubSecTime"].values) if "EXIF SubSecTime" in tags else 0   # int_value
        utc_time += dt.timedelta(milliseconds=float("0.{}".format(int(subsec))) * 1e3)
        utc = (utc_time.replace(tzinfo=dt.timezone.utc) - dt.datetime(1970, 1, 1, tzinfo=dt.timezone.utc)).total_seconds()
    xy = z = yaw = pitch = roll = None
    for x in xtags:
        xy = float(x["@Camera:GPSXYAccuracy"]) if "@Camera:GPSXYAccuracy" in x else xy
        z = float(x["@Camera:GPSZAccuracy"]) if "@Camera:GPSZAccuracy" in x else z
        xy, z = (None if xy is None else xy * 2.0), (None if z is None else z * 2.0)   # "over-estimation"
        yaw = float(x["@Camera:Yaw"]) if "@Camera:Yaw" in x else yaw
        pitch = float(x["@Camera:Pitch"]) if "@Camera:Pitch" in x else pitch
        roll = float(x["@Camera:Roll"]) if "@Camera:Roll" in x else roll
    width = int(tags["EXIF ExifImageWidth"].values[0])
    height = int(tags["EXIF ExifImageLength"].values[0])
    focal_ratio = upstream_focal_ratio(tags, width, 0.85)   # extract_focal
    if geo_entry is not None:   # update_with_geo_entry
        lat, lon, altitude, g_yaw, g_pitch, g_roll, xy, z = geo_entry
        if None not in (g_yaw, g_pitch, g_roll):
            yaw, pitch, roll = g_yaw, g_pitch, g_roll
    opk = upstream_ypr_to_opk(yaw, pitch, roll, lat, lon, altitude) if None not in (yaw, pitch, roll) else None
    model_part = model.replace(make, "") if make != "unknown" else model
    camera_id = " ".join(["v2", make.strip(), model_part.strip(), str(int(width)), str(int(height)), "brown",
                          str(float(focal_ratio))[:6]]).lower()
    return OdmPhoto(lat, lon, altitude, utc, focal_ratio, xy, z, opk, camera_id)


def odm_geo_entries(path: Path) -> dict[str, tuple]:
    """opendm/geo.py `GeoFile`: CRS line, '#' lines skipped, x y [z [yaw pitch roll [horizontal vertical]]],
    coordinates transformed to WGS84 (opendm/location.py transform3: a 2D target CRS leaves z as it is)."""
    import pyproj

    lines = [line.strip() for line in path.read_text().strip().split("\n")]
    to_lonlat = pyproj.Transformer.from_crs(pyproj.CRS.from_user_input(lines[0]), "EPSG:4326", always_xy=True)
    entries = {}
    for line in lines[1:]:
        if line == "" or line[0] == "#":
            continue
        parts = line.split()
        lon, lat = to_lonlat.transform(float(parts[1]), float(parts[2]))
        z = float(parts[3]) if len(parts) >= 4 else None
        yaw, pitch, roll = [float(p) for p in parts[4:7]] if len(parts) >= 7 else (None, None, None)
        horizontal, vertical = [float(p) for p in parts[7:9]] if len(parts) >= 9 else (None, None)
        entries[parts[0]] = (lat, lon, z, yaw, pitch, roll, horizontal, vertical)
    return entries


# --- fixtures -------------------------------------------------------------------------------------------------
def _rows(outdir: Path) -> dict[str, dict]:
    with open(outdir / "frames.csv", newline="") as handle:
        return {r["image"]: r for r in csv.DictReader(handle)}


def _calibrated_fx(rig: Rig, camera: str, width: int) -> float:
    """fx of the rig's calibration at the exported image width (the calibration may be for another size)."""
    model = rig.camera(camera).camera_model()
    return model.fx * width / model.image_size[0]


@pytest.fixture(scope="session")
def teslacam_export(teslacam_folder, tmp_path_factory):
    truth, folder, parts = teslacam_folder
    rig = Rig.load(parts[0].rig_json)
    outdir = tmp_path_factory.mktemp("tesla_sfm") / "out"
    export_frames([folder], truth.trajectory(), rig, outdir, fps=5)
    return rig, outdir


@pytest.fixture(scope="session")
def angles_export(turn_drive, tmp_path_factory):
    """2 s of the turn with --xmp-angles and ellipsoidal heights: the options' files."""
    truth, paths = turn_drive
    t0 = paths.frame_times_utc["front"][0]
    outdir = tmp_path_factory.mktemp("angles_sfm") / "out"
    export_frames([paths.videos["front"]], truth.trajectory(), Rig.load(paths.rig_json), outdir, fps=5,
                  start=iso_utc_ms(t0 + 9.0), end=iso_utc_ms(t0 + 11.0), vertical="ellipsoid", xmp_angles=True)
    return outdir


def _exports(exported_turn, teslacam_export):
    return [(Rig.load(exported_turn.paths.rig_json), exported_turn.outdir), teslacam_export]


# --- tests ----------------------------------------------------------------------------------------------------
def test_opensfm_reads_position_height_time_and_fx(exported_turn, teslacam_export):
    for rig, outdir in _exports(exported_turn, teslacam_export):
        for name, row in _rows(outdir).items():
            d = opensfm_extract_exif(outdir / name)
            assert abs(d["gps"]["latitude"] - float(row["lat"])) < 1e-8
            assert abs(d["gps"]["longitude"] - float(row["lon"])) < 1e-8
            assert abs(d["gps"]["altitude"] - float(row["height_exported_m"])) < 1e-3
            # Columbus, Ohio: above EGM96 (N = -34.40 m) is 34.4 m above the ellipsoid.
            assert abs(d["gps"]["altitude"] - float(row["height_m"]) - 34.40) < 0.02
            assert abs(d["capture_time"] - float(row["utc_s"])) < 0.0006
            fx = d["focal_ratio"] * max(d["width"], d["height"])  # OpenSfM's focal is relative to the long side
            assert abs(fx / _calibrated_fx(rig, row["camera"], d["width"]) - 1) < FX_TOLERANCE
            assert d["opk"] is None   # no angles to misread: OpenSfM solves the rotation from the images
            assert "dop" not in d["gps"]   # hence opensfm_exif_overrides.json (next test)


def test_opensfm_overrides_give_accuracy_and_the_calibrated_lens(exported_turn, teslacam_export):
    for rig, outdir in _exports(exported_turn, teslacam_export):
        overrides = json.loads((outdir / "opensfm_exif_overrides.json").read_text())
        cameras = json.loads((outdir / "opensfm_camera_models_overrides.json").read_text())
        assert cameras == json.loads((outdir / "odm_cameras.json").read_text())
        rows = _rows(outdir)
        assert set(overrides) == set(rows)
        seen = set()
        for name, row in rows.items():
            d = opensfm_extract_exif(outdir / name)
            d.update(overrides[name])   # opensfm/actions/extract_metadata.py: each key replaces the EXIF one
            sigma_h, sigma_v = float(row["sigma_h_m"]), float(row["sigma_v_m"])
            assert abs(d["gps"]["dop"] - math.sqrt((sigma_h ** 2 + sigma_v ** 2) / 3)) < 1e-9
            assert abs(d["gps"]["altitude"] - float(row["height_exported_m"])) < 1e-6
            camera = cameras[d["camera"]]   # the id OpenSfM and ODM derive from the JPEG's EXIF
            seen.add(d["camera"])
            model = rig.camera(row["camera"]).camera_model()
            scale = d["width"] / model.image_size[0]
            size = max(d["width"], d["height"])
            assert abs(camera["focal_x"] * size - model.fx * scale) < 1e-6
            assert abs(camera["c_x"] * size - 0.5 + d["width"] / 2 - model.cx * scale) < 1e-6
            assert camera["k1"] == pytest.approx(model.dist[0])
        assert len(seen) == len({r["camera"] for r in rows.values()})


def test_odm_reads_position_height_fx_accuracy_and_no_rotation(exported_turn, teslacam_export):
    for rig, outdir in _exports(exported_turn, teslacam_export):
        cameras = json.loads((outdir / "odm_cameras.json").read_text())
        for name, row in _rows(outdir).items():
            photo = odm_photo(outdir / name)
            assert abs(photo.latitude - float(row["lat"])) < 1e-8 and abs(photo.longitude - float(row["lon"])) < 1e-8
            assert abs(photo.altitude - float(row["height_exported_m"])) < 1e-3
            width = int(float(photo.camera_id.split()[-3]))
            fx = photo.focal_ratio * width
            assert abs(fx / _calibrated_fx(rig, row["camera"], width) - 1) < FX_TOLERANCE
            assert photo.camera_id in cameras
            assert photo.opk is None
            # ODM doubles the XMP accuracies and keeps the larger: the guide's --gps-accuracy undoes that.
            assert abs(photo.get_gps_dop() - 2 * max(float(row["sigma_h_m"]), float(row["sigma_v_m"]))) < 2e-4
        guide = (outdir / "IMPORT.md").read_text()
        median = np.median([max(float(r["sigma_h_m"]), float(r["sigma_v_m"])) for r in _rows(outdir).values()])
        assert f"--gps-accuracy {median:.3f}" in guide


def test_odm_time_is_exact_except_where_its_subsec_parse_drops_leading_zeros(exported_turn):
    """ODM reads DateTimeOriginal + SubSecTime; its `float('0.{}'.format(int(subsec)))` turns "045" into 0.45 s.
    Every frame whose millisecond is >= 100 is exact; the others are misread exactly as that parse predicts."""
    rows = _rows(exported_turn.outdir)
    exact = 0
    for name, row in rows.items():
        utc_s = float(row["utc_s"])
        ms = int(round(utc_s * 1000)) % 1000
        photo = odm_photo(exported_turn.outdir / name)
        if ms >= 100:
            assert abs(photo.utc_time_s - utc_s) < 0.0006
            exact += 1
        else:
            misread = math.floor(round(utc_s * 1000) / 1000) + (float(f"0.{ms}") if ms else 0.0)
            assert abs(photo.utc_time_s - misread) < 1e-6
    assert exact >= 0.8 * len(rows)


def test_colmap_reads_fx_and_position(exported_turn, teslacam_export):
    pycolmap = pytest.importorskip("pycolmap", reason="pycolmap (COLMAP's EXIF reading) is not installed")
    for rig, outdir in _exports(exported_turn, teslacam_export):
        for name, row in list(_rows(outdir).items())[::7]:
            bitmap = pycolmap.Bitmap.read(str(outdir / name), True)
            fx = bitmap.exif_focal_length()
            assert abs(fx / _calibrated_fx(rig, row["camera"], bitmap.width) - 1) < FX_TOLERANCE
            assert abs(bitmap.exif_latitude() - float(row["lat"])) < 1e-7
            assert abs(bitmap.exif_longitude() - float(row["lon"])) < 1e-7
            assert abs(bitmap.exif_altitude() - float(row["height_exported_m"])) < 0.01


def test_exiv2_and_exifread_read_a_valid_exif(exported_turn, teslacam_export, capfd):
    import pyexiv2

    pyexiv2.set_log_level(2)   # warnings, e.g. "Directory GPSInfo has an unexpected next pointer"
    for _, outdir in _exports(exported_turn, teslacam_export):
        for name, row in _rows(outdir).items():
            image = pyexiv2.Image(str(outdir / name))
            try:
                exif = image.read_exif()
            finally:
                image.close()
            ms = f"{int(round(float(row['utc_s']) * 1000)) % 1000:03d}"
            assert exif["Exif.Photo.SubSecTime"] == exif["Exif.Photo.SubSecTimeOriginal"] == ms
            assert exif["Exif.Photo.OffsetTime"] == exif["Exif.Photo.OffsetTimeOriginal"] == "+00:00"
            assert "Exif.Photo.FocalLengthIn35mmFilm" not in exif
            for key in ("Exif.Image.XResolution", "Exif.Image.YResolution", "Exif.Image.ResolutionUnit",
                        "Exif.Image.YCbCrPositioning", "Exif.Photo.ComponentsConfiguration",
                        "Exif.Photo.FlashpixVersion", "Exif.Photo.ColorSpace"):
                assert key in exif, key
            with open(outdir / name, "rb") as handle:
                tags = exifread.process_file(handle, details=False)
            assert "EXIF FocalLengthIn35mmFilm" not in tags and tags["EXIF SubSecTimeOriginal"].values == ms
    captured = capfd.readouterr()
    assert "[warn]" not in captured.out + captured.err and "[error]" not in captured.out + captured.err


@pytest.mark.skipif(shutil.which("exiftool") is None,
                    reason="exiftool is not installed (Debian: libimage-exiftool-perl); exiv2 covers the layout")
def test_exiftool_validate_is_clean(exported_turn, teslacam_export):
    for _, outdir in _exports(exported_turn, teslacam_export):
        out = subprocess.run(["exiftool", "-validate", "-warning", "-a", "-j", "-ext", "jpg", str(outdir)],
                             capture_output=True, text=True, check=True).stdout
        records = json.loads(out)
        assert records and all(r["Validate"] == "OK" and "Warning" not in r for r in records), records[0]


def _rotation_error_deg(row, omega, phi, kappa) -> float:
    """Angle between the rotation a reader derives (omega/phi/kappa in a local true-north ENU frame, Pix4D/PATB
    convention) and the true one (frames.csv's grid omega/phi/kappa turned by the meridian convergence)."""
    crs = ProjectedCRS(row["crs"])
    gamma = crs.meridian_convergence_deg(float(row["lat"]), float(row["lon"]))
    R_true = R_enu_true_from_grid(gamma) @ R_world_camera_from_opk(float(row["omega_deg"]), float(row["phi_deg"]),
                                                                float(row["kappa_deg"])) @ R_CV_PATB
    R_reader = R_world_camera_from_opk(omega, phi, kappa) @ R_CV_PATB
    cos = (np.trace(R_reader.T @ R_true) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def test_with_xmp_angles_opensfm_and_odm_derive_a_wrong_rotation(angles_export):
    """Why the angles stay out by default: with them, OpenSfM's and ODM's ECEF-based frame puts the rotation of a
    forward-looking camera tens of degrees off; the same formula with a local NED frame gives ours back."""
    rows = _rows(angles_export)
    geo = odm_geo_entries(angles_export / "geo.txt")
    errors = []
    for name, row in rows.items():
        d = opensfm_extract_exif(angles_export / name)
        errors.append(_rotation_error_deg(row, **d["opk"]))
        photo = odm_photo(angles_export / name, geo[name])
        assert abs(_rotation_error_deg(row, *photo.opk) - errors[-1]) < 1e-3   # same code, geo.txt positions
        # geo.txt accuracies are taken as given (not doubled), heights are ellipsoidal with this option
        assert abs(photo.get_gps_dop() - max(float(row["sigma_h_m"]), float(row["sigma_v_m"]))) < 2e-4
        assert abs(d["gps"]["altitude"] - float(row["height_m"])) < 1e-3
    assert min(errors) > 30.0, errors
    assert "--xmp-angles" in (angles_export / "IMPORT.md").read_text()


def test_import_guide_and_export_json_state_crs_datum_and_commands(exported_turn, teslacam_export):
    for _, outdir in _exports(exported_turn, teslacam_export):
        guide = (outdir / "IMPORT.md").read_text()
        for text in ("EPSG:32617", "EGM96 height (EPSG:5773)", "EPSG:32617+5773", "pix4dmatic_geolocation.csv",
                     "pix4d_geolocation.csv", "metashape_import.py", "exif_overrides.json",
                     "camera_models_overrides.json", "--cameras odm_cameras.json",
                     "colmap model_aligner --input_path sparse/0 --output_path sparse_georef --ref_images_path "
                     "colmap_ref_images.txt --ref_is_gps 0 --alignment_type custom --alignment_max_error"):
            assert text in guide, text
        for camera_id in json.loads((outdir / "opensfm_camera_models_overrides.json").read_text()):
            assert camera_id in guide
        document = json.loads((outdir / "export.json").read_text())
        assert document["vertical_datum"] == {"name": "egm96", "label": "EGM96 height (EPSG:5773)",
                                              "epsg": "EPSG:5773", "crs_compound": "EPSG:32617+5773"}
        script = (outdir / "metashape_import.py").read_text()
        assert "EGM96" in script and 'columns="nxyzabcXYZ"' in script and "skip_rows=2" in script
        compile(script, "metashape_import.py", "exec")


def test_a_time_early_in_its_second_reads_right_in_opensfm_and_as_odm_misreads_it(tmp_path):
    """12:30:00.045: the GPS stamps give OpenSfM the millisecond; ODM's SubSecTime parse gives 0.45 s (the
    import guide says so). The drives above happen to have no frame in the first 100 ms of a second."""
    import cv2

    from core.export.tags import FrameTags, exif_bytes, lens_tags, tag_jpeg, xmp_packet

    utc_s = 1718195400.045
    tags = FrameTags(utc_s=utc_s, lat=40.0, lon=-83.0, altitude_m=224.0, img_direction_true_deg=20.0,
                     sigma_h_m=0.02, sigma_v_m=0.04, yaw_deg=20.0, pitch_deg=87.0, roll_deg=0.0,
                     image_size=(320, 240), make="Georig", model="front", lens=lens_tags(275.0, 275.0, (320, 240)),
                     differential=True)
    ok, jpeg = cv2.imencode(".jpg", np.zeros((240, 320, 3), np.uint8))
    path = tmp_path / "early.jpg"
    path.write_bytes(tag_jpeg(jpeg.tobytes(), exif_bytes(tags), xmp_packet(tags)))
    assert abs(opensfm_extract_exif(path)["capture_time"] - utc_s) < 1e-6
    assert abs(odm_photo(path).utc_time_s - (math.floor(utc_s) + 0.45)) < 1e-6
