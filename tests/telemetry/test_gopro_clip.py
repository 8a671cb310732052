"""A GoPro-like clip on its own GNSS: `georig trajectory` and `georig export CLIP --trajectory CLIP` put the
frames on the GPS clock (not the container time, written as local time) at the positions of the GPMF track at
the same video times; CAMM the same way."""
import csv
import json

import numpy as np
import pyproj
import pytest

from cli.main import main
from telemetry_drive import LOCAL_AS_UTC_S, truth
from core.rig import Rig, RigCamera
from core.telemetry.reader import read_camera_telemetry, telemetry_clock
from core.timing.frame_times import clip_start_utc
from core.video.reader import probe

GEOD = pyproj.Geod(ellps="WGS84")


@pytest.mark.parametrize("fixture", ["gopro_clip", "camm_clip"])
def test_clock_is_the_gps_time(fixture, request):
    clip = request.getfixturevalue(fixture)
    clock = telemetry_clock(read_camera_telemetry(clip.path))
    assert clock.start_utc == pytest.approx(clip.start_utc, abs=1e-3)   # GPSU and CAMM times have 1 ms
    assert clock.sigma_s < 0.05


def test_container_time_written_as_local_time_is_named(gopro_clip):
    timing = clip_start_utc(probe(gopro_clip.path), "auto")
    assert timing.source == "telemetry"
    assert timing.start_utc == pytest.approx(gopro_clip.start_utc, abs=1e-3)
    assert timing.others["container"] - timing.start_utc == pytest.approx(LOCAL_AS_UTC_S, abs=1.0)
    text = " ".join(timing.warnings)
    assert "local time written as UTC (-7 h" in text and "mtime - duration" in text


@pytest.mark.parametrize("fixture", ["gopro_clip", "camm_clip"])
def test_trajectory_cli_reads_the_clip(fixture, request, tmp_path, capsys):
    clip = request.getfixturevalue(fixture)
    out = tmp_path / "track.csv"
    assert main(["trajectory", str(clip.path), "--csv", str(out)]) == 0
    assert "trajectory:" in capsys.readouterr().out
    with open(out, newline="") as handle:
        rows = list(csv.DictReader(handle))
    expected = 6 * 18 if fixture == "gopro_clip" else 60
    assert len(rows) == expected


@pytest.mark.slow
@pytest.mark.parametrize("fixture", ["gopro_clip", "camm_clip"])
def test_export_on_its_own_gnss_is_on_the_gps_clock_within_10_cm(fixture, request, tmp_path):
    clip = request.getfixturevalue(fixture)
    rig = Rig([RigCamera(name="cam")]).save(tmp_path / "rig.json")
    out = tmp_path / "out"
    assert main(["export", str(clip.path), "--trajectory", str(clip.path), "--rig", str(rig), "--fps", "5",
                 "-o", str(out)]) == 0
    with open(out / "frames.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) >= 25
    t_video = np.array([float(r["video_time_s"]) for r in rows])
    utc = np.array([float(r["utc_s"]) for r in rows])
    assert {r["time_source"] for r in rows} == {"telemetry"}
    np.testing.assert_allclose(utc - t_video, clip.start_utc, atol=1e-3)   # the GPS clock, not creation_time
    lat, lon, height, _ = truth(t_video)
    _, _, distance = GEOD.inv(lon, lat, [float(r["lon"]) for r in rows], [float(r["lat"]) for r in rows])
    print(f"{fixture}: {len(rows)} frames, max position error vs the track {np.max(distance) * 100:.2f} cm, "
          f"max clock error {np.max(np.abs(utc - t_video - clip.start_utc)) * 1000:.2f} ms")
    assert np.max(distance) < 0.10, f"max {np.max(distance) * 100:.1f} cm"
    report = json.loads((out / "export.json").read_text())
    assert report["clips"][0]["time_source"] == "telemetry"
    if fixture == "gopro_clip":   # the container's creation_time (local time as UTC) shown beside the GPS clock
        container = report["clips"][0]["other_starts_utc"]["container"]
        assert container - clip.start_utc == pytest.approx(LOCAL_AS_UTC_S, abs=1.0)
