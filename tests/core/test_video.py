"""Video probe and decode: frame times come from PTS (variable frame rate), duration is the end of the last frame."""
import numpy as np
import pytest

from core.errors import GeorigInputError
from core.video.reader import frame_indices_at_rate, iter_frames, iter_frames_near, probe
from core.video.writer import write_video


@pytest.fixture(scope="module")
def vfr_clip(tmp_path_factory):
    rng = np.random.default_rng(1)
    times = np.cumsum(np.r_[0.0, rng.uniform(1 / 40, 1 / 32, 59)])  # ~36 fps, variable
    frames = [np.full((48, 64, 3), 4 * i, np.uint8) for i in range(60)]
    path = tmp_path_factory.mktemp("video") / "vfr.mp4"
    write_video(path, frames, times, fps=36, mtime_utc=1_700_000_000.5)
    return path, times


def test_probe_reads_pts_and_duration(vfr_clip):
    path, times = vfr_clip
    info = probe(path)
    assert info.frame_count == 60
    assert info.width == 64 and info.height == 48
    assert np.max(np.abs(info.frame_times_s - times)) < 1e-5
    assert info.duration_s > times[-1] and info.duration_s - times[-1] < 0.05
    assert info.mtime_utc == pytest.approx(1_700_000_000.5)


def test_decode_keeps_selected_frames_with_times(vfr_clip):
    path, times = vfr_clip
    frames = list(iter_frames(path, keep=[0, 10, 59]))
    assert [f.index for f in frames] == [0, 10, 59]
    assert [f.t_video_s for f in frames] == pytest.approx(times[[0, 10, 59]], abs=1e-5)
    assert abs(int(frames[1].image.mean()) - 40) <= 3


def test_frame_indices_at_rate_is_pts_based():
    times = np.arange(0, 10, 1 / 36)
    idx = frame_indices_at_rate(times, 5.0)
    assert len(idx) == 50
    assert np.max(np.abs(times[idx] - np.arange(50) / 5)) <= 1 / 72 + 1e-9


def test_garbage_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.mp4"
    bad.write_bytes(b"\x00garbage" * 100)
    with pytest.raises(GeorigInputError, match="bad.mp4"):
        probe(bad)


def test_gray_is_swscales_gray_of_every_level(tmp_path):
    """`gray` stretches the Y plane by a table instead of calling swscale per frame: the same values, for every
    luma level of a limited-range clip (a gray ramp over all 256 levels, then colour so chroma varies)."""
    import av

    ramp = np.tile(np.arange(256, dtype=np.uint8), (64, 1))
    frames = [np.dstack([ramp] * 3)] + [np.dstack([ramp, np.roll(ramp, 40 * k, axis=1), ramp[:, ::-1]])
                                        for k in (1, 2)]
    path = write_video(tmp_path / "ramp.mp4", frames, fps=10, crf=0)
    ours = [f.image for f in iter_frames(path, gray=True)]
    with av.open(str(path)) as container:
        swscale = [f.to_ndarray(format="gray") for f in container.decode(video=0)]
    assert len(ours) == len(swscale) == 3
    assert all(np.array_equal(a, b) for a, b in zip(ours, swscale))
    assert np.unique(ours[0]).size >= 200  # the ramp's Y covers the table's limited range (16..235)


@pytest.fixture(scope="module")
def b_frame_clip(tmp_path_factory):
    """A 30 fps clip coded I B B P B B P ... (x264: 2 B-frames, none of them a reference), a pattern moving 2 px a
    frame, so that a frame decoded in place of another one shows; returns the path and each frame's picture type
    as PyAV reports it when decoding every frame."""
    import av

    rows, cols = np.mgrid[0:48, 0:64]
    path = tmp_path_factory.mktemp("video") / "bframes.mp4"
    with av.open(str(path), mode="w") as container:
        stream = container.add_stream("libx264", rate=30)
        stream.width, stream.height, stream.pix_fmt = 64, 48, "yuv420p"
        stream.options = {"crf": "10", "bf": "2", "x264-params": "b-adapt=0:b-pyramid=0:keyint=60:scenecut=0"}
        for i in range(45):
            gray = ((np.sin((cols + 2 * i) / 5.0) * np.cos(rows / 7.0) + 1) * 100).astype(np.uint8)
            for packet in stream.encode(av.VideoFrame.from_ndarray(np.dstack([gray] * 3), format="bgr24")):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)
    with av.open(str(path)) as container:
        types = ["B" if int(frame.pict_type) == 3 else "I/P" for frame in container.decode(video=0)]  # AVPictureType
    return path, types


def test_frames_near_skip_b_frames_and_report_the_frame_decoded(b_frame_clip):
    path, types = b_frame_clip
    b_frames = {i for i, kind in enumerate(types) if kind == "B"}
    assert len(b_frames) >= 20  # the clip is what the test needs
    info = probe(path)
    every = {f.index: f for f in iter_frames(path, gray=True)}
    targets = np.arange(0, 45, 2)  # most fall on a B-frame
    near = list(iter_frames_near(path, info.frame_times_s, targets, gray=True))
    indices = [f.index for f in near]
    assert indices == sorted(set(indices))
    assert not set(indices) & b_frames  # no B-frame decoded
    for frame in near:  # the image, index and time are those of the frame decoded, not of the target
        assert np.array_equal(frame.image, every[frame.index].image)
        assert frame.t_video_s == pytest.approx(info.frame_times_s[frame.index], abs=1e-9)
    # each target got the nearest reference frame (within one frame interval: two B-frames between references)
    assert max(np.min(np.abs(np.array(indices) - t)) for t in targets) <= 1
    assert set(indices) == {i for i in range(45) if i not in b_frames and np.min(np.abs(targets - i)) <= 1}


def test_frames_near_are_the_targets_without_b_frames(vfr_clip):
    path, times = vfr_clip
    info = probe(path)
    targets = frame_indices_at_rate(info.frame_times_s, 5.0)
    near = list(iter_frames_near(path, info.frame_times_s, targets))
    assert [f.index for f in near] == list(targets)
    assert [f.t_video_s for f in near] == pytest.approx(times[targets], abs=1e-5)


def test_frames_near_every_frame_marks_the_samples_among_all_reference_frames(b_frame_clip):
    """`every=True` (the calibration tracker's stream): every decoded reference frame up to the last target's
    sample, in order, the samples flagged as `iter_frames_near` picks them, the luma as decoded."""
    path, types = b_frame_clip
    b_frames = {i for i, kind in enumerate(types) if kind == "B"}
    info = probe(path)
    targets = np.arange(0, 45, 2)
    picked = [f.index for f in iter_frames_near(path, info.frame_times_s, targets)]
    stream = list(iter_frames_near(path, info.frame_times_s, targets, every=True, luma=True))
    indices = [f.index for f in stream]
    assert indices == [i for i in range(picked[-1] + 1) if i not in b_frames]  # all references, no B-frame
    assert [f.index for f in stream if f.sampled] == picked
    luma = {f.index: f.image for f in iter_frames(path, luma=True)}
    assert all(np.array_equal(f.image, luma[f.index]) for f in stream)


def _block_edge_step(image: np.ndarray) -> float:
    """Mean |step| across H.264's 4-px transform block boundaries over that inside the blocks (columns): about 1
    for a picture without a block grid, well above 1 where the blocks show."""
    steps = np.abs(np.diff(image.astype(np.float64), axis=1)).mean(axis=0)
    at_edges = np.zeros(steps.size, bool)
    at_edges[3::4] = True   # the step between columns 4k-1 and 4k
    return float(steps[at_edges].mean() / steps[~at_edges].mean())


def test_decoding_without_deblocking_shows_the_blocks(tmp_path):
    """`deblock=False` skips the in-loop filter: on a coarsely coded clip (crf 45) the block grid of the intra
    frame shows (it is smoothed away in the deblocked decode), every frame differs by a few grey levels, and the
    same frames come with the same times."""
    rng = np.random.default_rng(3)
    yy, xx = np.mgrid[0:96, 0:128]
    frames = []
    for k in range(6):
        smooth = 128 + 60 * np.sin((xx + 3 * k) / 9.0) * np.cos(yy / 13.0) + rng.normal(0, 6, xx.shape)
        frames.append(np.dstack([np.clip(smooth, 0, 255).astype(np.uint8)] * 3))
    path = write_video(tmp_path / "blocky.mp4", frames, fps=10, crf=45)
    deblocked = list(iter_frames(path, luma=True))
    raw = list(iter_frames(path, luma=True, deblock=False))
    assert [f.t_video_s for f in raw] == [f.t_video_s for f in deblocked] and len(raw) == 6
    assert _block_edge_step(deblocked[0].image) < 1.3 < 3.0 < _block_edge_step(raw[0].image)
    for a, b in zip(deblocked, raw):
        assert 0.5 < np.abs(a.image.astype(int) - b.image.astype(int)).mean() < 10


def test_a_board_video_s_candidates_include_its_b_frames(b_frame_clip):
    """Calibration decodes every frame of a clip coded I B B P ...: its B-frames are candidate views with their
    own pixels (skipping them left a third of the views, and over 9 rendered clips the naive loop over every frame
    was then nearer the truth on 6: core/calibration/sources.py)."""
    from core.calibration.sources import iter_gray_frames

    path, types = b_frame_clip
    b_frames = {i for i, kind in enumerate(types) if kind == "B"}
    every = {f.index: f.image for f in iter_frames(path, luma=True)}
    items = list(iter_gray_frames([path], 30.0))
    candidates = [info["frame_index"] for info, _ in items if info.get("candidate", True)]
    assert candidates == list(range(45)) and b_frames <= set(candidates)
    assert all(np.array_equal(image, every[info["frame_index"]]) for info, image in items)
