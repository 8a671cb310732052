"""GPX (the real Garmin eTrex car track from gpxpy's test files, Apache-2.0) and plain CSV trajectories."""
import calendar
import re

import numpy as np
import pytest

from core.errors import GeorigInputError
from core.trajectory import Quality, read_trajectory
from core.trajectory.summary import write_trajectory_csv


def test_real_gpx_car_track(real_data):
    path = real_data / "gpx" / "around-visnjan-with-car.gpx"
    trajectory = read_trajectory(path)
    points = re.findall(r'<trkpt lat="([-\d.]+)" lon="([-\d.]+)"><ele>([-\d.]+)</ele><time>([^<]+)</time>',
                        path.read_text())
    assert len(trajectory) == len(points) == 104
    assert np.allclose(trajectory.lat, [float(p[0]) for p in points], atol=1e-12)
    assert np.allclose(trajectory.lon, [float(p[1]) for p in points], atol=1e-12)
    assert np.allclose(trajectory.height, [float(p[2]) for p in points], atol=1e-12)
    assert trajectory.t_utc[0] == calendar.timegm((2020, 12, 18, 6, 15, 50))
    assert trajectory.t_utc[-1] == calendar.timegm((2020, 12, 18, 6, 24, 24))
    assert trajectory.format == "gpx" and np.all(trajectory.quality == Quality.ESTIMATED)
    assert any("usually MSL" in w for w in trajectory.warnings)


GPX_10 = """<?xml version="1.0"?>
<gpx version="1.0" creator="test" xmlns="http://www.topografix.com/GPX/1/0">
<trk><trkseg>
<trkpt lat="48.1" lon="11.5"><ele>520.5</ele><time>2021-03-04T12:00:00.250+01:00</time><fix>dgps</fix></trkpt>
<trkpt lat="48.1001" lon="11.5001"><ele>521.0</ele><time>2021-03-04T11:00:01.250Z</time><fix>3d</fix></trkpt>
<trkpt lat="48.1002" lon="11.5002"><ele>521.5</ele><time>2021-03-04T11:00:02.250Z</time><fix>none</fix></trkpt>
<trkpt lat="48.1003" lon="11.5003"><ele>522.0</ele></trkpt>
</trkseg></trk></gpx>
"""


def test_gpx_10_with_offsets_fractions_fix_and_missing_time(tmp_path):
    path = tmp_path / "track.xml"  # the extension does not matter
    path.write_text(GPX_10)
    trajectory = read_trajectory(path)
    start = calendar.timegm((2021, 3, 4, 11, 0, 0)) + 0.25
    assert np.allclose(trajectory.t_utc, [start, start + 1.0])
    assert list(trajectory.quality) == [Quality.DGPS, Quality.SINGLE]
    assert any("no <time>" in w for w in trajectory.warnings)
    assert any("<fix>none</fix>" in w for w in trajectory.warnings)


def test_xml_that_is_not_gpx_and_broken_gpx(tmp_path):
    path = tmp_path / "other.gpx"
    path.write_text('<?xml version="1.0"?><kml><Placemark/></kml>')
    with pytest.raises(GeorigInputError, match="not GPX"):
        read_trajectory(path)
    path.write_text(GPX_10[:300])
    with pytest.raises(GeorigInputError, match="not well-formed") as error:
        read_trajectory(path)
    assert error.value.line is not None


def test_csv_round_trip(tmp_path, drive_2024):
    path = write_trajectory_csv(drive_2024, tmp_path / "out.csv")
    header = path.read_text().splitlines()[0]
    assert header == "utc,lat,lon,height_m,q,sigma_h_m,sigma_v_m"
    assert path.read_text().splitlines()[1].startswith("2024-06-01T12:00:00.200Z,")
    back = read_trajectory(path)
    assert np.max(np.abs(back.t_utc - drive_2024.t_utc)) < 1e-6
    assert np.max(np.abs(back.lat - drive_2024.lat)) < 1e-9
    assert np.max(np.abs(back.height - drive_2024.height)) < 1e-4
    assert np.array_equal(back.quality, drive_2024.quality)
    assert np.allclose(back.sigma_h, drive_2024.sigma_h, atol=1e-4)


def test_csv_semicolons_gpst_column_names_and_bad_rows(tmp_path):
    path = tmp_path / "track.txt"
    path.write_text("GPST;Latitude;Longitude;Height;Quality\n"
                    "2024-06-01T12:00:18.000;40.0;-83.0;250.0;fix\n"
                    "2024-06-01T12:00:19.000;40.0001;-83.0;abc;fix\n"
                    "2024-06-01T12:00:20.000;40.0002;-83.0;251.0;float\n")
    trajectory = read_trajectory(path)
    assert np.allclose(trajectory.t_utc, calendar.timegm((2024, 6, 1, 12, 0, 0)) + np.array([0.0, 2.0]))
    assert list(trajectory.quality) == [Quality.FIX, Quality.FLOAT]
    assert any("line 3:" in w for w in trajectory.warnings)


def test_csv_with_altitude_only_warns_about_msl(tmp_path):
    path = tmp_path / "track.csv"
    path.write_text("time,lat,lon,altitude\n1717243200.5,40.0,-83.0,250.0\n1717243201.5,40.00001,-83.0,250.1\n")
    trajectory = read_trajectory(path)
    assert trajectory.t_utc[0] == 1717243200.5 and np.isnan(trajectory.sigma_h[0])
    assert any("often MSL" in w for w in trajectory.warnings)


def test_gzip_and_utf16_files(tmp_path, drive_2024):
    import gzip

    from core.trajectory.writers import write_nmea
    plain = write_nmea(tmp_path / "log.nmea", drive_2024).read_bytes()
    (tmp_path / "log.nmea.gz").write_bytes(gzip.compress(plain))
    assert len(read_trajectory(tmp_path / "log.nmea.gz")) == len(drive_2024)
    text = write_trajectory_csv(drive_2024, tmp_path / "a.csv").read_text().replace(",", "\t")
    (tmp_path / "excel.txt").write_bytes(text.encode("utf-16"))  # with its BOM, as Excel writes it
    back = read_trajectory(tmp_path / "excel.txt")
    assert np.allclose(back.height, drive_2024.height, atol=1e-4)
    (tmp_path / "cut.gz").write_bytes(gzip.compress(plain)[:300])
    with pytest.raises(GeorigInputError, match="damaged gzip"):
        read_trajectory(tmp_path / "cut.gz")


def test_csv_with_separate_date_and_time_columns(tmp_path):
    path = tmp_path / "sheet.csv"
    path.write_text("date,time,lat,lon,height_m\n2024-06-01,12:00:00.5,40.0,-83.0,250.0\n"
                    "2024-06-01,12:00:01.5Z,40.0001,-83.0,250.5\n")
    with pytest.raises(GeorigInputError, match=r"sheet.csv:2: .*no time zone.*--gnss-time"):
        read_trajectory(path)  # a naive time in a column that names no scale is never guessed
    trajectory = read_trajectory(path, gnss_time="utc")  # the user's explicit choice
    assert np.allclose(trajectory.t_utc, calendar.timegm((2024, 6, 1, 12, 0, 0)) + np.array([0.5, 1.5]))


def test_a_csv_left_with_one_readable_row_is_refused_with_the_lines_skipped(tmp_path):
    """Text in a number column of one of two rows: one epoch would be left, from which nothing can be
    interpolated; said at once with the skipped line, not later as 'the trajectory does not cover the video'."""
    path = tmp_path / "track.csv"
    path.write_text("utc,lat,lon,height_m\n2024-06-01T12:00:00Z,40.0,-83.0,190.0\n"
                    "2024-06-01T12:00:01Z,forty,-83.0,190.1\n")
    with pytest.raises(GeorigInputError) as info:
        read_trajectory(path)
    message = str(info.value)
    assert "track.csv" in message and "only one usable epoch" in message and "line 3" in message
