"""A camera's own GNSS only as a clock when a precise trajectory is given: `--time-offset auto` matches the
camera's GPS track against the PPK track (as the Tesla SEI sync does) with its 1-sigma and verdict."""
import numpy as np
import pyproj
import pytest

from telemetry_drive import GPS_CLOCK_ERROR_S, truth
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


@pytest.mark.slow
def test_offset_sigma_matches_the_error_under_correlated_receiver_noise(ppk_trajectory):
    """30 drives of a camera whose GPS errs by a constant bias (2 m) plus AR(1) noise (1.5 m, time constant
    2 s) at 18 Hz: the offset's stated 1-sigma matches its actual error (RMS of error / sigma near 1)."""
    from core.sync.offset import estimate_gnss_offset

    rng = np.random.default_rng(7)
    t = np.arange(0.0, 20.0, 1.0 / 18.0)
    lat, lon, _, speed = truth(t)
    phi = np.exp(-(1.0 / 18.0) / 2.0)
    normalised = []
    for _ in range(30):
        noise = np.zeros((len(t), 2))
        steps = rng.normal(0.0, 1.5 * np.sqrt(1.0 - phi ** 2), (len(t), 2))
        for i in range(1, len(t)):
            noise[i] = phi * noise[i - 1] + steps[i]
        noise += rng.normal(0.0, 2.0, 2)
        noisy_lat = lat + np.degrees(noise[:, 1] / 6_378_137.0)
        noisy_lon = lon + np.degrees(noise[:, 0] / (6_378_137.0 * np.cos(np.radians(lat))))
        true_offset = rng.uniform(-2.0, 2.0)
        result = estimate_gnss_offset("clip.mp4", ppk_trajectory.t_utc[200] + t - true_offset, noisy_lat, noisy_lon,
                                      speed, ppk_trajectory, receiver_sigma_m=3.0)
        normalised.append((result.time_offset_s - true_offset) / result.sigma_s)
    rms = float(np.sqrt(np.mean(np.square(normalised))))
    assert 0.7 < rms < 1.4, rms


def test_sync_cli_times_a_camera_clip_by_its_gnss(gopro_clip_with_clock_error, ppk_trajectory, tmp_path, capsys):
    from cli.main import main
    from core.trajectory.writers import write_rtklib_pos

    pos = write_rtklib_pos(tmp_path / "ppk.pos", ppk_trajectory)
    assert main(["sync", str(gopro_clip_with_clock_error.path), "--trajectory", str(pos),
                 "--time-source", "telemetry"]) == 0
    line = next(l for l in capsys.readouterr().out.splitlines() if "GX010043.MP4: offset" in l)
    assert "offset -0.300 s" in line and "(position, constrained)" in line
