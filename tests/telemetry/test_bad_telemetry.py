"""Bad camera telemetry: absent, damaged, without a fix, without time, or from another recording: one line on
stderr naming the file and what is missing, exit status 2 (or a warning where the data is still usable)."""
import numpy as np
import pytest

from cli.main import main
from telemetry_drive import START_UTC, truth
from mp4_muxer import add_data_track
from telemetry_writers import gps5_payload
from core.telemetry.reader import read_camera_telemetry
from core.trajectory_input import read_trajectory


def _error_line(capsys) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


@pytest.fixture(scope="module")
def plain_video(tmp_path_factory):
    from core.video.writer import write_video

    path = tmp_path_factory.mktemp("plain") / "plain.mp4"
    return write_video(path, [np.zeros((48, 64, 3), np.uint8)] * 30, np.arange(30) / 10.0, 10.0)


def test_real_payload_without_a_fix(real_gpmf_clips, capsys):
    path = real_gpmf_clips["hero6"]   # a real HERO6 payload recorded before GPS lock (GPSF 0, DOP 99.99)
    assert main(["trajectory", str(path)]) == 2
    line = _error_line(capsys)
    assert str(path) in line and "no fix" in line and "17 GPS samples" in line


def test_damaged_payloads(plain_video, real_data, tmp_path, capsys):
    raw = (real_data / "gpmf" / "hero5.raw").read_bytes()
    path = add_data_track(plain_video, tmp_path / "damaged.mp4", b"gpmd", [raw[:3000]] * 3, [1000] * 3)
    assert main(["trajectory", str(path)]) == 2
    line = _error_line(capsys)
    assert str(path) in line and "damaged" in line and "none of its 3 payloads" in line


def test_one_damaged_payload_among_good_ones_is_a_warning(plain_video, real_data, tmp_path):
    raw = (real_data / "gpmf" / "hero5.raw").read_bytes()
    path = add_data_track(plain_video, tmp_path / "partly.mp4", b"gpmd", [raw, raw[:3000], raw], [1000] * 3)
    telemetry = read_camera_telemetry(path)
    assert len(telemetry.gnss.lat) == 36
    assert any("1 of 3 GoPro GPMF payloads are damaged" in w for w in telemetry.warnings)


def test_gps_without_time(plain_video, tmp_path, capsys):
    t = np.arange(18) / 18.0
    lat, lon, height, speed = truth(t)
    payload = gps5_payload(START_UTC, lat, lon, height, speed, with_gpsu=False)
    path = add_data_track(plain_video, tmp_path / "notime.mp4", b"gpmd", [payload] * 3, [1000] * 3)
    assert main(["trajectory", str(path)]) == 2
    line = _error_line(capsys)
    assert str(path) in line and "no GPS time" in line


def test_no_telemetry_track_with_time_source_telemetry(plain_video, tmp_path, capsys):
    from core.rig import Rig, RigCamera

    rig = Rig([RigCamera(name="cam")]).save(tmp_path / "rig.json")
    assert main(["export", str(plain_video), "--trajectory", str(plain_video), "--rig", str(rig),
                 "--time-source", "telemetry", "-o", str(tmp_path / "out")]) == 2
    line = _error_line(capsys)
    assert str(plain_video) in line and "telemetry" in line


def test_telemetry_from_another_recording_is_said(gopro_clip, plain_video, tmp_path):
    """The 6 s GPMF track of one recording muxed into a 3 s video."""
    from core.telemetry.mp4track import read_data_track

    track = read_data_track(gopro_clip.path)
    path = add_data_track(plain_video, tmp_path / "mixed.mp4", b"gpmd", track.payloads, [1000] * len(track.payloads))
    trajectory = read_trajectory(path)
    assert any("is the telemetry from another recording or device" in w for w in trajectory.warnings)


def test_gps_from_a_connected_device_is_said(plain_video, tmp_path):
    t = np.arange(18) / 18.0
    lat, lon, height, speed = truth(t)
    payload = bytearray(gps5_payload(START_UTC, lat, lon, height, speed))
    dvid = payload.index(b"DVID")
    payload[dvid + 8:dvid + 12] = (7).to_bytes(4, "big")
    path = add_data_track(plain_video, tmp_path / "ble.mp4", b"gpmd", [bytes(payload)] * 3, [1000] * 3)
    telemetry = read_camera_telemetry(path)
    assert any("not the camera (DVID 1)" in w for w in telemetry.warnings)
