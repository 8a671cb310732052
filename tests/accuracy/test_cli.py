"""`georig measure` and `georig accuracy` end to end on a synthetic drive; bad input exits 2 with one line."""
from __future__ import annotations

import json

import numpy as np

from cli.main import main
from core.accuracy import read_checkpoints_csv
from core.measure import read_points_csv


def test_measure_then_accuracy(close_range, tmp_path, capsys):
    drive, _ = close_range
    points_csv = tmp_path / "points.csv"
    status = main(["measure", "--frames", str(drive.frames_csv), "--calib", str(drive.calib_json), "--marks",
                   str(drive.marks_csv), "--mark-sigma-px", "0.3", "--lever-sigma-m", "0.002",
                   "--boresight-sigma-deg", "0.01", "-o", str(points_csv)])
    assert status == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert out[-1].startswith("measure: 12 point(s) (12 OK)")
    points = read_points_csv(points_csv)
    errors = [np.linalg.norm(p.X - drive.truth[p.point_id]) for p in points]
    assert max(errors) < 0.05
    report = tmp_path / "report"
    status = main(["accuracy", "--measured", str(points_csv), "--truth", str(drive.truth_csv), "-o", str(report)])
    assert status == 0
    out = capsys.readouterr().out
    document = json.loads((report / "accuracy.json").read_text())
    truth = read_checkpoints_csv(drive.truth_csv, "EPSG:32617")
    rmse_e = float(np.sqrt(np.mean([(p.X[0] - truth[p.point_id].X[0]) ** 2 for p in points])))
    rmse_n = float(np.sqrt(np.mean([(p.X[1] - truth[p.point_id].X[1]) ** 2 for p in points])))
    assert abs(document["stats"]["E"]["rmse"] - rmse_e) < 1e-9
    assert abs(document["horizontal_95"]["nssda_equal_1.7308"] - 1.7308 * np.hypot(rmse_e, rmse_n)) < 1e-9
    assert f"{document['horizontal_95']['value']:.3f} m horizontal" in out
    assert (report / "report.html").is_file() and (report / "residuals.png").is_file()


def test_single_mark_needs_a_plane(close_range, tmp_path, capsys):
    drive, _ = close_range
    lines = drive.marks_csv.read_text().splitlines()
    one = tmp_path / "one.csv"
    one.write_text("\n".join([lines[0], lines[1]]) + "\n")
    points_csv = tmp_path / "p.csv"
    assert main(["measure", "--frames", str(drive.frames_csv), "--calib", str(drive.calib_json), "--marks", str(one),
                 "-o", str(points_csv)]) == 0
    assert read_points_csv(points_csv)[0].status == "FAILED"
    pid = lines[1].split(",")[1]
    height = drive.truth[pid][2]
    assert main(["measure", "--frames", str(drive.frames_csv), "--calib", str(drive.calib_json), "--marks", str(one),
                 "--plane-height", f"{height:.4f}", "-o", str(points_csv)]) == 0
    (point,) = read_points_csv(points_csv)
    assert point.status == "SINGLE_RAY" and point.method == "plane"
    # a grazing ray (camera 1.6 m up, 10-20 m away): metres of along-ray uncertainty, and the error within it
    e = point.X - drive.truth[pid]
    # the plane height is exact (no --plane-sigma), so the covariance is horizontal: NEES with 2 dof
    assert np.all(np.isfinite(point.cov)) and float(e[:2] @ np.linalg.solve(point.cov[:2, :2], e[:2])) < 13.82
    assert abs(e[2]) < 1e-3


def test_bad_input_exits_2(tmp_path, capsys, close_range):
    drive, _ = close_range
    assert main(["measure", "--frames", str(tmp_path / "missing.csv"), "--calib", str(drive.calib_json), "--marks",
                 str(drive.marks_csv), "-o", str(tmp_path / "p.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing.csv" in err[0] and "Traceback" not in err[0]
    assert main(["accuracy", "--measured", str(drive.truth_csv), "--truth", str(drive.truth_csv)]) == 2
    err = capsys.readouterr().err
    assert "not a points CSV" in err


def test_rig_sigmas_and_defaults_reach_the_covariance(tmp_path, capsys):
    """frames.csv without sigma_attitude_deg / sigma_time_s: the defaults (or the options) apply and are stated in
    the output; a solved rig's 1-sigma widen the covariance."""
    from core.synthetic.measure_drive import DriveSpec, simulate_drive

    drive = simulate_drive(tmp_path / "d", DriveSpec(seed=21, n_points=3, write_sigma_columns=False))
    base = ["measure", "--frames", str(drive.frames_csv), "--calib", f"front={drive.calib_json}", "--marks",
            str(drive.marks_csv)]
    assert main(base + ["--attitude-sigma-deg", "0.03", "-o", str(tmp_path / "a.csv")]) == 0
    out = capsys.readouterr().out
    assert "sigma_attitude_deg=0.03" in out and "from frames.csv" not in out
    first = read_points_csv(tmp_path / "a.csv")
    assert "sigma_attitude_deg=0.03" in first[0].assumptions
    rig = tmp_path / "rig.json"
    rig.write_text(json.dumps({"cameras": [{"name": "front", "std": {
        "lever_x_m": 0.05, "lever_y_m": 0.05, "lever_z_m": 0.05, "yaw_deg": 0.3, "pitch_deg": 0.3,
        "roll_deg": 0.3, "time_offset_s": 0.05}}]}))
    assert main(base + ["--attitude-sigma-deg", "0.03", "--rig", str(rig), "-o", str(tmp_path / "b.csv")]) == 0
    wider = read_points_csv(tmp_path / "b.csv")
    for a, b in zip(first, wider):
        assert np.trace(b.cov) > np.trace(a.cov) + 0.05 ** 2  # at least the lever arm's variance more
    assert main(base[:4] + ["back=" + str(drive.calib_json), "--calib", "side=" + str(drive.calib_json), "--marks",
                            str(drive.marks_csv), "-o", str(tmp_path / "c.csv")]) == 2
    assert "no calibration for camera 'front'" in capsys.readouterr().err
