"""The one frames.csv row type and the one Mark: what is written reads back, bad rows name their line."""
import math

import pytest

from core.errors import GeorigInputError
from core.records.frames_csv import FRAMES_CSV_COLUMNS, FrameRecord, read_frames_csv, write_frames_csv
from core.records.marks import Mark, read_marks, write_marks


def _record(k: int, **extra) -> FrameRecord:
    return FrameRecord(image=f"front_{k:06d}.jpg", camera="front", video="clip.mp4", frame_index=k,
                       video_time_s=k / 36.0, utc_s=1718206200.123456 + k / 36.0, lat=40.0011, lon=-83.0154,
                       height_m=221.25, easting=329500.1234, northing=4429500.5678, crs="EPSG:32617",
                       omega_deg=90.0, phi_deg=-21.296, kappa_deg=0.0, sigma_h_m=0.02, sigma_v_m=0.04, gnss_q=1,
                       time_source="mtime", time_offset_s=0.25, **extra)


def test_frames_csv_round_trip_keeps_microseconds_and_optional_columns(tmp_path):
    records = [_record(k) for k in range(3)]
    path = write_frames_csv(tmp_path, records)
    assert path.name == "frames.csv"
    header = path.read_text().splitlines()[0].split(",")
    assert tuple(header) == FRAMES_CSV_COLUMNS  # no optional column when no row fills it
    back = read_frames_csv(path)
    for a, b in zip(back, records, strict=True):  # every number (to 1e-9, utc_s to the microsecond) and text
        for name in FRAMES_CSV_COLUMNS:
            if name == "utc":
                assert abs(a.utc_s - b.utc_s) < 1e-6
            elif isinstance(getattr(b, name), float):
                assert getattr(a, name) == pytest.approx(getattr(b, name), abs=1e-9, nan_ok=True), name
            else:
                assert getattr(a, name) == getattr(b, name), name
    assert back[2].line == 4
    assert math.isnan(back[0].heading_deg)  # written empty, read as NaN
    with_sigmas = [_record(k, sigma_attitude_deg=0.03, sigma_time_s=0.002) for k in range(2)]
    header = write_frames_csv(tmp_path / "b.csv", with_sigmas).read_text().splitlines()[0].split(",")
    assert header[-2:] == ["sigma_attitude_deg", "sigma_time_s"]
    assert read_frames_csv(tmp_path / "b.csv")[1].sigma_time_s == pytest.approx(0.002)


def test_frames_csv_errors_name_the_line(tmp_path):
    path = tmp_path / "frames.csv"
    path.write_text("image,camera,utc\na.jpg,front,2026-05-01T14:03:07.200Z\na.jpg,front,2026-05-01T14:03:07.4Z\n")
    with pytest.raises(GeorigInputError, match=r"frames.csv:3: image 'a.jpg' is listed twice"):
        read_frames_csv(path)
    path.write_text("image,camera,utc\na.jpg,front,2026-05-01T14:03:07.200\n")
    with pytest.raises(GeorigInputError, match=r"frames.csv:2: .*no time zone"):
        read_frames_csv(path)
    path.write_text("image,camera\na.jpg,front\n")
    with pytest.raises(GeorigInputError, match=r"frames.csv:1: frames.csv lacks the column\(s\) utc"):
        read_frames_csv(path, required=("image", "camera", "utc"))


def test_one_mark_record_round_trip(tmp_path):
    marks = [Mark("a b.jpg", "G1", 10.5, 20.25), Mark("c.jpg", "G,2", 1.0, 2.0), Mark("a b.jpg", "G3", 3.0, 4.0)]
    back = read_marks(write_marks(tmp_path / "m.csv", marks))
    assert sorted(back, key=lambda m: (m.image, m.point_id)) == sorted(marks, key=lambda m: (m.image, m.point_id))
    assert [m.line for m in back] == [2, 3, 4]
