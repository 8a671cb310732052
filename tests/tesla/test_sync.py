"""Clock offset from the car's SEI against a PPK trajectory: known 0.37 s file-time error, car GPS degraded."""
from __future__ import annotations

import json

import numpy as np
import pytest

from cli.main import main
from core.errors import GeorigInputError
from core.sync.offset import estimate_clip_offset
from core.tesla.writer import write_tesla_clip
from core.timing.frame_times import clip_start_utc, frame_times_utc
from core.trajectory.writers import write_rtklib_pos
from core.video.reader import probe
from core.tesla.synthetic import FILE_TIME_ERROR_S, make_drive


def _file_frame_times(clip, source="mtime", **kw):
    info = probe(clip)
    return frame_times_utc(info, clip_start_utc(info, source, **kw))


def test_offset_recovered_to_milliseconds(drive):
    frame_times = _file_frame_times(drive.clip)
    truth = drive.t_true - frame_times
    assert np.allclose(truth, FILE_TIME_ERROR_S, atol=1e-5)
    result = estimate_clip_offset(drive.clip, frame_times, drive.ppk)
    error_ms = (result.time_offset_s - FILE_TIME_ERROR_S) * 1000
    assert abs(error_ms) < 5.0, result.message
    assert result.verdict == "constrained" and result.method == "speed+heading"
    assert 0.3 < result.sigma_s * 1000 < 8.0
    assert abs(error_ms) < 4 * result.sigma_s * 1000 + 0.5      # the sigma is honest
    assert result.speed_scale == pytest.approx(1.0, abs=0.01)
    position = next(c for c in result.channels if c.name == "position")
    # The car's GPS shows each fix 0.2 s late and holds it: it lags, and is kept out of the answer.
    assert position.offset_s == pytest.approx(FILE_TIME_ERROR_S - 0.2, abs=0.1)
    assert result.warnings == []


def test_held_heading_is_detected_and_left_out(tesla_data):
    drive = make_drive(tesla_data, "held-heading-front.mp4", seed=8, heading_stepped=True)
    result = estimate_clip_offset(drive.clip, _file_frame_times(drive.clip), drive.ppk)
    heading = next(c for c in result.channels if c.name == "heading")
    assert heading.stepped and heading.samples < 40                  # one sample per GPS update
    assert result.method == "speed"
    assert abs(result.time_offset_s - FILE_TIME_ERROR_S) < 0.005
    assert any("heading fit" in w and "left out" in w for w in result.warnings)


def test_constant_speed_on_a_straight_line_is_unconstrained(straight_drive):
    frame_times = _file_frame_times(straight_drive.clip)
    result = estimate_clip_offset(straight_drive.clip, frame_times, straight_drive.ppk)
    assert result.verdict == "unconstrained" and result.method == "position"
    assert result.sigma_s > 0.25
    assert abs(result.time_offset_s - FILE_TIME_ERROR_S) < 3 * result.sigma_s
    assert "no speed change or turn" in result.message


def test_large_clock_error_is_found_by_the_coarse_search(drive):
    frame_times = _file_frame_times(drive.clip) - 41.3
    result = estimate_clip_offset(drive.clip, frame_times, drive.ppk, max_offset_s=60.0)
    assert abs(result.time_offset_s - (FILE_TIME_ERROR_S + 41.3)) < 0.005


def test_trajectory_that_misses_the_clip_is_a_clear_error(drive):
    frame_times = _file_frame_times(drive.clip) + 3600.0
    with pytest.raises(GeorigInputError, match="trajectory"):
        estimate_clip_offset(drive.clip, frame_times, drive.ppk)


def test_cli_sync_json_with_filename_time_source(drive, tesla_data, tmp_path, capsys):
    pos = write_rtklib_pos(tmp_path / "ppk.pos", drive.ppk)
    # The clip is named 2026-05-01_10-00-00 (EDT) while the truth starts at 14:00:00.250 UTC.
    status = main(["sync", str(drive.clip), "--trajectory", str(pos), "--time-source", "filename",
                   "--tz", "America/New_York", "--json"])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    document = json.loads(captured.out)
    (clip,) = document["clips"]
    assert clip["video"] == str(drive.clip) and clip["time_source"] == "filename"
    assert clip["start_utc"] == "2026-05-01T14:00:00.000Z"
    assert abs(clip["time_offset_s"] - 0.25) < 0.005
    assert clip["method"] == "speed+heading" and clip["sigma_s"] < 0.008
    assert captured.err.strip().splitlines()[-1].startswith("sync: 1 of 1 clips synced")


def test_cli_sync_clip_without_sei_exits_2_with_a_clear_line(tesla_data, drive, tmp_path, capsys):
    parked = write_tesla_clip(tmp_path / "parked.mp4", [None] * 20, np.arange(20) / 36.0, size=(64, 48))
    pos = write_rtklib_pos(tmp_path / "ppk.pos", drive.ppk)
    assert main(["sync", str(parked), "--trajectory", str(pos)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no Tesla SEI telemetry" in err[0] and str(parked) in err[0]


def test_profiles_line_up_after_the_fit(drive):
    frame_times = _file_frame_times(drive.clip)
    result = estimate_clip_offset(drive.clip, frame_times, drive.ppk)
    profiles = result.profiles
    residual = profiles["sei_speed_mps"] - profiles["gnss_speed_mps"]
    assert np.sqrt(np.nanmean(residual ** 2)) < 0.06                     # the 0.03 m/s written noise, plus GNSS
    assert np.allclose(profiles["t_utc"], drive.t_true, atol=0.005)
    assert profiles["fix_lat"].size == drive.t_video.size


def test_nothing_to_time_by_keeps_the_time_source(straight_drive, tmp_path):
    from core.tesla.synthetic import T0_UTC

    times = straight_drive.t_video
    # Exactly constant speed and heading, no GPS fix: nothing in the telemetry depends on time.
    records = [{"vehicle_speed_mps": 12.0, "heading_deg": 20.0, "gear_state": 1}] * times.size
    clip = write_tesla_clip(tmp_path / "nofix-front.mp4", records, times, size=(64, 48))
    result = estimate_clip_offset(clip, T0_UTC + times, straight_drive.ppk, max_offset_s=30.0)
    assert (result.method, result.verdict, result.time_offset_s) == ("none", "unconstrained", 0.0)
    assert result.sigma_s == pytest.approx(30.0 / np.sqrt(3.0))


def test_cli_sync_folder_syncs_each_camera_and_reports_the_clip_it_cannot(drive, tmp_path, capsys):
    import shutil

    folder = tmp_path / "TeslaCam" / "RecentClips"
    folder.mkdir(parents=True)
    shutil.copy2(drive.clip, folder / "2026-05-01_10-00-00-front.mp4")
    shutil.copy2(drive.clip, folder / "2026-05-01_10-00-00-back.mp4")        # copy2 keeps the mtime
    write_tesla_clip(folder / "2026-05-01_10-01-00-front.mp4", [None] * 20, np.arange(20) / 36.0, size=(64, 48))
    pos = write_rtklib_pos(tmp_path / "ppk.pos", drive.ppk)
    assert main(["sync", str(tmp_path / "TeslaCam"), "--trajectory", str(pos), "--json"]) == 0
    captured = capsys.readouterr()
    clips = {entry["video"].rsplit("/", 1)[-1]: entry for entry in json.loads(captured.out)["clips"]}
    assert len(clips) == 3
    for name in ("2026-05-01_10-00-00-front.mp4", "2026-05-01_10-00-00-back.mp4"):
        assert abs(clips[name]["time_offset_s"] - FILE_TIME_ERROR_S) < 0.005
    parked = clips["2026-05-01_10-01-00-front.mp4"]
    assert parked["time_offset_s"] is None and "no Tesla SEI telemetry" in parked["error"]
    assert "sync: 2 of 3 clips synced" in captured.err


def test_export_time_offset_auto_puts_every_frame_within_10_ms(drive, tmp_path, capsys):
    """The issue's "done when", end to end: `export --time-offset auto` on the clip whose file time is 0.37 s off."""
    import csv
    import datetime as dt

    from core.fileio import atomic_write_json
    from core.synthetic.site import default_camera_model

    pos = write_rtklib_pos(tmp_path / "ppk.pos", drive.ppk)
    model = default_camera_model((160, 120))
    atomic_write_json(tmp_path / "front.calib.json", {"format": "georig-calibration", "version": 1,
                                                      **model.to_dict(), "rmse_px": 0.0})
    atomic_write_json(tmp_path / "rig.json", {"format": "georig-rig", "version": 1, "cameras": [
        {"name": "front", "calibration": "front.calib.json", "lever_arm_m": [1.5, 0.0, -0.3]}]})
    out = tmp_path / "out"
    assert main(["export", str(drive.clip), "--trajectory", str(pos), "--rig", str(tmp_path / "rig.json"),
                 "--fps", "2", "--time-offset", "auto", "-o", str(out)]) == 0, capsys.readouterr().err
    with open(out / "frames.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) >= 50
    errors_ms = [(dt.datetime.fromisoformat(row["utc"].replace("Z", "+00:00")).timestamp()
                  - drive.t_true[int(row["frame_index"])]) * 1000 for row in rows]
    assert max(abs(e) for e in errors_ms) < 10.0
    import json

    (clip,) = json.loads((out / "export.json").read_text())["clips"]
    assert clip["offset_verdict"] == "constrained" and clip["offset_sigma_s"] < 0.010
    assert abs(clip["time_offset_s"] - 0.37) < 0.010
