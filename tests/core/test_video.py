"""Video probe and decode: frame times come from PTS (variable frame rate), duration is the end of the last frame."""
import numpy as np
import pytest

from core.errors import GeorigInputError
from core.video.reader import frame_indices_at_rate, iter_frames, probe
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
