"""The Qt-free rules under the app's survey day, each against a truth built by hand: how survey files sort into
cameras and the time source they suggest, which frames should see which GCP (pinhole geometry worked out on
paper), when measured points are stale, rig validation, the gap threshold of a slow GNSS file, the CRS
choices, and importing an OpenCV calibration."""
from __future__ import annotations

import datetime as dt
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from core.camera import CameraModel
from core.measure.frames import FramePose, FrameTable
from core.pose.gcps import GcpSet

# the camera at the origin looking north, level: camera x = east, y = down, z = north
R_WORLD_CAMERA_NORTH = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
PINHOLE = CameraModel("pinhole", (640, 480), np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]]), np.zeros(5))


def _frame(image: str, north_m: float = 0.0) -> FramePose:
    return FramePose(image=image, camera="front", video="v.mp4", t_utc=0.0, C_world=np.array([0.0, north_m, 0.0]),
                     R_world_camera=R_WORLD_CAMERA_NORTH, sigma_h_m=0.01, sigma_v_m=0.02, sigma_attitude_deg=np.nan,
                     sigma_time_s=np.nan)


def test_gcps_are_predicted_where_the_pinhole_puts_them_and_only_when_visible():
    from core.pose.frame_choice import frames_seeing, frames_seeing_gcps, predicted_pixels

    gcps = GcpSet(points={"ahead": np.array([1.0, 10.0, -0.5]), "behind": np.array([0.0, -10.0, 0.0]),
                          "far": np.array([0.0, 100.0, 0.0]), "aside": np.array([10.0, 5.0, 0.0])}, crs="EPSG:32617")
    uv = predicted_pixels(_frame("a.jpg"), PINHOLE, gcps)
    assert set(uv) == {"ahead"}
    assert np.allclose(uv["ahead"], [320 + 500 * 1 / 10, 240 + 500 * 0.5 / 10])   # (370, 265) by hand
    # 95 m further north "far" is 5 m ahead, and "ahead" is behind
    frames = [_frame("a.jpg"), _frame("b.jpg", 95.0)]
    table = FrameTable(path=Path("frames.csv"), crs="EPSG:32617", frames=frames, by_image={f.image: f for f in frames})
    assert [name for name, _ in frames_seeing(table, PINHOLE, gcps, "far")] == ["b.jpg"]
    assert frames_seeing_gcps(table, PINHOLE, gcps, min_points=1) == ["a.jpg", "b.jpg"]
    assert frames_seeing_gcps(table, PINHOLE, gcps, min_points=2) == []


def test_survey_files_sort_into_cameras_and_the_clock_suggests_a_time_source(tmp_path):
    from core.errors import GeorigInputError
    from core.project.survey import propose_time_source, scan_survey

    tesla = tmp_path / "TeslaCam" / "SavedClips" / "2024-06-12_15-30-00"
    tesla.mkdir(parents=True)
    for camera in ("front", "back"):
        (tesla / f"2024-06-12_15-29-00-{camera}.mp4").write_bytes(b"")
    (tmp_path / "left.mp4").write_bytes(b"")
    frames = tmp_path / "side_frames"
    frames.mkdir()
    (frames / "0001.jpg").write_bytes(b"")
    scan = scan_survey([tmp_path / "TeslaCam", tmp_path / "left.mp4", frames])
    assert [(c.camera, c.kind, c.teslacam) for c in scan.clips] == [
        ("back", "video", True), ("front", "video", True), ("left", "video", False), ("side_frames", "frames", False)]
    assert scan.cameras == ["back", "front", "left", "side_frames"] and len(scan.videos) == 3
    with pytest.raises(GeorigInputError):
        scan_survey([tmp_path / "nothing here"])

    def info(mtime, created=None):
        return SimpleNamespace(mtime_utc=mtime, creation_time=created)

    assert propose_time_source([info(1718206208.109)], teslacam=True)[0] == "mtime"          # sub-second file time
    assert propose_time_source([info(1718206208.0)], teslacam=True)[0] == "filename"         # FAT32: whole seconds
    created = dt.datetime(2024, 6, 12, tzinfo=dt.timezone.utc)
    assert propose_time_source([info(1718206208.0, created)], teslacam=False)[0] == "container"
    assert propose_time_source([info(1718206208.0)], teslacam=False)[0] == "manual"


def test_measured_points_go_stale_when_the_rig_or_the_export_changes(tmp_path):
    from core.measure.provenance import Provenance, stale_reasons

    rig, frames = tmp_path / "rig.json", tmp_path / "frames.csv"
    rig.write_text('{"a": 1}')
    frames.write_text("image\n1.jpg\n")
    measured = Provenance.of(rig, frames)
    assert stale_reasons(measured, Provenance.of(rig, frames)) == []
    frames.write_text("image\n1.jpg\n")   # written again, same bytes: still current
    assert stale_reasons(measured, Provenance.of(rig, frames)) == []
    solved = tmp_path / "rig_solved.json"
    solved.write_text('{"a": 2}')
    assert "rig_solved.json" in stale_reasons(measured, Provenance.of(solved, frames))[0]
    rig.write_text('{"a": 3}')
    assert "edited" in stale_reasons(measured, Provenance.of(rig, frames))[0]
    frames.write_text("image\n2.jpg\n")
    assert any("frames.csv" in r for r in stale_reasons(measured, Provenance.of(rig, frames)))


def test_rig_problems_catch_unit_slips_duplicates_and_missing_calibrations(tmp_path):
    from core.rig import Rig, RigCamera, rig_problems

    good = RigCamera("front", calibration=None, lever_arm_m=np.array([1.88, -0.17, -0.375]))
    assert rig_problems(Rig([good]), need_calibration=False) == []
    assert "no calibration" in rig_problems(Rig([good]))[0]
    slip = RigCamera("front", lever_arm_m=np.array([188.0, -17.0, -37.5]))
    assert "longer than 10 m" in rig_problems(Rig([slip]), need_calibration=False)[0]
    twice = rig_problems(Rig([good, RigCamera("front")]), need_calibration=False)
    assert any("2 times" in p for p in twice)
    tilted = RigCamera("front", boresight_deg={"yaw": 0.0, "pitch": 95.0, "roll": 0.0})
    assert "pitch" in rig_problems(Rig([tilted]), need_calibration=False)[0]
    gone = RigCamera("front", calibration=tmp_path / "missing.json")
    assert "does not exist" in rig_problems(Rig([gone]), need_calibration=False)[0]


def test_a_slow_gnss_file_has_no_gaps_between_its_regular_epochs():
    from core.trajectory.summary import gap_threshold_s

    assert gap_threshold_s(np.arange(0.0, 10.0, 0.2)) == 1.0        # 5 Hz: the 1 s default
    slow = np.arange(0.0, 185.0, 5.0)                                 # a 0.2 Hz GPX logger: 37 epochs
    assert gap_threshold_s(slow) == 7.5
    assert int(np.sum(np.diff(slow) > gap_threshold_s(slow))) == 0
    lost = np.concatenate([slow, [200.0]])                            # one epoch lost: 15 s
    assert int(np.sum(np.diff(lost) > gap_threshold_s(lost))) == 1


def test_the_crs_picker_finds_utm_17n_by_name_and_code():
    from core.geo.crs import crs_choices

    choices = dict(crs_choices())
    assert choices["EPSG:32617"] == "WGS 84 / UTM zone 17N \u2014 EPSG:32617"
    assert "EPSG:4326" in choices and len(choices) > 5000


def test_an_opencv_yaml_calibration_is_imported_as_georig_json(tmp_path):
    from core.calibration.formats import import_calibration, write_opencv_yaml

    yaml = write_opencv_yaml(tmp_path / "front.yml", PINHOLE, rmse_px=0.2)
    before = yaml.read_bytes()
    imported = import_calibration(yaml, tmp_path / "front.calib.json")
    camera = CameraModel.load(imported)
    assert np.allclose(camera.K, PINHOLE.K) and camera.image_size == (640, 480)
    assert yaml.read_bytes() == before                                 # the user's file is left as it was
    assert import_calibration(imported, tmp_path / "other.json") == imported   # Georig JSON: used as it is
