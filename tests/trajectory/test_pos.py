"""RTKLIB / Emlid `.pos`: the real files (RTKLIB test data, BSD-2-Clause, see tests/data/README.md), the writer
round trip, the ECEF and comma variants, and broken files."""
import calendar
import math

import numpy as np
import pytest

from core.errors import GeorigInputError
from core.trajectory import Quality, read_trajectory
from core.trajectory.ecef import R_ecef_enu, ecef_from_geodetic
from core.trajectory.writers import write_rtklib_pos
from tests.trajectory.conftest import straight_drive


def test_kin_0759_llh_gpst_2005_is_13_s_ahead_of_utc(real_data):
    path = real_data / "rtklib" / "kin_0759_base3040_llh.pos"
    trajectory = read_trajectory(path)
    data_lines = [line for line in path.read_text().splitlines() if line and not line.startswith("%")]
    assert len(trajectory) == len(data_lines) == 115
    assert trajectory.time_scale == "GPST" and trajectory.format == "rtklib-pos-llh"
    # first line: 2005/04/02 00:00:00.000 GPST = 2005-04-01 23:59:47 UTC
    assert trajectory.t_utc[0] == calendar.timegm((2005, 4, 1, 23, 59, 47))
    assert trajectory.t_utc[-1] == calendar.timegm((2005, 4, 2, 0, 56, 47))
    assert trajectory.lat[0] == pytest.approx(35.160875019, abs=1e-12)
    assert trajectory.lon[0] == pytest.approx(139.613838551, abs=1e-12)
    assert trajectory.height[0] == pytest.approx(70.2724, abs=1e-9)
    assert np.all(trajectory.quality == Quality.FIX)
    assert trajectory.sigma_h[0] == pytest.approx(math.hypot(0.0058, 0.0044), abs=1e-9)
    assert trajectory.sigma_v[0] == pytest.approx(0.0136, abs=1e-9)
    assert trajectory.extra["sdeu"][0] == pytest.approx(-0.0047)  # signed cross term kept


def test_demo1_enu_baseline_is_placed_from_the_reference_position(real_data):
    path = real_data / "rtklib" / "demo1_ebay_csg_kinematic_enu.pos"
    trajectory = read_trajectory(path)
    lines = [line.split() for line in path.read_text().splitlines() if line and not line.startswith("%")]
    assert len(trajectory) == len(lines)
    q_in_file = np.array([int(words[5]) for words in lines])
    assert np.array_equal(np.sort(trajectory.quality), np.sort(q_in_file))
    assert {int(q) for q in trajectory.quality} == {1, 2}
    # ref pos 40.086179918 -105.206044414 1575.6355; first e/n/u -0.6970 0.1185 -2.5211 m. Independent check:
    # metres per degree from the WGS84 radii of curvature (good to far below 1 mm over 1 m).
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    lat0 = math.radians(40.086179918)
    w = math.sqrt(1 - e2 * math.sin(lat0) ** 2)
    m_per_deg_lat = math.radians(1) * a * (1 - e2) / w ** 3
    m_per_deg_lon = math.radians(1) * a / w * math.cos(lat0)
    assert (trajectory.lat[0] - 40.086179918) * m_per_deg_lat == pytest.approx(0.1185, abs=2e-4)
    assert (trajectory.lon[0] + 105.206044414) * m_per_deg_lon == pytest.approx(-0.6970, abs=2e-4)
    assert trajectory.height[0] == pytest.approx(1575.6355 - 2.5211, abs=2e-4)
    # the first line's sde 1.3662, sdn 1.5742, sdu 3.4640
    assert trajectory.sigma_h[0] == pytest.approx(math.hypot(1.3662, 1.5742), abs=1e-9)
    assert trajectory.sigma_v[0] == pytest.approx(3.4640, abs=1e-9)
    assert trajectory.t_utc[0] == calendar.timegm((2015, 12, 14, 17, 24, 57)) - 17  # GPST - UTC = 17 s in 2015


@pytest.mark.parametrize("scale, time_format", [("GPST", "ymdhms"), ("GPST", "gpsweek"), ("UTC", "ymdhms")])
def test_writer_round_trip_below_1_mm_and_1_ms(tmp_path, drive_2024, scale, time_format):
    path = write_rtklib_pos(tmp_path / "drive.pos", drive_2024, time_scale=scale, time_format=time_format)
    back = read_trajectory(path)
    assert back.time_scale == scale and len(back) == len(drive_2024)
    assert np.max(np.abs(back.t_utc - drive_2024.t_utc)) < 1e-3
    metres_per_degree = 111_320.0
    assert np.max(np.abs(back.lat - drive_2024.lat)) * metres_per_degree < 1e-3
    assert np.max(np.abs(back.lon - drive_2024.lon)) * metres_per_degree < 1e-3
    assert np.max(np.abs(back.height - drive_2024.height)) < 1e-3
    assert np.array_equal(back.quality, drive_2024.quality)
    assert np.max(np.abs(back.sigma_h - drive_2024.sigma_h)) < 1e-3
    assert np.max(np.abs(back.sigma_v - drive_2024.sigma_v)) < 1e-3


def test_gpst_file_times_are_18_s_ahead_in_2024(tmp_path, drive_2024):
    path = write_rtklib_pos(tmp_path / "drive.pos", drive_2024)
    first = next(line for line in path.read_text().splitlines() if not line.startswith("%"))
    assert first.startswith("2024/06/01 12:00:18.200")
    assert read_trajectory(path).t_utc[0] == pytest.approx(drive_2024.t_utc[0], abs=1e-6)


def test_comma_separated_pos(tmp_path, drive_2024):
    spaced = write_rtklib_pos(tmp_path / "spaced.pos", drive_2024).read_text().splitlines()
    # RTKLIB with a "," separator keeps date and time apart by a space: "2024/06/01 12:00:18.200,40.0...,..."
    comma = [line if line.startswith("%") else
             " ".join(line.split()[:2]) + "," + ",".join(line.split()[2:]) for line in spaced]
    assert "," in comma[-1] and comma[-1].count(" ") == 1
    path = tmp_path / "comma.pos"
    path.write_text("\n".join(comma) + "\n")
    back = read_trajectory(path)
    assert len(back) == len(drive_2024)
    assert np.max(np.abs(back.t_utc - drive_2024.t_utc)) < 1e-3
    assert np.max(np.abs(back.height - drive_2024.height)) < 1e-3


def test_ecef_variant_with_covariance_rotated_to_enu(tmp_path, drive_2024):
    x, y, z = ecef_from_geodetic(drive_2024.lat, drive_2024.lon, drive_2024.height)
    # a known ENU covariance: sde 0.03, sdn 0.04, sdu 0.05, no correlation, rotated into ECEF
    cov_enu = np.diag([0.03 ** 2, 0.04 ** 2, 0.05 ** 2])
    lines = ["% program   : RTKLIB ver.2.4.3", "% (x/y/z-ecef=WGS84,Q=1:fix,2:float,3:sbas,4:dgps,5:single,6:ppp)",
             "%  GPST                      x-ecef(m)      y-ecef(m)      z-ecef(m)   Q  ns   sdx(m)   sdy(m)   "
             "sdz(m)  sdxy(m)  sdyz(m)  sdzx(m) age(s)  ratio"]
    for i in range(5):
        R = R_ecef_enu(drive_2024.lat[i], drive_2024.lon[i])
        c = R @ cov_enu @ R.T

        def sq(v):
            return math.copysign(math.sqrt(abs(v)), v)
        lines.append(f"2024/06/01 12:00:{18.2 + 0.2 * i:06.3f} {x[i]:14.4f} {y[i]:14.4f} {z[i]:14.4f}   1  12 "
                     f"{sq(c[0, 0]):8.4f} {sq(c[1, 1]):8.4f} {sq(c[2, 2]):8.4f} {sq(c[0, 1]):8.4f} "
                     f"{sq(c[1, 2]):8.4f} {sq(c[2, 0]):8.4f}   0.00  999.9")
    path = tmp_path / "ecef.pos"
    path.write_text("\n".join(lines) + "\n")
    back = read_trajectory(path)
    assert back.format == "rtklib-pos-xyz" and len(back) == 5
    assert np.max(np.abs(back.lat - drive_2024.lat[:5])) * 111_320 < 1e-3
    assert np.max(np.abs(back.height - drive_2024.height[:5])) < 1e-3
    assert np.allclose(back.sigma_h, 0.05, atol=2e-3)  # hypot(0.03, 0.04), 4-decimal rounding of sqrt terms
    assert np.allclose(back.sigma_v, 0.05, atol=2e-3)
    assert np.max(np.abs(back.t_utc - drive_2024.t_utc[:5])) < 1e-3


def test_pos_cut_in_the_middle_of_a_line_skips_it_with_a_warning(tmp_path, drive_2024):
    text = write_rtklib_pos(tmp_path / "drive.pos", drive_2024).read_text()
    lines = text.splitlines()
    broken_line = 40  # 1-based line number in the file
    lines[broken_line - 1] = lines[broken_line - 1][:37]  # a write interrupted mid-line, then resumed
    cut = "\n".join(lines)
    cut = cut[: cut.rfind("\n") + 30]  # and the file itself ends in the middle of its last line
    path = tmp_path / "cut.pos"
    path.write_text(cut)
    back = read_trajectory(path)
    assert len(back) == len(drive_2024) - 2
    warning = next(w for w in back.warnings if "skipped 2 broken lines" in w)
    assert f"line {broken_line}:" in warning and f"line {len(lines)}:" in warning and str(path) in warning


def test_pos_without_header_needs_gnss_time(tmp_path, drive_2024):
    text = write_rtklib_pos(tmp_path / "drive.pos", drive_2024).read_text()
    path = tmp_path / "noheader.pos"
    path.write_text("\n".join(line for line in text.splitlines() if not line.startswith("%")) + "\n")
    with pytest.raises(GeorigInputError, match="--gnss-time") as error:
        read_trajectory(path)
    assert error.value.path == path
    gpst = read_trajectory(path, gnss_time="gpst")
    assert np.max(np.abs(gpst.t_utc - drive_2024.t_utc)) < 1e-3
    as_utc = read_trajectory(path, gnss_time="utc")
    assert np.allclose(as_utc.t_utc - drive_2024.t_utc, 18.0, atol=1e-3)


def test_gnss_time_overriding_the_header_warns(tmp_path, drive_2024):
    path = write_rtklib_pos(tmp_path / "drive.pos", drive_2024, time_scale="GPST")
    back = read_trajectory(path, gnss_time="utc")
    assert np.allclose(back.t_utc - drive_2024.t_utc, 18.0, atol=1e-3)
    assert any("header says GPST" in w for w in back.warnings)


def test_min_quality_filters_float_and_single(tmp_path, drive_2024):
    path = write_rtklib_pos(tmp_path / "drive.pos", drive_2024)
    fixed = read_trajectory(path, min_quality="fix")
    assert len(fixed) == int(np.sum(drive_2024.quality == Quality.FIX))
    up_to_float = read_trajectory(path, min_quality=Quality.FLOAT)
    assert len(up_to_float) == int(np.sum(drive_2024.quality <= Quality.FLOAT))
    with pytest.raises(GeorigInputError, match="unknown quality"):
        read_trajectory(path, min_quality="excellent")
    with pytest.raises(GeorigInputError, match="minimum quality"):
        read_trajectory(path, min_quality=12)


def test_duplicate_and_unsorted_epochs_are_cleaned_with_warnings(tmp_path, drive_2024):
    lines = write_rtklib_pos(tmp_path / "drive.pos", drive_2024).read_text().splitlines()
    header = [line for line in lines if line.startswith("%")]
    data = [line for line in lines if not line.startswith("%")]
    path = tmp_path / "messy.pos"
    path.write_text("\n".join(header + data[10:] + data[:12]) + "\n")
    back = read_trajectory(path)
    assert len(back) == len(drive_2024) and np.all(np.diff(back.t_utc) > 0)
    assert any("removed 2 duplicate" in w for w in back.warnings)
    assert any("sorted" in w for w in back.warnings)


def test_enu_without_reference_position_is_an_error(tmp_path, real_data):
    text = (real_data / "rtklib" / "demo1_ebay_csg_kinematic_enu.pos").read_text().splitlines()
    path = tmp_path / "noref.pos"
    path.write_text("\n".join(line for line in text[:60] if "ref pos" not in line) + "\n")
    with pytest.raises(GeorigInputError, match="ref pos"):
        read_trajectory(path)


def test_gpst_after_the_leap_table_is_converted_with_a_warning(tmp_path, monkeypatch, request):
    from core.timing import gpstime

    monkeypatch.setattr(gpstime, "LEAP_SECOND_FILES", ())  # the built-in table only, whatever tzdata says
    gpstime.leap_table.cache_clear()
    request.addfinalizer(gpstime.leap_table.cache_clear)
    known = read_trajectory(write_rtklib_pos(tmp_path / "2024.pos", straight_drive(1.7e9, n=5)))
    assert not any("leap-second table" in w for w in known.warnings)
    drive = straight_drive(calendar.timegm((2027, 3, 1, 0, 0, 0)), n=5)
    back = read_trajectory(write_rtklib_pos(tmp_path / "2027.pos", drive))
    assert np.allclose(back.t_utc, drive.t_utc, atol=1e-3)
    assert any("2026-06-28" in w and "18 s" in w for w in back.warnings)


def test_dms_latitude_longitude_variant(tmp_path):
    path = tmp_path / "dms.pos"
    path.write_text("%  UTC                   latitude(d'\")  longitude(d'\")  height(m)   Q  ns   sdn(m)   sde(m)   "
                    "sdu(m)  sdne(m)  sdeu(m)  sdun(m) age(s)  ratio\n"
                    "2005/04/02 00:00:00.000  -35 09 39.15007  139 36 49.81878   70.2724   1   7   0.0058   0.0044   "
                    "0.0136   0.0022  -0.0047  -0.0055   0.00   24.9\n"
                    "2005/04/02 00:00:01.000  -35 09 39.15107  139 36 49.81878   70.2724   1   7   0.0058   0.0044   "
                    "0.0136   0.0022  -0.0047  -0.0055   0.00   24.9\n")
    back = read_trajectory(path)
    assert back.lat[0] == pytest.approx(-(35 + 9 / 60 + 39.15007 / 3600), abs=1e-10)
    assert back.lon[0] == pytest.approx(139 + 36 / 60 + 49.81878 / 3600, abs=1e-10)
    assert back.t_utc[0] == calendar.timegm((2005, 4, 2, 0, 0, 0)) and back.time_scale == "UTC"


def test_pos_with_a_cut_line_run_into_the_next_one_skips_it(tmp_path, drive_2024):
    lines = write_rtklib_pos(tmp_path / "drive.pos", drive_2024).read_text().splitlines()
    merged_line = 30
    lines[merged_line - 1] = lines[merged_line - 1][:90] + lines.pop(merged_line)  # cut inside the sigmas
    path = tmp_path / "merged.pos"
    path.write_text("\n".join(lines) + "\n")
    back = read_trajectory(path)
    assert len(back) == len(drive_2024) - 2  # both epochs on that line are lost, the rest read
    assert any(f"line {merged_line}:" in w and "fields" in w for w in back.warnings)


@pytest.mark.parametrize("source", ["nmea/nmea-rtk.log", "rtklib/demo1_ebay_csg_kinematic_enu.pos",
                                    "gpx/around-visnjan-with-car.gpx"])
def test_any_read_trajectory_writes_back_as_pos(tmp_path, real_data, source):
    original = read_trajectory(real_data / source)
    back = read_trajectory(write_rtklib_pos(tmp_path / "copy.pos", original))
    assert len(back) == len(original) and not any("skipped" in w for w in back.warnings)
    assert np.max(np.abs(back.t_utc - original.t_utc)) < 1e-3
    assert np.max(np.abs(back.height - original.height)) < 1e-3


def test_jst_header_and_a_reference_line_an_llh_file_does_not_need(tmp_path, drive_2024):
    lines = write_rtklib_pos(tmp_path / "drive.pos", drive_2024, time_scale="UTC").read_text().splitlines()
    lines = [line.replace("%  UTC ", "%  JST ") for line in lines]
    lines.insert(1, "% ref pos   : not surveyed")
    path = tmp_path / "jst.pos"
    path.write_text("\n".join(lines) + "\n")
    back = read_trajectory(path)
    assert back.time_scale == "JST"
    assert np.allclose(back.t_utc, drive_2024.t_utc - 9 * 3600, atol=1e-3)  # JST = UTC + 9 h


def test_baseline_with_an_unreadable_reference_is_an_error(tmp_path, real_data):
    text = (real_data / "rtklib" / "demo1_ebay_csg_kinematic_enu.pos").read_text().splitlines()[:60]
    path = tmp_path / "badref.pos"
    path.write_text("\n".join(line if "ref pos" not in line else "% ref pos   : 400.1 -105.2 1575.6"
                              for line in text) + "\n")
    with pytest.raises(GeorigInputError, match="neither lat/lon/height nor ECEF"):
        read_trajectory(path)


@pytest.mark.parametrize("legend, outcome", [
    ("WGS84/ellipsoidal", None), ("WGS84/geodetic", "heights are geodetic"), ("CGCS2000/ellipsoidal", "CGCS2000"),
    ("Tokyo/ellipsoidal", GeorigInputError)])
def test_datum_and_height_type_from_the_legend_line(tmp_path, drive_2024, legend, outcome):
    text = write_rtklib_pos(tmp_path / "drive.pos", drive_2024).read_text()
    assert "lat/lon/height=WGS84/ellipsoidal" in text
    path = tmp_path / "legend.pos"
    path.write_text(text.replace("WGS84/ellipsoidal", legend))
    if outcome is GeorigInputError:
        with pytest.raises(GeorigInputError, match="Tokyo datum"):
            read_trajectory(path)
        return
    back = read_trajectory(path)
    assert np.allclose(back.height, drive_2024.height, atol=1e-3)  # taken as given in every accepted case
    if outcome is None:
        assert back.warnings == []
    else:
        assert any(outcome in w for w in back.warnings)


def test_beidou_time_is_14_s_behind_gpst(tmp_path, drive_2024):
    lines = write_rtklib_pos(tmp_path / "drive.pos", drive_2024).read_text().splitlines()
    bdst = []
    for line in lines:
        if line.startswith("%  GPST"):
            bdst.append(line.replace("%  GPST", "%  BDST"))
        elif line.startswith("%"):
            bdst.append(line)
        else:  # the same instants on BeiDou time: GPST reading - 14 s (no minute roll-over at 12:00:18+)
            stamp = line.split()[1]
            seconds = float(stamp[6:]) - 14.0
            bdst.append(line.replace(stamp, f"{stamp[:6]}{seconds:06.3f}", 1))
    path = tmp_path / "bdst.pos"
    path.write_text("\n".join(bdst) + "\n")
    back = read_trajectory(path)
    assert back.time_scale == "BDST"
    assert np.allclose(back.t_utc, drive_2024.t_utc, atol=1e-3)
