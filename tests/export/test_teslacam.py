"""A TeslaCam folder: clips matched to rig cameras by suffix, consecutive clips in order, per-camera lever arms."""
from __future__ import annotations

import shutil

import numpy as np
import pytest

from core.export import export_frames
from core.rig import Rig
from tests.export.conftest import teslacam_tree_from

# The session's rendered drive is shared: keep these tests on one xdist worker.
pytestmark = pytest.mark.xdist_group("export")


def test_teslacam_folder_export(teslacam_folder, tmp_path):
    truth, folder, parts = teslacam_folder
    rig = Rig.load(parts[0].rig_json)
    result = export_frames([folder], truth.trajectory(), rig, tmp_path / "out", fps=5)
    assert [c.camera for c in result.clips] == ["front", "front", "back", "back"]
    starts = [c.start_utc for c in result.clips]
    assert starts[1] - starts[0] == np.float64(starts[1] - starts[0]) and abs(starts[1] - starts[0] - 4.0) < 0.01
    assert result.frames_written == 4 * 20
    for camera in ("front", "back"):
        records = [r for r in result.written if r.camera == camera]
        times = np.array([r.utc_s for r in records])
        assert np.all(np.diff(times) > 0)
        sample = truth.truth_at(times)
        C = np.array([[r.easting, r.northing, r.height_m] for r in records])
        C_true = sample.cameras[camera].C_world
        assert np.hypot(*(C - C_true)[:, :2].T).max() < 0.03
        assert np.abs(C - C_true)[:, 2].max() < 0.05
        direction = np.array([r.img_direction_deg for r in records])
        expected = sample.heading_true_deg + (180.0 if camera == "back" else 0.0)
        assert np.abs((direction - expected + 180.0) % 360.0 - 180.0).max() < 0.5
    # The two cameras' lever arms differ by ~3 m: the centres of simultaneous frames are that far apart.
    front = {round(r.utc_s, 2): r for r in result.written if r.camera == "front"}
    back = {round(r.utc_s, 2): r for r in result.written if r.camera == "back"}
    common = sorted(set(front) & set(back))
    assert common
    gaps = [np.hypot(front[t].easting - back[t].easting, front[t].northing - back[t].northing) for t in common]
    assert abs(np.mean(gaps) - np.hypot(1.85 + 1.10, 0.15)) < 0.03


def test_camera_option_and_filename_time_source(teslacam_folder, tmp_path):
    truth, folder, parts = teslacam_folder
    rig = Rig.load(parts[0].rig_json)
    result = export_frames([folder], truth.trajectory(), rig, tmp_path / "out", camera="back",
                           time_source="filename", tz="America/New_York")
    assert {c.camera for c in result.clips} == {"back"} and len(result.clips) == 2
    # File names have whole seconds; the clips started 0.137 s later, so the file-name times are 137 ms early:
    # the poses are those of 137 ms before the frames (1.5 m at 11.2 m/s) until the offset is given.
    C = np.array([[r.easting, r.northing] for r in result.written])
    sample = truth.truth_at(np.array([r.utc_s for r in result.written]) + 0.137)
    error = np.hypot(*(C - sample.cameras["back"].C_world[:, :2]).T)
    assert np.all(np.abs(error - 11.2 * 0.137) < 0.05)
    fixed = export_frames([folder], truth.trajectory(), rig, tmp_path / "fixed", camera="back",
                          time_source="filename", tz="America/New_York", time_offset_s={"back": 0.137})
    assert all(abs(c.time_offset_s - 0.137) < 1e-9 for c in fixed.clips)
    C = np.array([[r.easting, r.northing] for r in fixed.written])
    sample = truth.truth_at(np.array([r.utc_s for r in fixed.written]))
    assert np.hypot(*(C - sample.cameras["back"].C_world[:, :2]).T).max() < 0.03


def test_manual_time_is_for_one_clip(teslacam_folder, tmp_path):
    from core.errors import GeorigInputError

    truth, folder, parts = teslacam_folder
    with pytest.raises(GeorigInputError, match="manual"):
        export_frames([folder], truth.trajectory(), Rig.load(parts[0].rig_json), tmp_path / "out",
                      time_source="manual", start="2024-06-12T15:30:00.137Z")
    one = sorted(folder.glob("*-front.mp4"))[0]
    result = export_frames([one], truth.trajectory(), Rig.load(parts[0].rig_json), tmp_path / "one",
                           time_source="manual", start="2024-06-12T15:30:00.137Z")
    true_times = parts[0].frame_times_utc["front"]
    assert max(abs(r.utc_s - true_times[r.frame_index]) for r in result.written) < 0.002


def test_whole_teslacam_tree_exports_in_one_call(teslacam_folder, tmp_path):
    """A TeslaCam folder as the car writes it: RecentClips plus an event folder holding a copy of the same clips,
    and a camera the rig lacks. One call exports every rig camera's clips once, in order; the rest is reported."""
    truth, flat, parts = teslacam_folder
    root = tmp_path / "TeslaCam"
    recent, event = teslacam_tree_from(flat, root)
    extra = sorted(flat.glob("*-front.mp4"))[0]
    shutil.copy2(extra, recent / extra.name.replace("-front", "-left_pillar"))
    (event / "event.json").write_text('{"timestamp": "2024-06-12T11:30:05", "reason": "user_interaction_honk"}')
    warnings = []
    from core.progress import Progress

    result = export_frames([root], truth.trajectory(), Rig.load(parts[0].rig_json), tmp_path / "out", fps=5,
                           progress=Progress(on_warning=warnings.append))
    assert [c.camera for c in result.clips] == ["front", "front", "back", "back"]
    assert result.frames_written == 4 * 20
    assert any("left_pillar" in w and "not in the rig" in w for w in warnings)
    assert any("saved twice" in w for w in warnings)
