"""Bad input: no board anywhere, a corrupt image among good ones, a wrong board, failing fisheye views."""
from __future__ import annotations

import shutil

import cv2
import numpy as np
import pytest

from calibration_truth import BOARD, FISHEYE_TRUTH, PINHOLE_TRUTH, SQUARE_M
from cli.main import main
from core.calibration import calibrate, solve as solve_module
from core.calibration.board import board_object_points
from core.errors import GeorigInputError
from core.progress import Progress


def test_no_board_in_any_image_is_one_clear_error(tmp_path):
    rng = np.random.default_rng(0)
    for k in range(3):
        cv2.imwrite(str(tmp_path / f"empty{k}.png"), rng.integers(0, 255, (240, 320), dtype=np.uint8))
    with pytest.raises(GeorigInputError, match=r"no 9x6 board found in any of the 3 images/frames.*INNER"):
        calibrate([tmp_path], (9, 6), 0.025)


@pytest.mark.parametrize("board,message", [("12x9", "no 12x9 board found"),
                                           # OpenCV finds a 7x5 sub-grid of the 9x6 board in one image
                                           ("7x5", "found in only 1 of 13")])
def test_wrong_board_size_exits_2_with_one_line(real_data, capsys, tmp_path, board, message):
    status = main(["calibrate", str(real_data / "opencv_left"), "--board", board, "--square", "0.025",
                   "-o", str(tmp_path / "c.json"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and message in err[0] and "INNER" in err[0]
    assert not (tmp_path / "c.json").exists()


def test_corrupt_image_among_good_ones_is_skipped_with_a_warning(real_data, tmp_path):
    for path in sorted((real_data / "opencv_left").glob("left0[1-8].jpg")):
        shutil.copy(path, tmp_path / path.name)
    good = (tmp_path / "left01.jpg").read_bytes()
    (tmp_path / "left00_truncated.jpg").write_bytes(good[:200])
    (tmp_path / "left00_garbage.jpg").write_bytes(b"\x00not a jpeg" * 100)
    progress = Progress()
    result = calibrate([tmp_path], (9, 6), 0.025, progress=progress, cross_validate=False)
    assert result.n_used == 8
    for name in ("left00_truncated.jpg", "left00_garbage.jpg"):
        assert any(name in w and "skipped" in w for w in progress.warnings)
        view = next(v for v in result.views if v.label == name)
        assert view.status == "rejected" and "unreadable" in view.reason
    assert result.rejection_counts() == {"unreadable": 2}


def test_missing_file_and_unknown_type(tmp_path):
    with pytest.raises(GeorigInputError, match="file not found"):
        calibrate([tmp_path / "nope.jpg"], (9, 6), 0.025)
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(GeorigInputError, match="not an image or a video"):
        calibrate([tmp_path / "notes.txt"], (9, 6), 0.025)


@pytest.mark.parametrize("board,square", [((6, 6), 0.02), ((1, 5), 0.02), ((9, 6), 0.0)])
def test_impossible_board_is_refused(board, square, real_data):
    with pytest.raises(GeorigInputError):
        calibrate([real_data / "opencv_left"], board, square)


def _fisheye_views(n=10):
    from core.synthetic.checkerboard import CheckerboardRenderer, diverse_poses

    renderer = CheckerboardRenderer.__new__(CheckerboardRenderer)  # poses and truth only: no ray map needed
    renderer.camera, renderer.board_size, renderer.square_m = FISHEYE_TRUTH, BOARD, SQUARE_M
    renderer.object_points = board_object_points(BOARD, SQUARE_M)
    poses = diverse_poses(renderer, n, np.random.default_rng(5), size_range=(0.2, 0.32))
    return [renderer.corners_px(R, t) for R, t in poses]


def test_fisheye_view_breaking_init_extrinsics_is_named_and_dropped():
    image_points = _fisheye_views()
    image_points[3] = np.column_stack([np.linspace(100, 500, 54), np.full(54, 300.0)])  # a board seen as a line
    obj = [board_object_points(BOARD, SQUARE_M)] * len(image_points)
    sol = solve_module.solve("fisheye", obj, image_points, FISHEYE_TRUTH.image_size)
    assert [v for v, _ in sol.dropped_views] == [3]
    assert "initial pose" in sol.dropped_views[0][1]
    assert sol.rmse_px < 0.01
    assert sol.K[0, 0] == pytest.approx(270.0, abs=0.1)


def test_fisheye_ill_conditioned_view_named_by_opencv_is_dropped(monkeypatch):
    image_points = _fisheye_views()
    obj = [board_object_points(BOARD, SQUARE_M)] * len(image_points)
    real = solve_module._fisheye_calibrate
    calls = {"n": 0}

    def failing_once(objs, imgs, size, flags, initial=None):
        calls["n"] += 1
        if calls["n"] == 1:
            raise cv2.error("OpenCV(5.1.0) fisheye.cpp:1 error: (-3:Internal error) CALIB_CHECK_COND - "
                            "Ill-conditioned matrix for input array 4 in function 'CalibrateExtrinsics'")
        return real(objs, imgs, size, flags, initial)

    monkeypatch.setattr(solve_module, "_fisheye_calibrate", failing_once)
    sol = solve_module.solve("fisheye", obj, image_points, FISHEYE_TRUTH.image_size, robust=False)
    assert sol.dropped_views[0][0] == 4 and "Ill-conditioned matrix for input array 4" in sol.dropped_views[0][1]
    assert 4 not in sol.views and len(sol.views) == len(image_points) - 1


def test_images_of_different_sizes_are_refused_naming_the_odd_one(real_data, tmp_path):
    for path in sorted((real_data / "opencv_left").glob("left0[1-4].jpg")):
        shutil.copy(path, tmp_path / path.name)
    image = cv2.imread(str(real_data / "opencv_left" / "left05.jpg"))
    cv2.imwrite(str(tmp_path / "left05_big.jpg"), cv2.resize(image, (800, 600)))
    with pytest.raises(GeorigInputError, match=r"left05_big.jpg: image size 800x600 differs from 640x480"):
        calibrate([tmp_path], (9, 6), 0.025)


def test_cancel_stops_detection(real_data):
    from cancelling import progress_cancelled_after
    from core.errors import Cancelled

    progress, seen = progress_cancelled_after(3)
    with pytest.raises(Cancelled):
        calibrate([real_data / "opencv_left"], (9, 6), 0.025, progress=progress)
    assert max(seen) == 3


def test_blurred_views_are_set_aside_relative_to_the_others(pinhole_views):
    from core.calibration.detect import detect_board
    from core.calibration.pipeline import solve_views

    _, views = pinhole_views
    detections = [detect_board(img, BOARD, label=f"v{k}") for k, img in enumerate(views.images[:12])]
    blurry = detect_board(cv2.GaussianBlur(views.images[12], (0, 0), 3.0), BOARD, label="blurry")
    assert blurry.found and blurry.edge_width_px > 7.0
    result = solve_views(detections + [blurry], BOARD, SQUARE_M, "pinhole", cross_validate=False)
    assert result.views[-1].status == "rejected" and "blurred" in result.views[-1].reason
    # A camera that is soft everywhere keeps its views.
    soft = [detect_board(cv2.GaussianBlur(img, (0, 0), 2.5), BOARD, label=f"s{k}")
            for k, img in enumerate(views.images[:12])]
    found = [d for d in soft if d.found]
    assert len(found) >= 10 and min(d.edge_width_px for d in found) > 6.0  # all beyond the absolute limit
    assert solve_views(soft, BOARD, SQUARE_M, "pinhole", cross_validate=False).n_used == len(found)


def test_small_squares_lost_at_detection_size_are_found_at_full_resolution(pinhole_views, tmp_path):
    """Video frames are searched only at the fast size; when that finds too little, the search is redone."""
    from core.calibration.detect import DetectorSettings

    folder, _ = pinhole_views
    progress = Progress()
    tiny = DetectorSettings(find_max_side=100, retry_max_side=None)  # 9x6 corners cannot be found in 100 px
    result = calibrate([folder], BOARD, SQUARE_M, detector=tiny, progress=progress, cross_validate=False)
    assert result.n_found == 24
    assert any("searching again at full resolution" in w for w in progress.warnings)


def test_a_frame_that_hangs_the_detector_is_skipped_after_the_timeout(monkeypatch):
    import threading

    from core.calibration import detect, track

    release = threading.Event()
    real = detect.detect_board

    def slow_on_frame_1(image, board_size, settings, label, *rest, **options):
        if label == "f1":
            release.wait(30.0)  # stands in for OpenCV's quad search running for minutes
        return real(image, board_size, settings, label, *rest, **options)

    monkeypatch.setattr(track, "detect_board", slow_on_frame_1)
    image = np.full((60, 80), 128, np.uint8)
    frames = [({"label": f"f{k}", "source": "clip.mp4", "frame_index": k}, image) for k in range(4)]
    settings = detect.DetectorSettings(frame_timeout_s=2.0)
    try:
        results = list(track.detect_many(frames, BOARD, settings, workers=2))
    finally:
        release.set()
    assert [d.label for d in results] == ["f0", "f1", "f2", "f3"]
    assert "longer than 2 s" in results[1].reason
    assert all(d.reason == "no board found" for d in (results[0], results[2], results[3]))


def test_a_video_part_that_hangs_the_detector_ends_there_and_the_next_part_is_read(monkeypatch):
    """A part of a clip decoded in parts (its own thread decodes and tracks it): the frame that hangs is
    reported as timed out, that part ends there, and the next part comes back whole, in order."""
    import threading

    from core.calibration import detect, track

    release = threading.Event()
    real = detect.detect_board

    def slow_on_a1(image, board_size, settings, label, *rest, **options):
        if label == "a1":
            release.wait(30.0)
        return real(image, board_size, settings, label, *rest, **options)

    monkeypatch.setattr(track, "detect_board", slow_on_a1)
    image = np.full((60, 80), 128, np.uint8)

    def part(name, count):  # candidates 0.5 s apart: each searched (no board: no track)
        for k in range(count):
            yield {"label": f"{name}{k}", "source": "clip.mp4", "frame_index": k, "t_video_s": 0.5 * k,
                   "track": k > 0, "candidate": True}, image

    items = [({"label": f"clip.mp4 part {n}", "source": "clip.mp4", "chain": n, "part": part(name, 4)}, None)
             for n, name in enumerate("ab")]
    settings = detect.DetectorSettings(frame_timeout_s=2.0)
    try:
        results = list(track.detect_many(items, BOARD, settings, workers=2))
    finally:
        release.set()
    assert [d.label for d in results] == ["a0", "a1", "b0", "b1", "b2", "b3"]
    assert "longer than 2 s" in results[1].reason
    assert all(d.reason == "no board found" for d in results if d.label != "a1")


def test_a_board_view_that_breaks_the_fisheye_solve_is_reported_in_the_result(fisheye_views):
    from core.calibration.detect import detect_board
    from core.calibration.pipeline import solve_views

    _, views = fisheye_views
    detections = [detect_board(img, BOARD, label=f"v{k}") for k, img in enumerate(views.images[:12])]
    broken = detect_board(views.images[12], BOARD, label="broken")
    broken.corners = np.column_stack([np.linspace(100, 500, 54), np.full(54, 300.0)])  # collapsed to a line
    result = solve_views(detections + [broken], BOARD, SQUARE_M, "fisheye", cross_validate=False)
    assert result.views[-1].status == "dropped" and "fisheye solve" in result.views[-1].reason
    assert result.n_used == 12 and result.rejection_counts() == {"fisheye solve failure": 1}


def test_the_computation_takes_frames_and_the_file_wrapper_only_reads(pinhole_views):
    """Issue 17: `calibrate_frames` calibrates images held in memory (no file behind them) to the result the
    files give through `sources.calibrate`; a one-shot stream gets no second, full-resolution pass."""
    from core.calibration import calibrate_frames
    from core.calibration.detect import DetectorSettings
    from core.calibration.diagnostics import projection_difference

    folder, views = pinhole_views
    frames = [({"label": f"view{k:02d}.png", "source": "rendered in memory", "frame_index": None,
                "t_video_s": None}, image) for k, image in enumerate(views.images)]
    from_memory = calibrate_frames(frames, BOARD, SQUARE_M, cross_validate=False)
    from_files = calibrate([folder], BOARD, SQUARE_M, cross_validate=False)
    assert from_memory.n_used == from_files.n_used >= 20
    np.testing.assert_allclose(from_memory.camera.K, from_files.camera.K, rtol=0, atol=1e-6)
    grid = np.stack(np.meshgrid(np.arange(40, 760, 40.0), np.arange(40, 560, 40.0)), -1).reshape(-1, 2)
    assert np.nanpercentile(projection_difference(from_memory.camera, PINHOLE_TRUTH, grid), 95) < 0.1  # px (0.025 measured)
    tiny = DetectorSettings(find_max_side=100, retry_max_side=None)  # nothing found at 100 px
    with pytest.raises(GeorigInputError, match="no 9x6 board found in any of the 24"):
        calibrate_frames(iter(frames), BOARD, SQUARE_M, detector=tiny, cross_validate=False)
