"""A camera's own GNSS only as a clock when a precise trajectory is given: `--time-offset auto` matches the
camera's GPS track against the PPK track (as the Tesla SEI sync does) with its 1-sigma and verdict."""
import numpy as np
import pyproj
import pytest

from conftest import GPS_CLOCK_ERROR_S, truth
from core.export import export_frames
from core.rig import Rig, RigCamera


@pytest.mark.slow
def test_time_offset_auto_from_the_camera_gnss_against_ppk(gopro_clip_with_clock_error, ppk_trajectory, tmp_path):
    clip = gopro_clip_with_clock_error
    result = export_frames([clip.path], ppk_trajectory, Rig([RigCamera(name="cam")]), tmp_path / "out", fps=5,
                           time_offset_s="auto")
    report = result.clips[0]
    assert report.time_source == "telemetry"
    assert report.time_offset_s == pytest.approx(-GPS_CLOCK_ERROR_S, abs=0.01)
    assert report.offset_verdict == "constrained" and report.offset_sigma_s < 0.05
    assert abs(report.time_offset_s + GPS_CLOCK_ERROR_S) < 3 * report.offset_sigma_s + 0.002
    assert report.offset_method == "position"
    t_video = np.array([r.video_time_s for r in result.written])
    lat, lon, _, _ = truth(t_video)
    _, _, distance = pyproj.Geod(ellps="WGS84").inv(lon, lat, [r.lon for r in result.written],
                                                    [r.lat for r in result.written])
    assert np.max(distance) < 0.10
