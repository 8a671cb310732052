"""Independent readers of the JPEG tags Georig writes, for the tests: exiftool where it is installed, and the
pip-installable exiv2 (pyexiv2) and exifread (what OpenSfM and OpenDroneMap use) everywhere.

Each reader gives one record per image in exiftool's `-n -G` naming (`EXIF:GPSLatitude`, `XMP:Yaw`, ...) with
numbers as numbers, so a test states its assertions once and runs them through every reader. Composite tags are
exiftool's own; tests read times through `gps_utc` and `original_utc`, which take any reader's record.
exifread does not parse XMP packets: `XMP_READERS` lists the readers that do.
"""
from __future__ import annotations

import datetime as dt
import json
import shutil
import subprocess
from fractions import Fraction
from pathlib import Path

import pytest

READERS = ("exiftool", "pyexiv2", "exifread")
XMP_READERS = ("exiftool", "pyexiv2")

# exiv2 key group -> exiftool group, and exiv2 / exifread tag names where they differ from exiftool's.
_EXIV2_GROUPS = {"Exif.Image": "EXIF", "Exif.Photo": "EXIF", "Exif.GPSInfo": "EXIF", "Exif.Iop": "EXIF",
                 "Xmp.Camera": "XMP"}
_RENAMES = {"PixelXDimension": "ExifImageWidth", "PixelYDimension": "ExifImageHeight",
            "ExifImageLength": "ExifImageHeight", "FocalLengthIn35mmFilm": "FocalLengthIn35mmFormat",
            "DateTimeDigitized": "CreateDate", "DateTime": "ModifyDate", "GPSDate": "GPSDateStamp",
            "Tag 0x001F": "GPSHPositioningError", "ExifVersion": "ExifVersion"}
_ASCII_TAGS = {"Make", "Model", "Software", "ModifyDate", "DateTimeOriginal", "CreateDate", "OffsetTime",
               "OffsetTimeOriginal", "OffsetTimeDigitized", "GPSLatitudeRef", "GPSLongitudeRef",
               "GPSImgDirectionRef", "GPSMapDatum", "GPSDateStamp", "GPSMeasureMode", "SubSecTime",
               "SubSecTimeOriginal", "SubSecTimeDigitized", "ExifVersion", "FlashpixVersion", "GPSVersionID",
               "ComponentsConfiguration", "ImageUniqueID", "LensModel", "LensMake", "BodySerialNumber"}


def skip_unless_available(reader: str) -> None:
    """Skip the calling test, with the reason, when `reader` cannot run on this machine."""
    if reader == "exiftool" and shutil.which("exiftool") is None:
        pytest.skip("exiftool is not installed here (Debian: libimage-exiftool-perl); pyexiv2 and exifread "
                    "cover the same tags")


def read_records(paths: list[Path], reader: str) -> dict[str, dict]:
    """Image file name -> record in exiftool `-n -G` naming, read by `reader` (one of READERS)."""
    skip_unless_available(reader)
    if reader == "exiftool":
        out = subprocess.run(["exiftool", "-n", "-j", "-G", *map(str, paths)], capture_output=True, text=True,
                             check=True).stdout
        return {Path(record["SourceFile"]).name: record for record in json.loads(out)}
    read = {"pyexiv2": _read_pyexiv2, "exifread": _read_exifread}[reader]
    return {Path(path).name: read(Path(path)) for path in paths}


def _number(values: list[Fraction | int]) -> float | list[float]:
    numbers = [float(v) for v in values]
    return numbers[0] if len(numbers) == 1 else numbers


def _finish(tags: dict[str, object], ascii_tags: dict[str, str]) -> dict:
    """Apply exiftool's -n conventions: degrees from d/m/s triples, "HH:MM:SS.ffffff" GPS time, ASCII tags
    stripped of their NUL padding (sub-seconds stay text: "030" is 30 ms, not 30)."""
    record: dict[str, object] = {}
    for name, value in ascii_tags.items():
        value = value.rstrip("\x00").strip()
        record[f"EXIF:{name}"] = value
    for name, value in tags.items():
        if name in ("GPSLatitude", "GPSLongitude") and isinstance(value, list):
            degrees, minutes, seconds = value
            value = degrees + minutes / 60.0 + seconds / 3600.0
        elif name == "GPSTimeStamp" and isinstance(value, list):
            hours, minutes, seconds = value
            value = f"{int(hours):02d}:{int(minutes):02d}:{seconds:09.6f}"
        elif isinstance(value, float) and value.is_integer() and name not in ("GPSAltitude", "FocalLength"):
            value = int(value)
        record[name if ":" in name else f"EXIF:{name}"] = value
    return record


def _read_pyexiv2(path: Path) -> dict:
    import pyexiv2

    with pyexiv2.Image(str(path)) as image:
        exif, xmp = image.read_exif(), image.read_xmp()
        width, height = image.get_pixel_width(), image.get_pixel_height()
    numbers: dict[str, object] = {"File:ImageWidth": width, "File:ImageHeight": height}
    ascii_tags: dict[str, str] = {}
    for key, text in {**exif, **xmp}.items():
        group, name = key.rsplit(".", 1)
        if group not in _EXIV2_GROUPS:
            continue
        name = _RENAMES.get(name, name)
        if group == "Xmp.Camera":
            numbers[f"XMP:{name}"] = float(text)
        elif name in _ASCII_TAGS:
            if name in ("ExifVersion", "FlashpixVersion") and all(p.isdigit() for p in text.split()):
                text = bytes(int(p) for p in text.split()).decode("ascii")
            ascii_tags[name] = text
        else:
            numbers[name] = _number([Fraction(part) for part in text.split()])
    return _finish(numbers, ascii_tags)


def _read_exifread(path: Path) -> dict:
    import exifread

    with open(path, "rb") as handle:
        tags = exifread.process_file(handle, details=False)
    numbers: dict[str, object] = {}
    ascii_tags: dict[str, str] = {}
    for key, tag in tags.items():
        if " " not in key:
            continue
        group, name = key.split(" ", 1)
        if group not in ("Image", "EXIF", "GPS"):
            continue
        name = _RENAMES.get(name, name)
        if isinstance(tag.values, str):
            ascii_tags[name] = tag.values
        elif name in ("ExifVersion", "FlashpixVersion"):
            ascii_tags[name] = bytes(tag.values).decode("ascii")
        elif isinstance(tag.values, list) and tag.values and all(
                isinstance(v, (int, Fraction)) or hasattr(v, "num") for v in tag.values):
            numbers[name] = _number([Fraction(v.num, v.den) if hasattr(v, "num") else v for v in tag.values])
    return _finish(numbers, ascii_tags)


def gps_utc(record: dict) -> dt.datetime:
    """UTC from GPSDateStamp + GPSTimeStamp (any reader)."""
    date = dt.datetime.strptime(record["EXIF:GPSDateStamp"], "%Y:%m:%d").replace(tzinfo=dt.timezone.utc)
    hours, minutes, seconds = record["EXIF:GPSTimeStamp"].split(":")
    return date + dt.timedelta(hours=int(hours), minutes=int(minutes), seconds=float(seconds))


def original_utc(record: dict, subsec_tag: str = "EXIF:SubSecTimeOriginal",
                 offset_tag: str = "EXIF:OffsetTimeOriginal") -> dt.datetime:
    """UTC from DateTimeOriginal + SubSecTimeOriginal + OffsetTimeOriginal (any reader)."""
    local = dt.datetime.strptime(record["EXIF:DateTimeOriginal"], "%Y:%m:%d %H:%M:%S")
    subsec = str(record[subsec_tag])
    offset = dt.datetime.strptime(record[offset_tag], "%z").tzinfo
    return (local + dt.timedelta(seconds=float("0." + subsec))).replace(tzinfo=offset).astimezone(dt.timezone.utc)
