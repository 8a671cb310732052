"""The error budget from a rig, a trajectory and a clip, against figures computed by hand."""
from __future__ import annotations

import json
import math
from datetime import datetime, timezone

import numpy as np
import pytest

from cli.main import main
from core.synthetic.drive import make_drive
from core.video.writer import write_video

T0 = datetime(2026, 5, 4, 15, 0, 0, tzinfo=timezone.utc).timestamp()


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    """A 20 s straight drive at 10 m/s logged at 5 Hz (PPK sigmas 4 / 9 mm), a 2 s clip at 30 fps ending at
    T0 + 7 s (its mtime), a solved rig and a calibration."""
    root = tmp_path_factory.mktemp("budget")
    trajectory = make_drive("straight", duration_s=20.0, speed_mps=10.0, heading_deg=30.0, start_utc=T0,
                            margin_s=0.0, sigma_h_m=0.004, sigma_v_m=0.009, gcp_spacing_m=None).trajectory()
    rows = ["utc,lat,lon,height_m,q,sigma_h_m,sigma_v_m"]
    for t, lat, lon, h in zip(trajectory.t_utc, trajectory.lat, trajectory.lon, trajectory.height):
        moment = datetime.fromtimestamp(round(t, 3), tz=timezone.utc)
        utc = moment.strftime("%Y-%m-%dT%H:%M:%S.") + f"{moment.microsecond // 1000:03d}Z"
        rows.append(f"{utc},{lat:.10f},{lon:.10f},{h:.4f},1,0.004,0.009")
    (root / "traj.csv").write_text("\n".join(rows) + "\n")
    frames = [np.full((48, 64, 3), 40 + 3 * i, np.uint8) for i in range(60)]
    write_video(root / "clip.mp4", frames, [i / 30.0 for i in range(60)], fps=30.0, mtime_utc=T0 + 7.0)
    calib = {"format": "georig-calibration", "version": 1, "model": "pinhole", "image_size": [64, 48],
             "K": [[1000.0, 0, 32], [0, 1000.0, 24], [0, 0, 1]], "dist": [0, 0, 0, 0, 0], "rmse_px": 0.5}
    (root / "calib.json").write_text(json.dumps(calib))
    rig = {"format": "georig-rig", "version": 1, "cameras": [{
        "name": "front", "calibration": "calib.json", "lever_arm_m": [1.0, 0.0, -0.5],
        "boresight_deg": {"yaw": 0, "pitch": 0, "roll": 0}, "time_offset_s": 0.0,
        "std": {"lever_x_m": 0.01, "lever_y_m": 0.01, "lever_z_m": 0.01, "yaw_deg": 0.1, "pitch_deg": 0.1,
                "roll_deg": 0.05, "time_offset_s": 0.02}}]}
    (root / "rig.json").write_text(json.dumps(rig))
    return root


def test_budget_terms_match_hand_computation(project, capsys):
    out = project / "out"
    status = main(["budget", "--rig", str(project / "rig.json"), "--trajectory", str(project / "traj.csv"),
                   "--video", str(project / "clip.mp4"), "--readout-ms", "30", "-o", str(out)])
    assert status == 0
    assert capsys.readouterr().out.strip().splitlines()[-1].startswith("budget: 1 clip(s)")
    document = json.loads((out / "budget.json").read_text())
    (clip,) = document["clips"]
    terms = {t["name"]: t for t in clip["terms"]}
    assert clip["speed_mps"][0] == pytest.approx(10.0, abs=0.01)
    # GNSS: sigma_h is the horizontal RMS: sqrt(4^2 + 9^2) mm = sqrt(97) mm = 9.849 mm
    assert terms["GNSS"]["low_m"] == pytest.approx(0.009849, abs=1e-5)
    # sync: frames are timed by their PTS, so only the clock counts: 20 ms x 10 m/s = 20 cm;
    # a straight drive at constant speed: no interpolation chord
    assert terms["Time synchronization"]["low_m"] == pytest.approx(0.200, abs=2e-4)
    # lever: sqrt(3) cm
    assert terms["Lever arm"]["low_m"] == pytest.approx(0.017321, abs=1e-6)
    # boresight: hypot(0.1, 0.1) deg = 2.4682 mrad x 5 m / 20 m = 1.234 / 4.936 cm
    assert terms["Boresight"]["low_m"] == pytest.approx(0.012341, abs=1e-5)
    assert terms["Boresight"]["high_m"] == pytest.approx(0.049364, abs=1e-5)
    # calibration: 0.5 px / 1000 px x 5 / 20 m = 2.5 / 10 mm
    assert (terms["Camera calibration"]["low_m"], terms["Camera calibration"]["high_m"]) == pytest.approx(
        (0.0025, 0.010))
    # rolling shutter: 10 m/s x 30 ms / sqrt(12) = 8.660 cm
    assert terms["Rolling shutter"]["low_m"] == pytest.approx(0.086603, abs=1e-4)
    assert terms["PnP localization"]["source"] == "not available"
    low = math.sqrt(0.009849 ** 2 + 0.200 ** 2 + 0.017321 ** 2 + 0.012341 ** 2 + 0.0025 ** 2 + 0.086603 ** 2)
    assert clip["combined_m"][0] == pytest.approx(low, abs=3e-4)
    route = (out / "budget_route.csv").read_text().splitlines()
    assert len(route) - 1 == 11  # 5 Hz epochs inside the 2 s clip: 5.0, 5.2, ..., 7.0 s
    assert "| Combined (RSS) |" in (out / "budget.md").read_text()


def test_budget_without_rig_sigmas_says_so(project, tmp_path, capsys):
    rig = json.loads((project / "rig.json").read_text())
    rig["cameras"][0].pop("std")
    rig["cameras"][0]["calibration"] = str(project / "calib.json")
    (tmp_path / "rig.json").write_text(json.dumps(rig))
    assert main(["budget", "--rig", str(tmp_path / "rig.json"), "--trajectory", str(project / "traj.csv"),
                 "--video", str(project / "clip.mp4"), "-o", str(tmp_path / "out")]) == 0
    terms = {t["name"]: t for t in json.loads((tmp_path / "out" / "budget.json").read_text())["clips"][0]["terms"]}
    assert terms["Lever arm"]["source"] == "not available" and math.isnan(terms["Lever arm"]["low_m"])
    assert terms["Rolling shutter"]["source"] == "not available"
    assert "unknown" in terms["Time synchronization"]["source"]
    # no clock sigma given and frames timed by their PTS: nothing to add (and the source says so)
    assert terms["Time synchronization"]["low_m"] == pytest.approx(0.0, abs=1e-6)


def test_clip_outside_the_trajectory_is_an_input_error(project, tmp_path, capsys):
    frames = [np.zeros((48, 64, 3), np.uint8)] * 10
    write_video(tmp_path / "late.mp4", frames, [i / 30.0 for i in range(10)], fps=30.0, mtime_utc=T0 + 3600.0)
    assert main(["budget", "--rig", str(project / "rig.json"), "--trajectory", str(project / "traj.csv"),
                 "--video", str(tmp_path / "late.mp4")]) == 2
    assert "no clip overlaps" in capsys.readouterr().err


def test_budget_on_a_real_rtklib_trajectory(project, real_data, tmp_path, capsys):
    """RTKLIB 2.4.3 kinematic solution of a u-blox M8T (rtklibexplorer test data, BSD-2-Clause): a car standing
    still at 1 Hz. The GNSS term is the file's own sigmas; with no motion the sync term is the clock only."""
    from core.trajectory import read_trajectory

    pos = real_data / "rtklib" / "demo1_ebay_csg_kinematic_enu.pos"
    trajectory = read_trajectory(pos)
    end = float(trajectory.t_utc[0]) + 600.0
    frames = [np.zeros((48, 64, 3), np.uint8)] * 60
    write_video(tmp_path / "clip.mp4", frames, [i / 30.0 for i in range(60)], fps=30.0, mtime_utc=end)
    assert main(["budget", "--rig", str(project / "rig.json"), "--trajectory", str(pos), "--video",
                 str(tmp_path / "clip.mp4"), "-o", str(tmp_path / "out")]) == 0
    (clip,) = json.loads((tmp_path / "out" / "budget.json").read_text())["clips"]
    terms = {t["name"]: t for t in clip["terms"]}
    inside = (trajectory.t_utc >= end - 2.0) & (trajectory.t_utc <= end)
    by_hand = np.sqrt(trajectory.sigma_h[inside] ** 2 + trajectory.sigma_v[inside] ** 2)
    assert clip["epochs"] == int(inside.sum()) == 3
    assert terms["GNSS"]["low_m"] == pytest.approx(float(np.median(by_hand)), rel=1e-9)
    assert 0.005 < terms["GNSS"]["low_m"] < 0.05
    assert clip["speed_mps"][1] < 0.5
    # standing still: 20 ms clock x < 0.5 m/s, no chord worth a centimetre
    assert terms["Time synchronization"]["high_m"] < 0.02


def test_budget_on_a_gpx_track_without_sigmas(project, real_data, tmp_path, capsys):
    """A Garmin eTrex car track (gpxpy test files, Apache-2.0): no accuracy in the file, quality ESTIMATED, so the
    GNSS term is the assumed 5 m / 10 m (sqrt(25 + 100) = 11.18 m) and says so."""
    from core.trajectory import read_trajectory

    gpx = real_data / "gpx" / "around-visnjan-with-car.gpx"
    trajectory = read_trajectory(gpx)
    t = trajectory.t_utc
    start = next(i for i in range(len(t) - 3) if t[i + 3] - t[i] == 3.0)  # a stretch logged every second
    end = float(t[start]) + 2.0
    frames = [np.zeros((48, 64, 3), np.uint8)] * 60
    write_video(tmp_path / "clip.mp4", frames, [i / 30.0 for i in range(60)], fps=30.0, mtime_utc=end)
    assert main(["budget", "--rig", str(project / "rig.json"), "--trajectory", str(gpx), "--video",
                 str(tmp_path / "clip.mp4"), "-o", str(tmp_path / "out")]) == 0
    captured = capsys.readouterr()
    assert "assumed from the fix quality" in captured.err
    document = json.loads((tmp_path / "out" / "budget.json").read_text())
    gnss = next(t for t in document["clips"][0]["terms"] if t["name"] == "GNSS")
    assert gnss["low_m"] == pytest.approx(math.sqrt(25 + 100)) and gnss["source"] == "assumed from fix quality"
