"""NMEA 0183: the real gpsd test logs cross-checked against what gpsd decodes from them (the `.chk` beside each,
BSD-2-Clause, see tests/data/README.md), and a synthetic `$GN` log across midnight UTC."""
import calendar
import json
from datetime import datetime, timezone

import numpy as np
import pytest

from core.errors import GeorigInputError
from core.trajectory import Quality, Trajectory, read_trajectory
from core.trajectory.writers import nmea_checksum, write_nmea
from tests.trajectory.conftest import straight_drive


def gpsd_fixes(chk_path):
    """TPV reports with a position from gpsd's decoding, in order."""
    reports = []
    for line in chk_path.read_text().splitlines():
        if line.startswith("{"):
            report = json.loads(line)
            if report.get("class") == "TPV" and "lat" in report:
                reports.append(report)
    return reports


def test_trimble_rtk_log_matches_gpsd_epoch_by_epoch(real_data):
    path = real_data / "nmea" / "nmea-rtk.log"
    trajectory = read_trajectory(path)
    timed = {}
    for report in gpsd_fixes(path.with_name("nmea-rtk.log.chk")):
        if "time" in report:
            t = datetime.fromisoformat(report["time"].replace("Z", "+00:00")).timestamp()
            timed[round(t, 3)] = report
    assert len(timed) == len(trajectory) == 122
    for i, t in enumerate(trajectory.t_utc):
        report = timed[round(float(t), 3)]
        assert trajectory.lat[i] == pytest.approx(report["lat"], abs=1e-9)  # gpsd prints 9 decimals
        assert trajectory.lon[i] == pytest.approx(report["lon"], abs=1e-9)
        assert trajectory.height[i] == pytest.approx(report["altHAE"], abs=1e-3)
    # GGA quality 4 (RTK fixed) and 2 (DGPS); gpsd status 3 / 2
    statuses = np.array([timed[round(float(t), 3)]["status"] for t in trajectory.t_utc])
    assert np.array_equal(trajectory.quality == Quality.FIX, statuses == 3)
    assert np.array_equal(trajectory.quality == Quality.DGPS, statuses == 2)
    assert np.all(np.isnan(trajectory.sigma_h)) and any("no GST" in w for w in trajectory.warnings)


def test_garmin_simulator_log_matches_gpsd_positions(real_data):
    path = real_data / "nmea" / "garmin-geko201.log"
    trajectory = read_trajectory(path)
    # gpsd reports a position for the first GGA only (demo mode, RMC status V): check that one against gpsd and
    # every epoch against the GGA fields decoded by hand here (ddmm.mmmm, altitude + separation).
    first = gpsd_fixes(path.with_name("garmin-geko201.log.chk"))[0]
    assert (trajectory.lat[0], trajectory.lon[0]) == pytest.approx((first["lat"], first["lon"]), abs=1e-9)
    assert trajectory.height[0] == pytest.approx(first["altHAE"], abs=1e-3)
    gga = [line.split(",") for line in path.read_text().splitlines() if line.startswith("$GPGGA")]
    assert len(trajectory) == len(gga) == 18
    lat = [int(f[2][:2]) + float(f[2][2:]) / 60 for f in gga]
    lon = [-(int(f[4][:3]) + float(f[4][3:]) / 60) for f in gga]
    assert np.allclose(trajectory.lat, lat, atol=1e-10) and np.allclose(trajectory.lon, lon, atol=1e-10)
    assert np.allclose(trajectory.height, [float(f[9]) + float(f[11]) for f in gga], atol=1e-9)
    # dated by its RMC: 14 June 2005, 21:43:50 UTC, every 2 s; GGA quality 8 is a simulator
    assert trajectory.t_utc[0] == calendar.timegm((2005, 6, 14, 21, 43, 50))
    assert np.allclose(np.diff(trajectory.t_utc), 2.0)
    assert np.all(trajectory.quality == Quality.ESTIMATED)
    assert any("simulated" in w for w in trajectory.warnings)


def _rewrite(line: str, field_index: int, value: str) -> str:
    """Change one field of a sentence and give it a correct checksum."""
    body = line[1:line.index("*")].split(",")
    body[field_index] = value
    text = ",".join(body)
    return f"${text}*{nmea_checksum(text)}"


@pytest.fixture(scope="module")
def midnight_drive() -> Trajectory:
    """24 epochs at 5 Hz from 2024-12-31 23:59:58.0 UTC across midnight (and the new year) to 00:00:02.6."""
    return straight_drive(calendar.timegm((2024, 12, 31, 23, 59, 58)), n=24)


@pytest.mark.parametrize("rmc_kept", ["all", "first only"])
def test_gn_log_across_midnight_with_bad_checksum_and_no_fix(tmp_path, midnight_drive, rmc_kept):
    separation = 47.25
    lines = write_nmea(tmp_path / "clean.nmea", midnight_drive, talker="GN", geoid_separation_m=separation,
                       time_decimals=2).read_text().splitlines()
    gga = [i for i, line in enumerate(lines) if line.startswith("$GNGGA")]
    corrupted, no_fix = 3, 15  # epoch indices: 23:59:58.6 and 00:00:01.0
    lines[gga[corrupted]] = corrupted_text = lines[gga[corrupted]].replace(",N,", ",S,")  # checksum now wrong
    lines[gga[no_fix]] = _rewrite(lines[gga[no_fix]], 6, "0")
    if rmc_kept == "first only":
        first_rmc = next(i for i, line in enumerate(lines) if "RMC" in line)
        lines = [line for i, line in enumerate(lines) if "RMC" not in line or i == first_rmc]
    corrupted_line = lines.index(corrupted_text) + 1
    path = tmp_path / "midnight.nmea"
    path.write_text("\r\n".join(lines) + "\r\n")
    trajectory = read_trajectory(path)

    expected = np.setdiff1d(np.arange(len(midnight_drive)), [corrupted, no_fix])
    assert len(trajectory) == len(expected)
    assert np.allclose(trajectory.t_utc, midnight_drive.t_utc[expected], atol=1e-6)
    dates = [datetime.fromtimestamp(t, timezone.utc).date().isoformat() for t in trajectory.t_utc]
    assert dates.count("2024-12-31") == 10 - 1 and dates.count("2025-01-01") == 14 - 1
    assert np.allclose(trajectory.height, midnight_drive.height[expected], atol=1e-4)  # altitude + separation
    assert np.allclose(trajectory.lat, midnight_drive.lat[expected], atol=1e-8)
    assert np.allclose(trajectory.sigma_h, midnight_drive.sigma_h[expected], atol=1e-4)  # from GST
    assert np.allclose(trajectory.sigma_v, midnight_drive.sigma_v[expected], atol=1e-4)
    assert np.array_equal(trajectory.quality, midnight_drive.quality[expected])
    assert any(f"skipped 1 sentences with a bad checksum (lines {corrupted_line})" in w for w in trajectory.warnings)
    assert any("dropped 1 GGA epochs without a fix" in w for w in trajectory.warnings)


@pytest.mark.parametrize("talker", ["GP", "GL", "GA", "GB"])
def test_any_talker(tmp_path, drive_2024, talker):
    path = write_nmea(tmp_path / "log.nmea", drive_2024, talker=talker, geoid_separation_m=-33.0)
    trajectory = read_trajectory(path)
    assert len(trajectory) == len(drive_2024)
    assert np.allclose(trajectory.height, drive_2024.height, atol=1e-4)


def test_logger_prefixes_and_foreign_lines_are_ignored(tmp_path, drive_2024):
    lines = write_nmea(tmp_path / "log.nmea", drive_2024).read_text().splitlines()
    noisy = []
    for i, line in enumerate(lines):
        noisy.append(f"2024-06-01 12:00:{i % 60:02d} > {line}")
        if i % 10 == 0:
            noisy.append('{"class":"SKY"}')
            noisy.append("$GPGSV,3,1,09,01,19,319,41*77")
    path = tmp_path / "noisy.nmea"
    path.write_text("\n".join(noisy) + "\n")
    trajectory = read_trajectory(path)
    assert len(trajectory) == len(drive_2024)
    assert np.allclose(trajectory.t_utc, drive_2024.t_utc, atol=1e-3)


def test_rmc_without_gga_is_an_error(tmp_path, drive_2024):
    lines = write_nmea(tmp_path / "log.nmea", drive_2024).read_text().splitlines()
    path = tmp_path / "rmc_only.nmea"
    path.write_text("\n".join(line for line in lines if "RMC" in line) + "\n")
    with pytest.raises(GeorigInputError, match="GGA"):
        read_trajectory(path)


def test_gga_without_any_date_is_an_error(tmp_path, drive_2024):
    lines = write_nmea(tmp_path / "log.nmea", drive_2024).read_text().splitlines()
    path = tmp_path / "gga_only.nmea"
    path.write_text("\n".join(line for line in lines if "GGA" in line) + "\n")
    with pytest.raises(GeorigInputError, match="no RMC or ZDA"):
        read_trajectory(path)


def test_nmea_interleaved_with_binary_receiver_messages(tmp_path, drive_2024):
    lines = write_nmea(tmp_path / "log.nmea", drive_2024).read_bytes().split(b"\r\n")
    ubx_like = b"\xb5\x62\x01\x07\x5c\x00" + bytes(range(0, 92)) + b"\x10\x20"  # a UBX-NAV-PVT-sized blob
    path = tmp_path / "mixed.ubx"
    path.write_bytes(b"".join(line + b"\r\n" + (ubx_like if i % 3 == 0 else b"") for i, line in enumerate(lines)))
    trajectory = read_trajectory(path)
    assert trajectory.format == "nmea"
    assert len(trajectory) == len(drive_2024)
    assert np.allclose(trajectory.t_utc, drive_2024.t_utc, atol=1e-3)
    assert np.allclose(trajectory.height, drive_2024.height, atol=1e-4)


def test_xor_of_bytes_matches_a_plain_loop():
    from functools import reduce

    from core.trajectory.nmea import xor_of_bytes
    rng = np.random.default_rng(1)
    for length in [0, 1, 2, 3, 7, 8, 9, 63, 64, 65, 81, 200]:
        data = bytes(rng.integers(0, 256, length, dtype=np.uint8))
        assert xor_of_bytes(data) == reduce(lambda a, b: a ^ b, data, 0)


def test_short_no_fix_sentences_count_as_no_fix(tmp_path, drive_2024):
    lines = write_nmea(tmp_path / "log.nmea", drive_2024).read_text().splitlines()
    for body in ("GNGGA,120000.00,,,,,0,00,99.99,,,,,,", "GNGGA,120000.20,,,,,0,,"):
        lines.insert(0, f"${body}*{nmea_checksum(body)}")
    path = tmp_path / "nofix.nmea"
    path.write_text("\n".join(lines) + "\n")
    trajectory = read_trajectory(path)
    assert len(trajectory) == len(drive_2024)
    assert any("dropped 2 GGA epochs without a fix" in w for w in trajectory.warnings)
    assert not any("unreadable" in w for w in trajectory.warnings)
