"""The camera's orientation (CAMM angle_axis, GPMF CORI/GRAV) against the trajectory's heading: the mount's
boresight from CAMM, the heading change from GPMF, and `georig trajectory --attitude`."""
import re

import pytest

from cli.main import main
from telemetry_drive import CAMM_BORESIGHT_DEG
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


@pytest.mark.slow
def test_export_angles_from_the_camera_orientation(camm_clip, tmp_path):
    """`--boresight-from-telemetry` with a rig that knows no boresight: each frame's optical axis points where
    the CAMM camera looked (within 0.5 deg: the heading from 10 Hz fixes on a 60 m circle is 0.1-0.3 deg off)."""
    import csv

    import numpy as np
    from scipy.spatial.transform import Rotation

    from telemetry_drive import camera_rotvec
    from core.rig import Rig, RigCamera

    rig = Rig([RigCamera(name="cam")]).save(tmp_path / "rig.json")
    out = tmp_path / "out"
    assert main(["export", str(camm_clip.path), "--trajectory", str(camm_clip.path), "--rig", str(rig),
                 "--boresight-from-telemetry", "-o", str(out)]) == 0
    with open(out / "frames.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    errors = []
    for row in rows:
        axis = Rotation.from_rotvec(camera_rotvec(float(row["video_time_s"]))).as_matrix()[:, 2]
        azimuth = np.degrees(np.arctan2(axis[0], axis[1]))
        errors.append((float(row["img_direction_deg"]) - azimuth + 180.0) % 360.0 - 180.0)
    assert len(rows) >= 25 and np.max(np.abs(errors)) < 0.5, np.max(np.abs(errors))   # measured 0.30
