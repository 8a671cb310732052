"""Stills from real cameras (tests/data/camera_exif: piexif's test images, MIT): a Canon PowerShot G1 X Mark II, a
Panasonic DMC-L10, a Ricoh GR and a Sony DSC-RX1R, 80x80 with the cameras' own EXIF (maker notes, thumbnails; no
sub-seconds, no offset). Their capture times as exiftool reads them, the image data byte for byte after tagging,
the new tags read back by exifread and pyexiv2."""
from __future__ import annotations

import datetime as dt
import shutil
from zoneinfo import ZoneInfo

import cv2
import numpy as np
import pytest

from exif_readers import read_records

# DateTimeOriginal of each file as `exiftool -DateTimeOriginal` reads it (local time of the camera's clock)
CAPTURED = {"r_canon.jpg": "2013-12-17T14:04:24", "r_pana.jpg": "2007-09-15T13:15:57",
            "r_ricoh.jpg": "2013-03-29T10:06:41", "r_sony.jpg": "2013-04-13T10:22:18"}


@pytest.fixture
def camera_folder(real_data, tmp_path):
    folder = tmp_path / "front"
    shutil.copytree(real_data / "camera_exif", folder, ignore=shutil.ignore_patterns("*.txt"))
    return folder


def test_real_cameras_times_in_their_zone_and_in_capture_order(camera_folder):
    from core.export.stills import read_stills
    from core.timing.frame_times import ClipClock

    zone = ZoneInfo("Europe/Berlin")   # summer and winter times among the four
    sequence = read_stills(camera_folder, ClipClock("auto", "Europe/Berlin"), None)
    expected = sorted((dt.datetime.fromisoformat(text).replace(tzinfo=zone).timestamp(), name)
                      for name, text in CAPTURED.items())
    assert [image.path.name for image in sequence.images] == [name for _, name in expected]
    times = sequence.timing.start_utc + sequence.info.frame_times_s
    assert np.abs(times - [t for t, _ in expected]).max() < 1e-6
    assert (sequence.info.width, sequence.info.height) == (80, 80)
    assert sequence.timing.source == "exif" and sequence.timing.resolution_s == 1.0
    assert any("whole seconds" in w for w in sequence.timing.warnings)


def test_real_cameras_local_times_need_a_zone(camera_folder):
    from core.errors import GeorigInputError
    from core.export.stills import read_stills
    from core.timing.frame_times import ClipClock

    with pytest.raises(GeorigInputError) as error:
        read_stills(camera_folder, ClipClock("auto"), None)
    assert error.value.path == camera_folder / "r_canon.jpg" and "--tz" in error.value.message


@pytest.mark.parametrize("reader", ["pyexiv2", "exifread"])
def test_real_files_tagged_keep_their_image_data(camera_folder, tmp_path, reader):
    from core.export.stills import _tagged_copy
    from core.export.tags import FrameTags, strip_app_segments

    tags = FrameTags(utc_s=1718206200.137, lat=40.0011, lon=-83.0154, altitude_m=189.6, img_direction_true_deg=20.0,
                     sigma_h_m=0.02, sigma_v_m=0.04, yaw_deg=20.0, pitch_deg=90.0, roll_deg=0.0, image_size=(80, 80),
                     make="Georig", model="rig camera front", lens=None, differential=True)
    written = []
    for name in CAPTURED:
        source = (camera_folder / name).read_bytes()
        tagged = _tagged_copy(source, tags)
        assert strip_app_segments(tagged)[2:] == strip_app_segments(source)[2:]
        assert np.array_equal(cv2.imdecode(np.frombuffer(tagged, np.uint8), cv2.IMREAD_COLOR),
                              cv2.imdecode(np.frombuffer(source, np.uint8), cv2.IMREAD_COLOR))
        (tmp_path / name).write_bytes(tagged)
        written.append(tmp_path / name)
    for record in read_records(written, reader).values():
        assert record["EXIF:Make"] == "Georig" and abs(record["EXIF:GPSLatitude"] - 40.0011) < 1e-9
        assert record["EXIF:DateTimeOriginal"] == "2024:06:12 15:30:00" and record["EXIF:SubSecTimeOriginal"] == "137"
