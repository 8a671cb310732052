"""Georig's GPMF and CAMM readers against mapillary_tools' parsers (PyPI), point for point: the real GoPro
payloads of tests/data/gpmf (gopro/gpmf-parser samples), a synthesized GPS9 payload, and a CAMM clip."""
import numpy as np
import pytest

from core.telemetry.gpmf import parse_payloads
from core.telemetry.reader import read_camera_telemetry

gpmf_parser = pytest.importorskip("mapillary_tools.gpmf.gpmf_parser")
camm_parser = pytest.importorskip("mapillary_tools.camm.camm_parser")

REAL_FIXES = {"hero5": 18, "hero6": 0, "hero6+ble": 0, "Fusion": 19}  # GPSF 3 or 0 in these payloads


@pytest.mark.parametrize("name", sorted(REAL_FIXES))
def test_real_gopro_payloads_match_mapillary_point_for_point(real_gpmf_clips, name):
    with open(real_gpmf_clips[name], "rb") as handle:
        theirs = gpmf_parser.extract_gopro_info(handle).gps
    ours = read_camera_telemetry(real_gpmf_clips[name]).gnss
    assert len(theirs) == len(ours.lat) > 15
    np.testing.assert_allclose(ours.t_video_s, [p.time for p in theirs], atol=1e-9)
    np.testing.assert_allclose(ours.lat, [p.lat for p in theirs], atol=1e-12)   # 1e-12 deg: 0.1 um
    np.testing.assert_allclose(ours.lon, [p.lon for p in theirs], atol=1e-12)
    fixed = np.array([p.fix.value for p in theirs]) == 3
    np.testing.assert_allclose(ours.height[fixed], [p.alt for p in theirs if p.fix.value == 3], atol=1e-9)
    assert np.array_equal(ours.fix, [p.fix.value for p in theirs])
    np.testing.assert_allclose(ours.sigma_h / 3.0 * 100.0, [p.precision for p in theirs])  # DOP x 100
    assert int(ours.has_fix.sum()) == REAL_FIXES[name]
    first_utc = ours.utc[np.isfinite(ours.utc)]
    assert first_utc[0] == pytest.approx(theirs[0].epoch_time, abs=1e-6)


def test_real_accelerometer_and_gyro_match_mapillary(real_gpmf_clips):
    with open(real_gpmf_clips["Fusion"], "rb") as handle:
        theirs = gpmf_parser.extract_gopro_info(handle, telemetry_only=True)
    imu = read_camera_telemetry(real_gpmf_clips["Fusion"]).imu
    for key, samples in (("ACCL", theirs.accl), ("GYRO", theirs.gyro)):
        t, values = imu[key]
        assert len(t) == len(samples) > 100
        # mapillary_tools reorders GoPro's (Z, X, Y) storage to x, y, z
        np.testing.assert_allclose(values, [[s.z, s.x, s.y] for s in samples], atol=1e-12)
        np.testing.assert_allclose(t, [s.time for s in samples], atol=1e-9)


def test_gps9_matches_mapillary():
    from mapillary_tools.gpmf.gpmf_parser import GPMFSampleData, _find_first_gps_stream
    from telemetry_writers import gps9_payload

    t = 1718206200.0 + np.arange(10) / 10.0
    payload = gps9_payload(t, 37.8 + 1e-5 * np.arange(10), -122.4 + 2e-5 * np.arange(10), 12.5 + np.arange(10),
                           np.full(10, 8.0))
    ours = parse_payloads(np.zeros(1), np.ones(1), [payload]).gnss
    device = next(k for k in GPMFSampleData.parse(payload) if k["key"] == b"DEVC")
    theirs = _find_first_gps_stream(device["data"])
    assert ours.key == "GPS9" and len(theirs) == len(ours.lat) == 10
    np.testing.assert_allclose(ours.lat, [p.lat for p in theirs], atol=1e-12)
    np.testing.assert_allclose(ours.alt, [p.alt for p in theirs], atol=1e-9)
    np.testing.assert_allclose(ours.utc, [p.epoch_time for p in theirs], atol=1e-6)
    np.testing.assert_allclose(ours.utc, t, atol=1e-3)       # the writer's times, to GPS9's millisecond
    np.testing.assert_allclose(ours.dop * 100, [p.precision for p in theirs])


def test_camm_matches_mapillary(camm_clip):
    with open(camm_clip.path, "rb") as handle:
        info = camm_parser.extract_camm_info(handle)
    # mapillary_tools 0.14 files type-6 points under mini_gps (CAMMGPSPoint subclasses geo.Point): take both
    theirs = sorted(info.mini_gps + info.gps, key=lambda p: p.time)
    with open(camm_clip.path, "rb") as handle:
        motion = camm_parser.extract_camm_info(handle, telemetry_only=True)
    telemetry = read_camera_telemetry(camm_clip.path)
    ours = telemetry.gnss
    assert telemetry.kind == "camm" and len(theirs) == len(ours.lat) == 60
    np.testing.assert_allclose(ours.t_video_s, [p.time for p in theirs], atol=1e-9)
    np.testing.assert_allclose(ours.lat, [p.lat for p in theirs], atol=1e-12)
    np.testing.assert_allclose(ours.lon, [p.lon for p in theirs], atol=1e-12)
    np.testing.assert_allclose(ours.height, [p.alt for p in theirs], atol=1e-6)
    np.testing.assert_allclose(ours.sigma_h, [p.horizontal_accuracy for p in theirs])
    np.testing.assert_allclose(ours.sigma_v, [p.vertical_accuracy for p in theirs])
    t_accel, accel = telemetry.imu["acceleration"]
    assert len(motion.accl) == len(t_accel) == 60
    np.testing.assert_allclose(t_accel, [a.time for a in motion.accl], atol=1e-9)
    np.testing.assert_allclose(accel, [[a.x, a.y, a.z] for a in motion.accl])


@pytest.mark.parametrize("name", ["hero5", "Fusion"])
def test_trajectory_cli_reads_every_fix_mapillary_reads(real_gpmf_clips, name, tmp_path):
    """`georig trajectory CLIP --csv`: one epoch per GPS fix mapillary_tools reads, at its position."""
    import csv

    from cli.main import main

    with open(real_gpmf_clips[name], "rb") as handle:
        fixes = [p for p in gpmf_parser.extract_gopro_info(handle).gps if p.fix.value >= 2]
    out = tmp_path / "track.csv"
    assert main(["trajectory", str(real_gpmf_clips[name]), "--csv", str(out)]) == 0
    with open(out, newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == len(fixes) == REAL_FIXES[name]
    np.testing.assert_allclose([float(r["lat"]) for r in rows], [p.lat for p in fixes], atol=1e-9)  # CSV: 9 decimals
    np.testing.assert_allclose([float(r["lon"]) for r in rows], [p.lon for p in fixes], atol=1e-9)
    np.testing.assert_allclose([float(r["height_m"]) for r in rows], [p.alt for p in fixes], atol=1e-4)
