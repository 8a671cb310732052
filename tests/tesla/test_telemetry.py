"""The car's own track from SEI: times from the time source, fixes only, honest sigmas, no invented altitude."""
from __future__ import annotations

import numpy as np
import pytest

from core.errors import GeorigInputError
from core.tesla.telemetry import CAR_GPS_SIGMA_M, read_sei_trajectory
from core.tesla.writer import write_tesla_clip
from core.trajectory_input import read_trajectory
from core.trajectory.model import Quality
from core.tesla.synthetic import FILE_TIME_ERROR_S


def test_sei_trajectory_has_frame_times_fixes_and_stated_accuracy(drive):
    trajectory = read_sei_trajectory(drive.clip, time_source="mtime")
    assert len(trajectory) == drive.t_video.size
    # mtime source (Eq. 5): every epoch is the frame's true time minus the file's 0.37 s error.
    np.testing.assert_allclose(trajectory.t_utc, drive.t_true - FILE_TIME_ERROR_S, atol=1e-5)
    assert np.all(trajectory.quality == int(Quality.ESTIMATED))
    assert np.all(np.isnan(trajectory.height)) and np.all(np.isnan(trajectory.sigma_v))
    assert trajectory.sigma_h.min() == pytest.approx(CAR_GPS_SIGMA_M)
    # Fixes are held for a second (~14 m at 14 m/s): dead reckoning over that adds 5 % of the distance.
    assert trajectory.extra["position_age_s"].max() == pytest.approx(1.0, abs=0.06)
    assert CAR_GPS_SIGMA_M < trajectory.sigma_h.max() < np.hypot(CAR_GPS_SIGMA_M, 0.05 * 15.0)
    lat, lon, speed, heading = drive.truth.at(drive.t_true)
    np.testing.assert_allclose(trajectory.extra["speed_mps"], speed, atol=0.2)
    np.testing.assert_array_equal(trajectory.extra["frame_index"], np.arange(len(trajectory)))
    assert set(trajectory.extra) >= {"heading_deg", "gear", "accel_x_mps2", "accel_y_mps2", "accel_z_mps2"}
    assert any("no altitude" in w for w in trajectory.warnings)


def test_dead_reckoning_bridges_the_held_fixes(drive):
    import pyproj

    trajectory = read_sei_trajectory(drive.clip, time_source="mtime", time_offset_s=FILE_TIME_ERROR_S)
    true_lat, true_lon, _, _ = drive.truth.at(trajectory.t_utc)
    geod = pyproj.Geod(ellps="WGS84")
    _, _, held = geod.inv(trajectory.extra["fix_lon"], trajectory.extra["fix_lat"], true_lon, true_lat)
    _, _, carried = geod.inv(trajectory.lon, trajectory.lat, true_lon, true_lat)
    # Held fixes are up to ~14 m stale; carried forward they keep only the GPS noise, bias and latency.
    assert np.percentile(held, 95) > 10.0
    assert np.percentile(carried, 95) < 6.0 and np.median(carried) < 0.5 * np.median(held)


def test_read_trajectory_dispatches_mp4_to_the_sei_reader(drive):
    trajectory = read_trajectory(drive.clip)
    assert trajectory.format == "tesla-sei" and len(trajectory) == drive.t_video.size


def test_no_fix_frames_are_dropped_and_a_clip_without_fixes_is_an_error(tmp_path):
    times = np.arange(30) / 36.0
    records = [{"vehicle_speed_mps": 5.0, "latitude_deg": 0.0 if i < 10 else 40.0 + i * 1e-5,
                "longitude_deg": 0.0 if i < 10 else -83.0} for i in range(30)]
    clip = write_tesla_clip(tmp_path / "fix.mp4", records, times, size=(64, 48))
    trajectory = read_sei_trajectory(clip, time_source="manual", start="2026-05-01T12:00:00Z")
    assert len(trajectory) == 20
    assert trajectory.t_utc[0] == pytest.approx(1777636800.0 + times[10], abs=1e-5)
    assert any("10 frames with SEI but no GPS fix" in w for w in trajectory.warnings)
    nofix = write_tesla_clip(tmp_path / "nofix.mp4", [{"vehicle_speed_mps": 5.0}] * 10, times[:10], size=(64, 48))
    with pytest.raises(GeorigInputError, match="no GPS fix"):
        read_sei_trajectory(nofix, time_source="mtime")


def test_telemetry_csv_has_every_frame_and_field(drive, tmp_path):
    import csv

    from core.tesla.telemetry import TELEMETRY_CSV_COLUMNS, write_telemetry_csv

    trajectory = read_sei_trajectory(drive.clip, time_source="mtime")
    with open(write_telemetry_csv(trajectory, tmp_path / "car.csv"), newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert tuple(rows[0]) == TELEMETRY_CSV_COLUMNS and len(rows) == len(trajectory)
    assert {row["gear"] for row in rows} == {"D"}
    assert [int(row["frame_seq_no"]) for row in rows[:3]] == [50_000, 50_001, 50_002]
    assert float(rows[10]["speed_mps"]) == pytest.approx(trajectory.extra["speed_mps"][10], abs=1e-3)
    assert rows[0]["utc"].endswith("Z")
