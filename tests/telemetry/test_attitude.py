"""The camera's orientation (CAMM angle_axis, GPMF CORI/GRAV) against the trajectory's heading: the mount's
boresight from CAMM, the heading change from GPMF, and `georig trajectory --attitude`."""
import re

import pytest

from cli.main import main
from conftest import CAMM_BORESIGHT_DEG
from core.telemetry.attitude import attitude_prior, compare_with_trajectory
from core.telemetry.reader import read_camera_telemetry, telemetry_clock, trajectory_from_telemetry


def _report(path):
    telemetry = read_camera_telemetry(path)
    return compare_with_trajectory(attitude_prior(telemetry), telemetry_clock(telemetry).start_utc,
                                   trajectory_from_telemetry(telemetry))


def test_camm_orientation_gives_the_mount_boresight(camm_clip):
    report = _report(camm_clip.path)
    assert report.samples >= 50 and report.rigid
    for angle, value in CAMM_BORESIGHT_DEG.items():
        assert report.boresight_deg[angle] == pytest.approx(value, abs=0.3), angle
    assert report.yaw_change_rms_deg < 0.3


def test_gopro_orientation_follows_the_heading(gopro_clip):
    report = _report(gopro_clip.path)
    assert report.source == "GPMF CORI/GRAV" and report.boresight_deg is None
    assert report.samples >= 80 and report.rigid
    assert report.yaw_change_rms_deg < 0.5     # 72 deg of turn over the clip


def test_trajectory_cli_reports_the_attitude(camm_clip, capsys):
    assert main(["trajectory", str(camm_clip.path), "--attitude"]) == 0
    out = capsys.readouterr().out
    assert "attitude    CAMM angle_axis" in out
    yaw = float(re.search(r"boresight   yaw ([-+0-9.]+)", out).group(1))
    assert yaw == pytest.approx(CAMM_BORESIGHT_DEG["yaw"], abs=0.3)
