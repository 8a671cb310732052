"""The trajectory panel with a clip that carries its own GNSS and orientation (CAMM): the camera's clock and its
mount against the track's heading, from a job; a clip without orientation says so in one line."""
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from app_waits import wait_for_jobs
from core.project import SetSetting

sys.path.insert(0, str(Path(__file__).parents[1] / "telemetry"))
from telemetry_clips import write_camm_clip  # noqa: E402
from telemetry_drive import CAMM_BORESIGHT_DEG, START_UTC  # noqa: E402


@pytest.fixture(scope="module")
def camm_clips(tmp_path_factory):
    return {"with": write_camm_clip(tmp_path_factory.mktemp("camm")),
            "without": write_camm_clip(tmp_path_factory.mktemp("camm_gps_only"), orientation=False)}


def _open(window, qtbot, clip):
    window.context.push(SetSetting("trajectory", "path", clip))
    wait_for_jobs(qtbot, window)
    qtbot.waitUntil(lambda: window.panel("trajectory").camera_text.text() != "", timeout=30000)
    return window.panel("trajectory")


def test_a_camm_clip_shows_its_clock_and_its_mount_against_the_heading(window, qtbot, camm_clips):
    panel = _open(window, qtbot, camm_clips["with"])
    text = panel.camera_text.text()
    assert "VID_20240612_153000.mp4 (camera telemetry)" in text and not panel.camera_text.isHidden()
    clock = re.search(r"clock       telemetry 2024-06-12T15:30:(\d\d\.\d\d\d)Z", text)
    assert clock and float(clock.group(1)) == pytest.approx(START_UTC % 60, abs=0.002)   # 00.250, true UTC
    yaw = float(re.search(r"boresight   yaw ([-+0-9.]+)", text).group(1))
    pitch = float(re.search(r"pitch ([-+0-9.]+)", text).group(1))
    assert yaw == pytest.approx(CAMM_BORESIGHT_DEG["yaw"], abs=0.3)      # the mount's 10 deg
    assert pitch == pytest.approx(CAMM_BORESIGHT_DEG["pitch"], abs=0.3)
    assert "rigid on the vehicle" in text and "NOT rigid" not in text
    # the camera's heading is drawn over the track's: a rigid mount turns with the car (72 deg over the clip)
    (item,) = panel.camera
    assert item.t_utc.size >= 50 and np.ptp(item.track_heading_deg) > 60.0
    assert np.max(np.abs(item.camera_heading_deg - item.track_heading_deg)) < 1.0
    assert len(panel._camera_items) == 1


def test_a_clip_without_orientation_says_so_in_one_line(window, qtbot, camm_clips):
    panel = _open(window, qtbot, camm_clips["without"])
    lines = panel.camera_text.text().splitlines()
    assert lines[1].startswith("clock       telemetry 2024-06-12T15:30:00.250Z")
    assert lines[2].startswith("attitude    none: the telemetry has no orientation") and len(lines) == 3
    assert panel.camera[0].t_utc.size == 0 and panel._camera_items == []
