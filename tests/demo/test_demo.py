"""The embedded demo end to end: `georig demo` builds the survey, runs the workflow and states its accuracy.

The quick scale (640x480, 8 s drive) keeps this test short; the full demo is the same code at 1280x960 / 20 s.
"""
import pytest

from core.demo import QUICK, ensure_demo_dataset, run_demo
from exif_readers import XMP_READERS, read_records


@pytest.fixture(scope="module")
def quick_demo(tmp_path_factory):
    folder = tmp_path_factory.mktemp("demo")
    return run_demo(folder, scale=QUICK)


@pytest.mark.slow
def test_demo_reaches_the_truth(quick_demo):
    r = quick_demo
    assert r.calibration_rmse_px < 0.3
    assert r.calibration_vs_truth_px < 0.5
    assert r.pnp_images >= 5 and r.pnp_position_error_m < 0.10
    assert r.nominal_attitude_error_deg > 2.5          # the nominal rig's 3 deg pitch error is visible ...
    assert r.rig_boresight_error_deg < 0.15            # ... and the rig solve removes it
    assert r.rig_lever_error_m < 0.05
    assert abs(r.rig_time_offset_s) < 0.01
    assert r.frames_exported == 40                     # 8 s at 5 fps
    assert r.export_h_error_m < 0.03 and r.export_v_error_m < 0.05
    assert r.nominal_utc_error_s < 0.0006               # Eq. 5 from the mtime, frames.csv keeps milliseconds
    # the solved clock offset is applied on re-export: its estimation error is the only new timing error
    assert r.export_utc_error_s < abs(r.rig_time_offset_s) + 0.0006


@pytest.mark.slow
@pytest.mark.parametrize("reader", XMP_READERS)
def test_demo_jpegs_read_back_with_independent_readers(quick_demo, reader):
    jpegs = sorted(quick_demo.export_dir.glob("*.jpg"))
    for entry in read_records([jpegs[0], jpegs[-1]], reader).values():
        latitude = entry["EXIF:GPSLatitude"] * (1 if entry["EXIF:GPSLatitudeRef"] == "N" else -1)
        longitude = entry["EXIF:GPSLongitude"] * (1 if entry["EXIF:GPSLongitudeRef"] == "E" else -1)
        assert 40.0 < latitude < 40.01 and -83.03 < longitude < -83.0
        assert 150 < entry["EXIF:GPSAltitude"] < 250     # above EGM96: ellipsoidal + 34.4 m at the demo site
        assert 0 <= entry["EXIF:GPSImgDirection"] < 360
        assert "XMP:Yaw" not in entry                    # no angles where OpenSfM and ODM misread them


@pytest.mark.slow
def test_demo_clip_carries_tesla_sei_that_syncs_to_zero(quick_demo):
    """Every frame of the drive clip has Tesla SEI; matched with the .pos it gives the demo's exact clock (0)."""
    from core.sync.offset import estimate_clip_offset
    from core.tesla.sei import read_sei
    from core.timing.frame_times import clip_start_utc, frame_times_utc
    from core.trajectory import read_trajectory
    from core.video.reader import probe

    dataset = ensure_demo_dataset(quick_demo.folder, scale=QUICK)   # reused, not rebuilt
    track = read_sei(dataset.drive_video)
    assert len(track) > 0 and track.has_sei.all()
    assert set(track["gear_state"]) == {1}                          # D
    info = probe(dataset.drive_video)
    times = frame_times_utc(info, clip_start_utc(info, "mtime"))    # Eq. 5: the demo's clip clock is exact
    result = estimate_clip_offset(dataset.drive_video, times, read_trajectory(dataset.trajectory_pos))
    assert result.verdict == "constrained"
    assert abs(result.time_offset_s) < 0.010
    assert result.sigma_s < 0.010
