"""Export on bad input and with the user's files (issue 8): errors before any JPEG, nothing clobbered."""
from __future__ import annotations

import csv
import os
import shutil

import numpy as np
import pytest

from cli.main import main
from core.errors import Cancelled, GeorigInputError
from core.export import export_frames
from core.progress import Progress
from core.rig import Rig
from exif_readers import XMP_READERS, read_records

# The session's rendered drive is shared: keep these tests on one xdist worker.
pytestmark = pytest.mark.xdist_group("export")


def _args(paths, outdir, *extra):
    return ["export", str(paths.videos["front"]), "--trajectory", str(paths.trajectory_pos), "--rig",
            str(paths.rig_json), "-o", str(outdir), *extra]


def test_trajectory_that_misses_the_video_is_an_error_before_any_jpeg(turn_drive, tmp_path, capsys):
    truth, paths = turn_drive
    outdir = tmp_path / "out"
    assert main(_args(paths, outdir, "--time-offset", "3600")) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "trajectory.pos" in err and "no frame can be georeferenced" in err and "--time-offset" in err
    assert not outdir.exists()
    outdir.mkdir()
    with pytest.raises(GeorigInputError):
        export_frames([paths.videos["front"]], truth.trajectory(), Rig.load(paths.rig_json), outdir,
                      time_offset_s=-3600.0)
    assert list(outdir.iterdir()) == []


def test_non_empty_output_folder_is_refused_and_left_untouched(turn_drive, tmp_path, capsys):
    _, paths = turn_drive
    outdir = tmp_path / "out"
    outdir.mkdir()
    keep = outdir / "front_000000.jpg"
    keep.write_bytes(b"the user's own file")
    os.utime(keep, (1e9, 1e9))
    assert main(_args(paths, outdir)) == 2
    err = capsys.readouterr().err
    assert "not empty" in err and "--overwrite" in err
    assert sorted(p.name for p in outdir.iterdir()) == ["front_000000.jpg"]
    assert keep.read_bytes() == b"the user's own file" and keep.stat().st_mtime == 1e9
    stale = outdir / "older_export_000001.jpg"
    stale.write_bytes(b"an image from an earlier export")
    assert main(_args(paths, outdir, "--overwrite")) == 0
    assert keep.read_bytes()[:2] == b"\xff\xd8"
    assert "1 JPEGs from an earlier export" in capsys.readouterr().err
    assert stale.read_bytes() == b"an image from an earlier export"  # overwrite never deletes
    assert not [p for p in outdir.iterdir() if p.name.startswith(".")]  # no temporary files left


def test_gap_frames_are_skipped_and_reported(turn_drive, tmp_path):
    truth, paths = turn_drive
    trajectory = truth.trajectory()
    gap = (trajectory.t_utc > truth.video_start_utc + 5.0) & (trajectory.t_utc < truth.video_start_utc + 8.0)
    result = export_frames([paths.videos["front"]], trajectory.select(~gap), Rig.load(paths.rig_json),
                           tmp_path / "out")
    skipped_times = np.array([s.utc_s for s in result.skipped]) - truth.video_start_utc
    assert len(result.skipped) >= 10 and all(s.reason == "in a trajectory gap" for s in result.skipped)
    assert skipped_times.min() > 4.9 and skipped_times.max() < 8.1
    assert result.frames_written + len(result.skipped) == 100
    with open(tmp_path / "out" / "frames.csv", newline="") as handle:
        assert len(list(csv.DictReader(handle))) == result.frames_written
    assert any("skipped" in w for w in result.warnings)


def test_truncated_video_exports_the_frames_before_the_damage(turn_drive, tmp_path):
    truth, paths = turn_drive
    from core.video.reader import probe
    from core.video.writer import faststart_copy

    whole = tmp_path / "whole.mp4"
    faststart_copy(paths.videos["front"], whole)
    cut = tmp_path / "videos" / "front.mp4"
    cut.parent.mkdir()
    data = whole.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.6)])
    info = probe(cut)
    assert info.damage and f"of the {probe(whole).frame_count} frames" in info.damage
    assert info.duration_s == pytest.approx(probe(whole).duration_s)  # the index's: the recording's duration
    end = truth.video_start_utc + info.duration_s  # the copy kept the file time of the whole recording
    os.utime(cut, (end, end))
    result = export_frames([cut], truth.trajectory(), Rig.load(paths.rig_json), tmp_path / "out")
    assert 40 <= result.frames_written < 100
    last = max(r.video_time_s for r in result.written)
    assert last < info.readable_duration_s < info.duration_s
    assert any(str(cut) in w and "truncated" in w for w in result.warnings)
    truth_c = truth.truth_at(truth.video_start_utc + np.array([r.video_time_s for r in result.written]))
    C = np.array([[r.easting, r.northing] for r in result.written])
    assert np.hypot(*(C - truth_c.cameras["front"].C_world[:, :2]).T).max() < 0.03


def test_truncated_video_without_its_index_is_a_clear_error(turn_drive, tmp_path, capsys):
    _, paths = turn_drive
    cut = tmp_path / "front.mp4"
    data = paths.videos["front"].read_bytes()
    cut.write_bytes(data[: len(data) // 2])  # the index (moov) is at the end: it is gone
    args = ["export", str(cut), "--trajectory", str(paths.trajectory_pos), "--rig", str(paths.rig_json), "-o",
            str(tmp_path / "out")]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert str(cut) in err and len(err.splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_cancel_leaves_the_output_as_it_was(turn_drive, tmp_path):
    truth, paths = turn_drive
    progress = Progress()
    written = []

    def on_update(done, total, label):
        if label == "exporting" and done >= 20:
            progress.token.cancel()
        written.append(done)

    progress.on_update = on_update
    with pytest.raises(Cancelled):
        export_frames([paths.videos["front"]], truth.trajectory(), Rig.load(paths.rig_json), tmp_path / "out",
                      progress=progress)
    assert max(written) >= 20  # the cancel came after frames were written (into the staging folder)
    assert list(tmp_path.iterdir()) == [], "a cancelled export leaves no folder, no staging, no temporary"


def test_bad_options_exit_2_with_one_line(turn_drive, tmp_path, capsys):
    _, paths = turn_drive
    for extra, needle in ((["--time-offset", "soon"], "--time-offset"), (["--camera", "roof"], "roof"),
                          (["--quality", "0"], "quality"), (["--crs", "EPSG:4326"], "not a projected CRS"),
                          (["--time-source", "filename", "--tz", "UTC"], "TeslaCam")):
        assert main(_args(paths, tmp_path / "out", *extra)) == 2, extra
        err = capsys.readouterr().err.strip()
        assert needle in err and len(err.splitlines()) == 1, err
        assert not (tmp_path / "out").exists()


def test_time_offset_auto_calls_the_sync_module_per_clip(turn_drive, tmp_path, capsys):
    """`--time-offset auto` goes to core.sync.offset (lazily); a clip it cannot sync is an error before any JPEG."""
    import importlib.util

    _, paths = turn_drive
    assert main(_args(paths, tmp_path / "out", "--time-offset", "auto")) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    if importlib.util.find_spec("core.sync.offset") is None:
        assert "--time-offset auto" in err
    else:  # the synthetic clip carries no Tesla telemetry to sync on
        assert "front.mp4" in err
    assert not (tmp_path / "out").exists()


def test_undistort_writes_pinhole_frames(turn_drive, tmp_path):
    import cv2

    truth, paths = turn_drive
    rig = Rig.load(paths.rig_json)
    plain = export_frames([paths.videos["front"]], truth.trajectory(), rig, tmp_path / "a", end=None)
    straight = export_frames([paths.videos["front"]], truth.trajectory(), rig, tmp_path / "b", undistort=True)
    assert plain.frames_written == straight.frames_written == 100
    name = plain.written[0].image
    a = cv2.imread(str(tmp_path / "a" / name), cv2.IMREAD_GRAYSCALE).astype(float)
    b = cv2.imread(str(tmp_path / "b" / name), cv2.IMREAD_GRAYSCALE).astype(float)
    assert a.shape == b.shape
    # Barrel distortion moves the corners most, the centre least.
    centre = np.abs(a[100:140, 140:180] - b[100:140, 140:180]).mean()
    corner = np.abs(a[200:, :40] - b[200:, :40]).mean()
    assert corner > 2 * centre


def test_start_end_window_limits_the_frames(turn_drive, tmp_path):
    import datetime as dt

    truth, paths = turn_drive
    start = dt.datetime.fromtimestamp(truth.video_start_utc + 5.0, dt.timezone.utc).isoformat()
    end = dt.datetime.fromtimestamp(truth.video_start_utc + 9.0, dt.timezone.utc).isoformat()
    result = export_frames([paths.videos["front"]], truth.trajectory(), Rig.load(paths.rig_json),
                           tmp_path / "out", start=start, end=end)
    times = np.array([r.utc_s for r in result.written]) - truth.video_start_utc
    assert result.frames_written == 21 and times.min() >= 4.98 and times.max() <= 9.02


@pytest.mark.parametrize("reader", XMP_READERS)
def test_trajectory_without_sigmas_gets_typical_accuracies_and_says_so(turn_drive, tmp_path, reader):
    from core.trajectory.model import Quality

    truth, paths = turn_drive
    trajectory = truth.trajectory()
    trajectory.sigma_h[:] = np.nan
    trajectory.sigma_v[:] = np.nan
    trajectory.quality[:] = int(Quality.SINGLE)
    result = export_frames([paths.videos["front"]], trajectory, Rig.load(paths.rig_json), tmp_path / "out",
                           end=None)
    assert any("no accuracy" in w for w in result.warnings)
    jpeg = tmp_path / "out" / result.written[0].image
    record = read_records([jpeg], reader)[jpeg.name]
    assert record["XMP:GPSXYAccuracy"] == 3.0 and record["XMP:GPSZAccuracy"] == 5.0
    assert record["EXIF:GPSHPositioningError"] == 3


def test_calibration_of_another_size_is_scaled_or_refused(turn_drive, tmp_path):
    from core.camera import CameraModel
    from core.fileio import atomic_write_json

    truth, paths = turn_drive
    model = CameraModel.load(paths.calibrations["front"])
    rig = Rig.load(paths.rig_json)
    for size, ok in (((640, 480), True), ((640, 360), False)):
        K = model.K.copy()
        K[0] *= size[0] / 320
        K[1] *= size[1] / 240
        calib = atomic_write_json(tmp_path / f"{size[0]}x{size[1]}.json", {
            "format": "georig-calibration", "version": 1,
            **CameraModel(model.model, size, K, model.dist).to_dict()})
        rig.cameras[0].calibration = calib
        outdir = tmp_path / f"out{size[1]}"
        if ok:
            result = export_frames([paths.videos["front"]], truth.trajectory(), rig, outdir)
            assert result.frames_written == 100 and any("scaled" in w for w in result.warnings)
        else:
            with pytest.raises(GeorigInputError, match="aspect ratio"):
                export_frames([paths.videos["front"]], truth.trajectory(), rig, outdir)
            assert not outdir.exists()


def test_clips_with_the_same_name_in_two_folders_keep_all_their_frames(turn_drive, tmp_path):
    truth, paths = turn_drive
    for day in ("day1", "day2"):
        (tmp_path / day).mkdir()
        shutil.copy2(paths.videos["front"], tmp_path / day / "front.mp4")  # keeps the mtime
    result = export_frames([tmp_path / "day1" / "front.mp4", tmp_path / "day2" / "front.mp4"], truth.trajectory(),
                           Rig.load(paths.rig_json), tmp_path / "out", end=None)
    names = [r.image for r in result.written]
    assert len(names) == len(set(names)) == 200
    assert len(list((tmp_path / "out").glob("*.jpg"))) == 200


def test_the_unit_of_work_runs_in_another_process(turn_drive, tmp_path):
    """A `ClipJob` pickles and `export_clip` runs it elsewhere (what a cluster engine such as Dask would do)."""
    import multiprocessing
    import pickle
    from concurrent.futures import ProcessPoolExecutor

    from core.export.plan import plan_clip
    from core.export.worker import export_clip
    from core.georef.interpolate import TrajectoryInterpolator
    from core.timing.frame_times import clip_start_utc
    from core.video.reader import probe

    truth, paths = turn_drive
    rig = Rig.load(paths.rig_json)
    info = probe(paths.videos["front"])
    interpolator = TrajectoryInterpolator(truth.trajectory(), truth.crs)
    (tmp_path / "out").mkdir()
    plan = plan_clip(info, rig.cameras[0], clip_start_utc(info), 0.0, interpolator, tmp_path / "out", 1.0,
                     camera_model=rig.cameras[0].camera_model())
    job = pickle.loads(pickle.dumps(plan.job))
    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as pool:
        outcome = pool.submit(export_clip, job).result()
    assert len(outcome.written) == 20 and not outcome.skipped
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(r.image for r in outcome.written)
