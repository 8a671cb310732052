"""The metadata written into every exported JPEG: EXIF (through exiv2) and the Pix4D XMP packet (CONVENTIONS.md).

EXIF carries the camera centre (WGS84 latitude/longitude; GPSAltitude in the export's vertical datum, EGM96 by
default), the UTC time to the millisecond (GPS date/time stamps, DateTimeOriginal + SubSecTime* + OffsetTime*
"+00:00"), the optical axis's true azimuth, the horizontal 1-sigma, and the focal length as FocalLength with exact
focal-plane resolutions, so that fx = FocalLength x FocalPlaneXResolution for every reader (no rounded 35 mm
equivalent: OpenSfM, ODM and COLMAP each turn it into another, wrong fx).

The EXIF block is written by exiv2 (pyexiv2, a maintained binding), not piexif: piexif lays values out at odd
offsets, lets values overlap their IFD and gives the Exif and GPS IFDs a next-IFD pointer, so `exiftool -validate`
warns and exiv2 reports "unexpected next pointer". exiv2 writes a valid layout and the tags a JPEG's EXIF
requires (XResolution, YResolution, ResolutionUnit, YCbCrPositioning, ComponentsConfiguration, FlashpixVersion,
ColorSpace are set here). It runs on a tiny constant JPEG and the block is lifted out of it (TIFF offsets are
relative to the block), so the frame's pixels are never re-parsed.

The XMP packet is built here as text and goes in its own APP1 segment after the EXIF one: exiv2 would rewrite
the Pix4D namespace as `http://pix4d.com/camera/1.0/` and reorder it. `Camera:GPSXYAccuracy/GPSZAccuracy` are
attributes of the first `rdf:Description`, where OpenSfM, OpenDroneMap and Pix4D look. `Camera:Yaw/Pitch/Roll`
are written only when asked (`FrameTags.include_angles`): OpenSfM (opensfm/exif.py `extract_opk`) and ODM
(opendm/photo.py `compute_opk`) turn them into omega/phi/kappa with a frame built from ECEF axes, 40-61 degrees
wrong for a forward-looking camera; without them they derive no rotation at all, and Pix4D and Metashape get the
angles from the sidecars (core/export/sidecars.py).
"""
from __future__ import annotations

import datetime as dt
import math
import struct
import threading
from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache

import pyexiv2

from core.errors import GeorigInputError

XMP_HEADER = b"http://ns.adobe.com/xap/1.0/\x00"
EXIF_HEADER = b"Exif\x00\x00"
PIX4D_CAMERA_NS = "http://pix4d.com/camera/1.0"
SOFTWARE = "Georig"
FOCAL_LENGTH_DENOMINATOR = 10000     # FocalLength in 1/10000 mm
FOCAL_PLANE_DENOMINATOR = 1000       # FocalPlaneX/YResolution in 1/1000 pixel per centimetre
FOCAL_PLANE_UNIT_CM = 3              # EXIF FocalPlaneResolutionUnit: 2 inch, 3 centimetre
_MAX_SEGMENT = 65533
EXIV2_LOCK = threading.Lock()       # one exiv2 call at a time (the encode pool runs 2 threads)


@dataclass(frozen=True)
class LensTags:
    """What EXIF says about the lens, as the exact rationals written: FocalLength (mm) and FocalPlaneX/Y
    resolution (pixels per centimetre). fx = focal_length * x_resolution / 10, fy likewise."""

    focal_length_mm: Fraction
    focal_plane_px_per_cm: tuple[Fraction, Fraction]

    @property
    def fx_px(self) -> float:
        return float(self.focal_length_mm * self.focal_plane_px_per_cm[0] / 10)

    @property
    def fy_px(self) -> float:
        return float(self.focal_length_mm * self.focal_plane_px_per_cm[1] / 10)


def lens_tags(fx_px: float, fy_px: float, image_size: tuple[int, int], sensor_width_mm: float | None = None):
    """EXIF lens tags from a calibration (fx, fy in pixels; image (width, height)).

    The physical pixel pitch of a car camera is rarely known; without `sensor_width_mm` the sensor is taken as
    36 mm along the image's longer side, so FocalLength is the 35 mm-equivalent focal length (unrounded).
    FocalPlaneXResolution is chosen so that FocalLength x resolution gives back fx to 1e-6: readers that compute
    a sensor width from it (OpenSfM, ODM: width / resolution) or pixels per mm (COLMAP) all derive fx.
    """
    long_side = max(image_size)
    width_mm = sensor_width_mm if sensor_width_mm else 36.0 * image_size[0] / long_side
    focal = Fraction(round(fx_px * width_mm / image_size[0] * FOCAL_LENGTH_DENOMINATOR), FOCAL_LENGTH_DENOMINATOR)
    x_res = Fraction(round(fx_px * 10 / float(focal) * FOCAL_PLANE_DENOMINATOR), FOCAL_PLANE_DENOMINATOR)
    y_res = Fraction(round(fy_px * 10 / float(focal) * FOCAL_PLANE_DENOMINATOR), FOCAL_PLANE_DENOMINATOR)
    return LensTags(focal, (x_res, y_res))


@dataclass(frozen=True)
class FrameTags:
    """Everything the tags of one JPEG need. Angles in degrees, lengths in metres, time UTC POSIX seconds."""

    utc_s: float
    lat: float
    lon: float
    altitude_m: float          # GPSAltitude: the camera centre's height in the export's vertical datum
    img_direction_true_deg: float
    sigma_h_m: float           # NaN when unknown
    sigma_v_m: float
    yaw_deg: float             # XMP Camera: angles (written only with include_angles)
    pitch_deg: float
    roll_deg: float
    image_size: tuple[int, int]
    make: str
    model: str
    lens: LensTags | None
    differential: bool
    include_angles: bool = False


def _ratio(value: Fraction) -> str:
    return f"{value.numerator}/{value.denominator}"


def _decimal(value: float, denominator: int) -> str:
    return f"{int(round(value * denominator))}/{denominator}"


def _dms(value_deg: float) -> str:
    """Degrees to EXIF degrees/minutes/seconds rationals; seconds to 1e-6 arcsec (30 um)."""
    total_micro_arcsec = int(round(abs(value_deg) * 3600.0 * 1_000_000))
    degrees, rest = divmod(total_micro_arcsec, 3600 * 1_000_000)
    minutes, micro = divmod(rest, 60 * 1_000_000)
    return f"{degrees}/1 {minutes}/1 {micro}/1000000"


def _split_utc_ms(utc_s: float) -> tuple[dt.datetime, int]:
    total_ms = int(round(utc_s * 1000.0))
    seconds, ms = divmod(total_ms, 1000)
    return dt.datetime.fromtimestamp(seconds, tz=dt.timezone.utc), ms


def exif_values(tags: FrameTags) -> dict[str, str]:
    """The EXIF tags of one frame as exiv2 keys and values (rationals as 'num/den')."""
    when, ms = _split_utc_ms(tags.utc_s)
    stamp = when.strftime("%Y:%m:%d %H:%M:%S")
    subsec = f"{ms:03d}"
    values = {
        "Exif.Image.Make": tags.make, "Exif.Image.Model": tags.model, "Exif.Image.Software": SOFTWARE,
        "Exif.Image.DateTime": stamp, "Exif.Image.XResolution": "72/1", "Exif.Image.YResolution": "72/1",
        "Exif.Image.ResolutionUnit": "2", "Exif.Image.YCbCrPositioning": "1",
        "Exif.Photo.ExifVersion": "48 50 51 50",              # "0232"
        "Exif.Photo.ComponentsConfiguration": "1 2 3 0",      # Y Cb Cr
        "Exif.Photo.FlashpixVersion": "48 49 48 48",          # "0100"
        "Exif.Photo.ColorSpace": "1",                         # sRGB
        "Exif.Photo.DateTimeOriginal": stamp, "Exif.Photo.DateTimeDigitized": stamp,
        "Exif.Photo.SubSecTime": subsec, "Exif.Photo.SubSecTimeOriginal": subsec,
        "Exif.Photo.SubSecTimeDigitized": subsec, "Exif.Photo.OffsetTime": "+00:00",
        "Exif.Photo.OffsetTimeOriginal": "+00:00", "Exif.Photo.OffsetTimeDigitized": "+00:00",
        "Exif.Photo.PixelXDimension": str(int(tags.image_size[0])),
        "Exif.Photo.PixelYDimension": str(int(tags.image_size[1])),
        "Exif.GPSInfo.GPSVersionID": "2 3 0 0",
        "Exif.GPSInfo.GPSLatitudeRef": "N" if tags.lat >= 0 else "S", "Exif.GPSInfo.GPSLatitude": _dms(tags.lat),
        "Exif.GPSInfo.GPSLongitudeRef": "E" if tags.lon >= 0 else "W", "Exif.GPSInfo.GPSLongitude": _dms(tags.lon),
        "Exif.GPSInfo.GPSAltitudeRef": "0" if tags.altitude_m >= 0 else "1",
        "Exif.GPSInfo.GPSAltitude": _decimal(abs(tags.altitude_m), 1000),
        "Exif.GPSInfo.GPSTimeStamp": f"{when.hour}/1 {when.minute}/1 {when.second * 1000 + ms}/1000",
        "Exif.GPSInfo.GPSDateStamp": when.strftime("%Y:%m:%d"),
        "Exif.GPSInfo.GPSImgDirectionRef": "T",
        "Exif.GPSInfo.GPSImgDirection": _decimal(tags.img_direction_true_deg % 360.0, 1000),
        "Exif.GPSInfo.GPSMapDatum": "WGS-84", "Exif.GPSInfo.GPSMeasureMode": "3",
        "Exif.GPSInfo.GPSDifferential": "1" if tags.differential else "0",
    }
    if tags.lens is not None:
        values["Exif.Photo.FocalLength"] = _ratio(tags.lens.focal_length_mm)
        values["Exif.Photo.FocalPlaneXResolution"] = _ratio(tags.lens.focal_plane_px_per_cm[0])
        values["Exif.Photo.FocalPlaneYResolution"] = _ratio(tags.lens.focal_plane_px_per_cm[1])
        values["Exif.Photo.FocalPlaneResolutionUnit"] = str(FOCAL_PLANE_UNIT_CM)
    if math.isfinite(tags.sigma_h_m):
        values["Exif.GPSInfo.GPSHPositioningError"] = _decimal(tags.sigma_h_m, 10000)
    return values


@lru_cache(maxsize=1)
def template_jpeg() -> bytes:
    """An 8x8 grey baseline JPEG without APP segments: what exiv2 writes the EXIF block into."""
    import cv2
    import numpy as np

    ok, encoded = cv2.imencode(".jpg", np.full((8, 8), 128, np.uint8))
    return strip_app_segments(encoded.tobytes())


def exif_bytes(tags: FrameTags) -> bytes:
    """The EXIF block (`Exif\\0\\0` + TIFF) of one frame, laid out by exiv2."""
    with EXIV2_LOCK:
        image = pyexiv2.ImageData(template_jpeg())
        try:
            image.modify_exif(exif_values(tags))
            written = image.get_bytes()
        finally:
            image.close()
    for marker, payload in jpeg_segments(written):
        if marker == 0xE1 and payload.startswith(EXIF_HEADER):
            return payload
    raise RuntimeError("exiv2 wrote no EXIF segment")


def _xmp_number(value: float) -> str:
    return f"{value:.6f}" if math.isfinite(value) else "0"


def xmp_packet(tags: FrameTags) -> bytes:
    """The XMP packet: Pix4D `Camera:` attributes on the first (and only) `rdf:Description`."""
    attributes = []
    if tags.include_angles:
        attributes += [f'Camera:Yaw="{_xmp_number(tags.yaw_deg)}"', f'Camera:Pitch="{_xmp_number(tags.pitch_deg)}"',
                       f'Camera:Roll="{_xmp_number(tags.roll_deg)}"']
    if math.isfinite(tags.sigma_h_m):
        attributes.append(f'Camera:GPSXYAccuracy="{tags.sigma_h_m:.4f}"')
    if math.isfinite(tags.sigma_v_m):
        attributes.append(f'Camera:GPSZAccuracy="{tags.sigma_v_m:.4f}"')
    body = "".join(f"\n    {a}" for a in attributes)
    text = ('<?xpacket begin="\ufeff" id="W5M0MpCehiHzreSzNTczkc9d"?>\n'
            '<x:xmpmeta xmlns:x="adobe:ns:meta/" x:xmptk="Georig">\n'
            ' <rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#">\n'
            f'  <rdf:Description rdf:about="" xmlns:Camera="{PIX4D_CAMERA_NS}"{body}/>\n'
            ' </rdf:RDF>\n'
            '</x:xmpmeta>\n'
            '<?xpacket end="w"?>')
    return text.encode("utf-8")


def jpeg_segments(jpeg: bytes):
    """(marker, payload) of the segments between SOI and SOS."""
    pos = 2
    while pos + 4 <= len(jpeg) and jpeg[pos] == 0xFF and jpeg[pos + 1] != 0xDA:
        length = struct.unpack(">H", jpeg[pos + 2:pos + 4])[0]
        yield jpeg[pos + 1], jpeg[pos + 4:pos + 2 + length]
        pos += 2 + length


def strip_app_segments(jpeg: bytes) -> bytes:
    """The JPEG without its leading APPn segments (OpenCV writes a JFIF APP0; EXIF files put APP1 first)."""
    if jpeg[:2] != b"\xff\xd8":
        raise ValueError("not a JPEG stream")
    pos = 2
    while jpeg[pos] == 0xFF and 0xE0 <= jpeg[pos + 1] <= 0xEF:
        pos += 2 + struct.unpack(">H", jpeg[pos + 2:pos + 4])[0]
    return b"\xff\xd8" + jpeg[pos:]


def app1_segment(payload: bytes) -> bytes:
    """An APP1 segment (marker and length) around `payload` (EXIF or XMP)."""
    if len(payload) > _MAX_SEGMENT:
        raise GeorigInputError(f"metadata segment too large ({len(payload)} bytes)")
    return b"\xff\xe1" + struct.pack(">H", len(payload) + 2) + payload


def tag_jpeg(jpeg: bytes, exif: bytes, xmp: bytes) -> bytes:
    """A JPEG with the EXIF then the XMP APP1 segments right after SOI (leading APPn segments are dropped)."""
    rest = strip_app_segments(jpeg)[2:]
    return b"\xff\xd8" + app1_segment(exif) + app1_segment(XMP_HEADER + xmp) + rest
