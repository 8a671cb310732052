"""Board tracking between searched video frames (core/calibration/track.py), on rendered frames with true corners.

The frames are rendered in memory (the checkerboard renderer, independent of the tracker) along a hand-held-like
path: the board sweeps across the image at up to half a square per frame, turns and tilts. Into that path go the
things a tracker must not paper over: a cut (the board jumps elsewhere from one frame to the next) and frames
without the board. Each tracked corner is checked against the renderer's true corner.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from calibration_truth import BOARD, PINHOLE_TRUTH, SQUARE_M
from core.calibration.detect import corner_spacing, detect_board
from core.calibration.track import NOT_SEARCHED, SEARCH_RETRY_S, detect_many, run_chain
from core.synthetic.checkerboard import CheckerboardRenderer

FPS = 30.0


def _pose(t_s: float, phase: float = 0.0):
    """A board 0.45-0.6 m away sweeping left-right and up-down, rolling and tilting (camera frame)."""
    R = Rotation.from_euler("xyz", [0.35 * np.sin(2.0 * t_s + phase), 0.3 * np.sin(1.4 * t_s + phase),
                                    0.4 * np.sin(1.6 * t_s + phase)]).as_matrix()
    centre = np.array([0.12 * np.sin(3.5 * t_s + phase), 0.07 * np.sin(2.6 * t_s + phase),
                       0.52 + 0.06 * np.sin(1.1 * t_s + phase)])
    board_centre = np.array([(BOARD[0] - 1) * SQUARE_M / 2, (BOARD[1] - 1) * SQUARE_M / 2, 0.0])
    return R, centre - R @ board_centre


@pytest.fixture(scope="module")
def clip():
    """90 frames (3 s at 30 fps): frames 0-44 one sweep, 45-59 the same path after a cut (phase jump), 60-64
    no board, 65-89 the sweep again. Returns (items, true corners (N, M, 2) or None per frame)."""
    renderer = CheckerboardRenderer(PINHOLE_TRUTH, BOARD, SQUARE_M)
    rng = np.random.default_rng(4)
    items, truth = [], []
    for k in range(90):
        t = k / FPS
        info = {"label": f"clip.mp4#{k}", "source": "clip.mp4", "frame_index": k, "t_video_s": t,
                "track": k % 30 != 0, "candidate": k % 3 == 0}
        if 60 <= k < 65:
            image = renderer.render(*_pose(t), rng, noise_sigma=1.5, blur_sigma=0.7)
            image[:] = image.mean().astype(np.uint8)  # the board out of the picture: an empty gray frame
            truth.append(None)
        else:
            R, t_board = _pose(t, phase=2.5 if 45 <= k < 60 else 0.0)
            image = renderer.render(R, t_board, rng, noise_sigma=1.5, blur_sigma=0.7)
            truth.append(renderer.corners_px(R, t_board))
        items.append((info, image))
    return items, truth


def test_the_board_moves_fast_enough_to_need_a_prediction(clip):
    """The path is a real test of the tracker: the board moves up to half a square (and more at the corners of
    the board) between frames, where cornerSubPix from the last position alone snaps onto neighbours."""
    _, truth = clip
    steps = [np.abs(truth[k + 1] - truth[k]).max() / np.median(corner_spacing(truth[k], BOARD))
             for k in range(44)]
    assert max(steps) > 0.3


def test_tracked_corners_land_on_the_true_corners_and_match_a_search(clip):
    items, truth = clip
    detections = run_chain(items[:45], BOARD)
    assert [d.frame_index for d in detections] == list(range(0, 45, 3))  # one per candidate, in order
    tracked = [d for d in detections if d.tracked and d.found]
    assert len(tracked) >= 12  # 14 tracked candidates: at most 2 lost and searched again
    for det in tracked:
        error = np.linalg.norm(det.corners - truth[det.frame_index], axis=1)
        assert np.median(error) < 0.1 and error.max() < 0.4, det.label
        searched = detect_board(items[det.frame_index][1], BOARD)
        assert np.abs(searched.corners - det.corners).max() < 0.1, det.label


def test_a_cut_and_an_empty_stretch_end_the_track_and_nothing_is_invented(clip):
    items, truth = clip
    detections = {d.frame_index: d for d in run_chain(items[30:90], BOARD)}
    after_cut = detections[45]
    assert not after_cut.tracked  # the track was lost at the cut and the frame searched again
    for k, det in detections.items():
        if truth[k] is None:
            assert not det.found and ("no board" in det.reason or det.reason == NOT_SEARCHED), det.label
        elif det.found:
            assert np.linalg.norm(det.corners - truth[k], axis=1).max() < 0.4, det.label
    assert all(detections[k].found for k in (45, 48, 51, 54, 57))  # the board after the cut, found and followed
    # and again once the search that waits after the empty frames is due: every candidate from then on
    first_back = min(k for k in range(63, 90, 3) if detections[k].found)
    assert (first_back - 60) / FPS <= SEARCH_RETRY_S + 3 / FPS + 1e-9
    assert all(detections[k].reason == NOT_SEARCHED for k in range(63, first_back, 3))
    assert all(detections[k].found for k in range(first_back, 90, 3))


def test_the_thread_pool_returns_the_runs_in_order_and_drops_nothing(clip):
    items, _ = clip
    pooled = list(detect_many(items, BOARD, workers=2))
    assert [d.frame_index for d in pooled] == list(range(0, 90, 3))
    chained = [det for start in (0, 30, 60) for det in run_chain(items[start:start + 30], BOARD)]
    for a, b in zip(pooled, chained):
        assert a.found == b.found and (not a.found or np.array_equal(a.corners, b.corners))


def test_the_stream_restores_opencvs_thread_count_also_when_stopped_early(clip):
    import cv2

    items, _ = clip
    before = cv2.getNumThreads()
    stream = detect_many(items, BOARD, workers=2)
    next(stream)
    assert cv2.getNumThreads() == 1  # the pool's threads are the parallelism
    stream.close()  # the caller stops (a cancel)
    assert cv2.getNumThreads() == before
    list(detect_many(items[:10], BOARD, workers=2))
    assert cv2.getNumThreads() == before


def test_searches_started_ahead_for_a_searching_tracker_give_the_same_detections(clip):
    """Every fourth frame (7.5 fps: the board jumps more than a square per frame, so the tracker searches nearly
    every frame and falls behind the feeding thread, which then starts the candidates' searches on the pool's
    other thread): the stream returns what the tracker alone finds."""
    items, truth = clip
    sparse = [({**info, "track": k > 0, "candidate": True}, image) for k, (info, image) in enumerate(items[::4])]
    alone = run_chain(sparse, BOARD)
    assert sum(not d.tracked for d in alone) >= len(alone) / 2  # a searching tracker
    pooled = list(detect_many(sparse, BOARD, workers=2))
    assert [d.frame_index for d in pooled] == [d.frame_index for d in alone]
    for a, b in zip(pooled, alone):
        assert a.found == b.found and a.tracked == b.tracked
        assert not a.found or np.array_equal(a.corners, b.corners)
        assert not a.found or np.abs(a.corners - truth[a.frame_index]).max() < 0.4
    assert sum(d.found for d in pooled) >= 15


def _encode(path, frames, fps: float, keyint: int):
    """Gray frames as H.264 with a keyframe every `keyint` frames and no B-frames."""
    from fractions import Fraction

    import av

    with av.open(str(path), mode="w") as out:
        stream = out.add_stream("libx264", rate=Fraction(fps).limit_denominator(1000))
        stream.height, stream.width = frames[0].shape
        stream.pix_fmt = "yuv420p"
        stream.options = {"crf": "18", "preset": "veryfast", "bf": "0", "g": str(keyint),
                          "keyint_min": str(keyint), "sc_threshold": "0"}
        for image in frames:
            for packet in stream.encode(av.VideoFrame.from_ndarray(np.repeat(image[:, :, None], 3, axis=2),
                                                                   format="bgr24")):
                out.mux(packet)
        for packet in stream.encode():
            out.mux(packet)


def test_a_clip_decoded_in_two_parts_at_once_gives_the_views_of_one_pass(clip, tmp_path, monkeypatch):
    """A clip with a keyframe near its middle is decoded in two parts, each on its own thread with its own track;
    the views come back in time order, on the true corners, and as one decoding pass finds them."""
    from core.calibration import sources

    items, truth = clip
    path = tmp_path / "board.mp4"
    _encode(path, [image for _, image in items[:60]], FPS, keyint=30)  # keyframes at 0 and 1 s: split at 1 s
    monkeypatch.setattr(sources, "MIN_PART_S", 0.5)  # (a 2 s clip; real clips are cut in parts of 2 s or more)
    monkeypatch.setattr(sources.os, "cpu_count", lambda: 2)  # the same parts on any machine
    info = sources.probe(path)
    assert sources.split_times(info) == pytest.approx([1.0], abs=1e-3)
    keep = sources.video_candidates(info.frame_times_s, 10.0)
    stream = list(sources.iter_gray_frames([path], 10.0))
    assert [d["chain"] for d, _ in stream] == [0, 1]  # two parts, each decoded and tracked on its own thread
    parts = [list(d["part"]) for d, _ in stream]
    assert all(f["t_video_s"] < 1.0 - 1e-6 for f, _ in parts[0])  # split at the keyframe
    assert all(f["t_video_s"] >= 1.0 - 1e-6 for f, _ in parts[1])
    decoded = [f["frame_index"] for part in parts for f, _ in part]
    assert decoded == sorted(set(decoded))  # in time order, none twice
    assert [f["frame_index"] for part in parts for f, _ in part if f["candidate"]] == sorted(keep.tolist())
    split = list(detect_many([({**d, "part": iter(part)}, None) for (d, _), part in zip(stream, parts)], BOARD,
                             workers=2))
    assert [d.frame_index for d in split] == sorted(keep.tolist())  # every candidate once, in time order
    monkeypatch.setattr(sources, "split_times", lambda info: [])
    whole = list(detect_many(sources.iter_gray_frames([path], 10.0), BOARD, workers=2))
    assert [d.frame_index for d in whole] == [d.frame_index for d in split]
    for a, b in zip(split, whole):
        assert a.found and b.found
        assert np.abs(a.corners - truth[a.frame_index]).max() < 0.4
        assert np.abs(a.corners - b.corners).max() < 0.1  # the same corners (a search or a track of them)


def test_a_cancel_stops_a_video_in_two_parts_and_leaves_no_thread_behind(clip, tmp_path, monkeypatch):
    import threading
    import time

    from cancelling import progress_cancelled_after
    from core.calibration import calibrate, sources
    from core.errors import Cancelled

    items, _ = clip
    path = tmp_path / "board.mp4"
    _encode(path, [image for _, image in items[:60]], FPS, keyint=30)
    monkeypatch.setattr(sources, "MIN_PART_S", 0.5)
    monkeypatch.setattr(sources.os, "cpu_count", lambda: 2)
    before = threading.active_count()
    progress, seen = progress_cancelled_after(3)
    with pytest.raises(Cancelled):
        calibrate([path], BOARD, SQUARE_M, progress=progress)
    assert 3 <= max(seen) < 12  # stopped within a few frames of the cancel (decoders and tracks)
    deadline = time.monotonic() + 5.0
    while threading.active_count() > before and time.monotonic() < deadline:
        time.sleep(0.05)
    assert threading.active_count() <= before  # no decoder, tracker or pool thread still running


def test_the_grid_check_finds_a_corner_snapped_onto_its_neighbour_and_passes_a_distorted_move(clip):
    """`off_the_grid` against the renderer's true corners through the test lens (k1 distortion): the board's
    move between two frames leaves every corner on the grid (within a few hundredths of a spacing, under
    TRACK_CONSISTENCY); one corner moved onto its neighbour stands out by most of a spacing."""
    from core.calibration.track import TRACK_CONSISTENCY, off_the_grid

    _, truth = clip
    for k in range(0, 40, 4):
        before, after = truth[k], truth[k + 2]
        spacing = np.median(corner_spacing(before, BOARD))
        assert off_the_grid(before, after).max() < 0.3 * TRACK_CONSISTENCY * spacing
        snapped = after.copy()
        snapped[20] = after[21]  # a corner that snapped onto its neighbour in the row
        misfit = off_the_grid(before, snapped)
        assert int(np.argmax(misfit)) == 20 and misfit[20] > 0.8 * spacing


def test_a_clip_is_cut_where_its_parts_balance_the_cores():
    """`split_times`: the cut lowers the larger of the longest part and the clip's share per core."""
    from types import SimpleNamespace

    from core.calibration.sources import split_times

    def clip_info(keyframes, seconds=20.0):
        times = np.arange(0.0, seconds, 1 / 30)
        return SimpleNamespace(frame_count=len(times), frame_times_s=times, keyframe_times_s=np.array(keyframes))

    every_second = clip_info(np.arange(0.0, 20.0, 1.0))
    assert split_times(every_second, cores=2) == pytest.approx([10.0])  # two halves: more parts add only work
    assert split_times(every_second, cores=4) == pytest.approx([5.0, 10.0, 15.0])
    uneven = clip_info([0.0, 8.2, 16.6])  # the bench's clip: 41 / 59 % in two, 41 / 42 / 17 % in three
    assert split_times(uneven, cores=2) == pytest.approx([8.2, 16.6])
    assert split_times(every_second, cores=1) == [] and split_times(clip_info([0.0]), cores=2) == []


def test_a_part_still_running_does_not_hold_back_the_progress_of_the_others():
    """The parts of a clip finish out of order and come back in order: the progress counts what every part has
    finished, while the stream waits for the first (here held back after its first frame until the progress has
    counted the second part's three)."""
    import threading

    release = threading.Event()
    image = np.full((60, 80), 128, np.uint8)

    def part(name, count, hold=False):
        for k in range(count):
            if hold and k == 1:
                release.wait(10.0)
            yield {"label": f"{name}{k}", "source": "clip.mp4", "frame_index": k, "t_video_s": 0.5 * k,
                   "track": k > 0, "candidate": True}, image

    items = [({"label": "clip.mp4 part 1", "source": "clip.mp4", "chain": 0, "part": part("a", 2, hold=True)}, None),
             ({"label": "clip.mp4 part 2", "source": "clip.mp4", "chain": 1, "part": part("b", 3)}, None)]
    seen = []

    def on_progress(n):
        seen.append((n, release.is_set()))
        if n >= 4:
            release.set()

    results = list(detect_many(items, BOARD, workers=2, on_progress=on_progress))
    assert [d.label for d in results] == ["a0", "a1", "b0", "b1", "b2"]
    assert (4, False) in seen  # a0 and the second part's three, counted while a1 was held back
    assert [n for n, _ in seen] == sorted(n for n, _ in seen) and seen[-1][0] == 5


def test_damage_in_one_part_of_a_clip_skips_that_part_only_and_says_where(clip, tmp_path, monkeypatch):
    """A clip in three parts with its middle part damaged: the warning gives the time of the last good frame and
    the end of what is skipped, and the last part's boards are still found."""
    import av

    from core.calibration import sources
    from core.progress import Progress

    items, _ = clip
    path = tmp_path / "board.mp4"
    _encode(path, [image for _, image in items], FPS, keyint=30)  # keyframes at 0, 1 and 2 s
    monkeypatch.setattr(sources, "MIN_PART_S", 0.5)
    monkeypatch.setattr(sources.os, "cpu_count", lambda: 3)
    with av.open(str(path)) as container:  # the packets of frames 40-49 (from 1.33 s), in the middle part
        positions = sorted(p.pos for p in container.demux(video=0) if p.pts is not None and p.pos is not None
                           and 40 <= p.pts * float(p.time_base) * FPS < 50)
    data = bytearray(path.read_bytes())
    data[positions[0]:positions[-1]] = bytes(len(data[positions[0]:positions[-1]]))
    path.write_bytes(bytes(data))
    assert sources.split_times(sources.probe(path)) == pytest.approx([1.0, 2.0], abs=1e-3)
    progress = Progress()
    found = [d for d in detect_many(sources.iter_gray_frames([path], 10.0, progress), BOARD, workers=2) if d.found]
    damage = [w for w in progress.warnings if "damaged" in w]
    assert len(damage) == 1 and "the frames to 2.00 s skipped" in damage[0], progress.warnings
    assert 1.0 <= float(damage[0].split("after ")[1].split(" s")[0]) < 1.5
    assert sum(d.t_video_s >= 2.0 for d in found) >= 6  # the last part's boards (from 2.17 s)
