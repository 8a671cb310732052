"""Clip start by mtime (paper Eq. 5), file name, container and manual times; TeslaCam names; the sync budget."""
from __future__ import annotations

import dataclasses
import datetime as dt
from pathlib import Path

import numpy as np
import pytest

from core.errors import GeorigInputError
from core.timing.filenames import parse_teslacam_name
from core.timing.frame_times import clip_start_utc, frame_times_utc, parse_tz, sync_uncertainty
from core.video.reader import VideoInfo

START = dt.datetime(2024, 6, 12, 15, 30, 0, 137000, tzinfo=dt.timezone.utc).timestamp()


def _info(name="front.mp4", duration=20.0, mtime=None, creation=None, fps=36.0):
    times = np.arange(int(duration * fps)) / fps
    return VideoInfo(path=Path("/data") / name, width=320, height=240, codec="h264", frame_count=len(times),
                     frame_times_s=times, duration_s=duration, mtime_utc=START + duration if mtime is None else mtime,
                     creation_time=creation)


@pytest.mark.parametrize("name, camera", [
    ("2024-06-12_11-30-00-front.mp4", "front"), ("2024-06-12_11-30-00-back.mp4", "back"),
    ("2024-06-12_11-30-00-left_repeater.mp4", "left_repeater"),
    ("2024-06-12_11-30-00-right_repeater.MP4", "right_repeater"),
    ("2024-06-12_11-30-00-left_pillar.mp4", "left_pillar"), ("2024-06-12_11-30-00-right_pillar.mp4", "right_pillar")])
def test_teslacam_names(name, camera):
    start, parsed_camera = parse_teslacam_name(name)
    assert parsed_camera == camera and start == dt.datetime(2024, 6, 12, 11, 30, 0) and start.tzinfo is None


@pytest.mark.parametrize("name", ["front.mp4", "2024-06-12_11-30-00-top.mp4", "2024-13-12_11-30-00-front.mp4",
                                  "2024-06-12_11-30-00-front.mp4.part", "2024-06-12_11-30-front.mp4"])
def test_not_teslacam_names(name):
    assert parse_teslacam_name(name) is None


def test_mtime_is_the_end_of_recording_eq5():
    info = _info()
    timing = clip_start_utc(info, "mtime")
    times = frame_times_utc(info, timing)
    # t_frame = t_end - (duration - t_video)
    assert np.allclose(times, info.mtime_utc - (info.duration_s - info.frame_times_s), atol=1e-6)
    assert abs(times[0] - START) < 1e-6
    assert np.allclose(frame_times_utc(info, timing, offset_s=0.25) - times, 0.25)


def test_mtime_that_disagrees_with_the_teslacam_name_warns():
    name = "2024-06-12_11-30-00-front.mp4"  # 15:30:00 UTC in Ohio (UTC-4)
    good = _info(name, mtime=dt.datetime(2024, 6, 12, 15, 30, 20, 370000, tzinfo=dt.timezone.utc).timestamp())
    assert clip_start_utc(good, "mtime").warnings == []  # no zone given: agrees to a whole number of 15 min
    assert clip_start_utc(good, "mtime", tz="America/New_York").warnings == []
    copied = dataclasses.replace(good, mtime_utc=good.mtime_utc + 3 * 86400 + 517.0)  # copied days later
    warnings = clip_start_utc(copied, "mtime").warnings
    assert len(warnings) == 1 and "TeslaCam name" in warnings[0] and "--time-source filename" in warnings[0]
    assert clip_start_utc(copied, "mtime", tz="America/New_York").warnings


def test_filename_source_needs_a_zone_and_uses_it():
    info = _info("2024-06-12_11-30-00-front.mp4")
    with pytest.raises(GeorigInputError, match="--tz"):
        clip_start_utc(info, "filename")
    timing = clip_start_utc(info, "filename", tz="America/New_York")
    assert timing.start_utc == dt.datetime(2024, 6, 12, 15, 30, tzinfo=dt.timezone.utc).timestamp()
    assert clip_start_utc(info, "filename", tz="-04:00").start_utc == timing.start_utc
    with pytest.raises(GeorigInputError, match="TeslaCam name"):
        clip_start_utc(_info("clip.mp4"), "filename", tz="UTC")


def test_container_and_manual_sources():
    creation = dt.datetime(2024, 6, 12, 15, 30, 0, tzinfo=dt.timezone.utc)
    assert clip_start_utc(_info(creation=creation), "container").start_utc == creation.timestamp()
    with pytest.raises(GeorigInputError, match="creation_time"):
        clip_start_utc(_info(), "container")
    info = _info()
    assert clip_start_utc(info, "manual", start="2024-06-12T15:30:00.137Z").start_utc == pytest.approx(START)
    assert clip_start_utc(info, "manual", end="2024-06-12T11:30:20.137", tz="America/New_York").start_utc == \
        pytest.approx(START)
    with pytest.raises(GeorigInputError, match="no time zone"):
        clip_start_utc(info, "manual", start="2024-06-12T15:30:00")
    with pytest.raises(GeorigInputError, match="exactly one"):
        clip_start_utc(info, "manual")
    with pytest.raises(GeorigInputError, match="unknown time zone"):
        parse_tz("Mars/Olympus")


def test_one_rule_for_a_typed_start_or_end():
    """ClipClock, what the CLI and the app both use: with manual, start or end times the clip (exactly one);
    otherwise they are the window to keep and the clip is timed by its source."""
    from core.timing.frame_times import ClipClock

    info = _info()
    assert ClipClock("manual", start="2024-06-12T15:30:00.137Z", end="").timing(info).start_utc == \
        pytest.approx(START)
    assert ClipClock("manual", end="2024-06-12T15:30:20.137Z").timing(info).start_utc == \
        pytest.approx(START + 20.0 - info.duration_s)
    with pytest.raises(GeorigInputError, match="exactly one"):
        ClipClock("manual", start="2024-06-12T15:30:00.137Z", end="2024-06-12T15:30:20.137Z").timing(info)
    assert ClipClock("manual", start="2024-06-12T15:30:00.137Z").window_utc() == (None, None)
    window = ClipClock("mtime", start="2024-06-12T15:30:05Z", end="").window_utc()
    assert window[0] == pytest.approx(START + 5.0 - 0.137) and window[1] is None
    assert ClipClock("mtime", start="2024-06-12T15:30:05Z").timing(info).start_utc == \
        pytest.approx(clip_start_utc(info, "mtime").start_utc)


def test_sync_budget():
    # Frames are timed by their own PTS: the frame interval is reported but adds no timing error.
    budget = sync_uncertainty(1 / 36, 0.2, 11.2, lateral_accel_mps2=0.0)
    assert budget.frame_interval_s == pytest.approx(1 / 36)
    assert budget.time_sigma_s == 0.0 and budget.position_sigma_m == 0.0
    # The clock's uncertainty and linear interpolation's chord error a dt^2 / 8 add in quadrature.
    budget = sync_uncertainty(0.0, 0.2, 10.0, clock_sigma_s=0.05, lateral_accel_mps2=4.0)
    assert budget.interpolation_error_m == pytest.approx(0.02)
    assert budget.position_sigma_m == pytest.approx(np.hypot(0.5, 0.02))
    # A spline through the epochs follows the curve: no chord term.
    assert sync_uncertainty(0.0, 0.2, 10.0, clock_sigma_s=0.05, lateral_accel_mps2=4.0,
                            interpolation="spline").position_sigma_m == pytest.approx(0.5)


def test_whole_second_times_widen_the_budget_and_warn():
    whole = _info(mtime=1718206220.0)  # even whole second: a FAT file system's 2 s steps
    timing = clip_start_utc(whole, "mtime")
    assert timing.resolution_s == 2.0 and "whole seconds" in timing.warnings[0]
    assert timing.clock_sigma_s == pytest.approx(2.0 / np.sqrt(12))
    assert clip_start_utc(_info(), "mtime").resolution_s == 0.0
    named = clip_start_utc(_info("2024-06-12_11-30-00-front.mp4"), "filename", tz="America/New_York")
    assert named.resolution_s == 1.0
