"""End to end on a rendered synthetic drive: export -> frames.csv -> measure -> accuracy against the GCPs.

Checks the conventions across modules (frames.csv poses, as `core.measure.read_frame_table` reads them, are the
true camera poses) and that marks projected from the truth give points consistent with their covariances.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.stats import chi2

from cli.main import main
from core.camera import CameraModel
from core.geo.rotations import angle_between_rotations_deg
from core.measure import read_frame_table, read_points_csv


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    from core.synthetic.drive import make_drive, write_drive_dataset

    root = tmp_path_factory.mktemp("e2e")
    truth = make_drive("straight", duration_s=4.0, speed_mps=8.0, gcp_spacing_m=8.0)
    paths = write_drive_dataset(root / "data", truth, video_size=(320, 240), fps=10.0)
    assert main(["export", str(paths.videos["front"]), "--trajectory", str(paths.trajectory_pos), "--rig",
                 str(paths.rig_json), "--fps", "5", "-o", str(root / "out")]) == 0
    return root, truth, paths


@pytest.mark.slow
def test_exported_poses_are_the_truth(exported):
    root, truth, _ = exported
    frames = read_frame_table(root / "out" / "frames.csv")
    assert len(frames.frames) == 20
    for frame in frames.frames:
        sample = truth.truth_at(frame.t_utc).cameras["front"]
        # utc is written to the millisecond: up to 0.5 ms x 8 m/s = 4 mm
        assert np.linalg.norm(frame.C_world - sample.C_world[0]) < 0.005
        assert angle_between_rotations_deg(frame.R_world_camera, sample.R_world_camera[0]) < 0.002
        assert np.linalg.norm(frame.velocity_world) == pytest.approx(8.0, rel=0.01)


@pytest.fixture(scope="module")
def marks_csv(exported):
    """Every GCP 5-25 m from a frame's true camera, projected through the true pose with 0.2 px noise."""
    root, truth, paths = exported
    camera = CameraModel.load(paths.calibrations["front"])
    frames = read_frame_table(root / "out" / "frames.csv")
    rng = np.random.default_rng(0)
    lines = ["image,id,u,v"]
    for frame in frames.frames:
        sample = truth.truth_at(frame.t_utc).cameras["front"]
        for g in truth.gcps:
            X = np.array([g.easting, g.northing, g.height])
            if not 5.0 < np.linalg.norm(X - sample.C_world[0]) < 25.0:
                continue
            uv = camera.project_world(X, sample.R_world_camera[0].T, sample.C_world[0])[0]
            if np.all(np.isfinite(uv)) and 5 < uv[0] < 315 and 5 < uv[1] < 235:
                uv = uv + rng.normal(0.0, 0.2, 2)
                lines.append(f"{frame.image},{g.id},{uv[0]:.3f},{uv[1]:.3f}")
    (root / "marks.csv").write_text("\n".join(lines) + "\n")
    return root / "marks.csv"


@pytest.mark.slow
def test_measured_gcps_match_the_survey(exported, marks_csv, capsys):
    root, truth, paths = exported
    assert main(["measure", "--frames", str(root / "out" / "frames.csv"), "--calib", str(paths.calibrations["front"]),
                 "--marks", str(marks_csv), "--mark-sigma-px", "0.2", "--attitude-sigma-deg", "0.002",
                 "--time-sigma-s", "0.0005", "-o", str(root / "points.csv")]) == 0
    points = [p for p in read_points_csv(root / "points.csv") if p.status == "OK"]
    assert len(points) >= 4
    gcps = {g.id: np.array([g.easting, g.northing, g.height]) for g in truth.gcps}
    for p in points:
        e = p.X - gcps[p.point_id]
        assert float(e @ np.linalg.solve(p.cov, e)) < chi2.ppf(0.999, 3)
    assert np.median([np.linalg.norm(p.X - gcps[p.point_id]) for p in points]) < 0.05
    assert main(["accuracy", "--measured", str(root / "points.csv"), "--truth", str(paths.gcps_csv), "-o",
                 str(root / "report")]) == 0
    report = json.loads((root / "report" / "accuracy.json").read_text())
    assert report["n"] >= len(points)


@pytest.mark.slow
def test_rig_leave_one_out(exported, marks_csv, capsys):
    """Each GCP measured through a rig solved without it: residuals within their (wide: straight drive, lever x
    and clock inseparable) covariances; the CLI writes the report."""
    root, truth, paths = exported
    out = root / "rig_loo"
    assert main(["accuracy", "--rig", str(paths.rig_json), "--trajectory", str(paths.trajectory_pos), "--frames",
                 str(root / "out" / "frames.csv"), "--gcps", str(paths.gcps_csv), "--marks", str(marks_csv),
                 "--crs", "EPSG:32617", "-o", str(out)]) == 0
    assert "(rig leave-one-out)" in capsys.readouterr().out.strip().splitlines()[-1]
    report = json.loads((out / "accuracy.json").read_text())
    assert report["n"] >= 3
    for point in report["points"]:
        assert point["nees"] < chi2.ppf(0.999, 3), point


@pytest.mark.slow
def test_calibration_of_another_size_is_refused(exported, marks_csv, tmp_path, capsys):
    root, _, paths = exported
    document = json.loads(paths.calibrations["front"].read_text())
    document["image_size"] = [640, 480]
    other = tmp_path / "big.calib.json"
    other.write_text(json.dumps(document))
    assert main(["measure", "--frames", str(root / "out" / "frames.csv"), "--calib", str(other), "--marks",
                 str(marks_csv), "-o", str(tmp_path / "p.csv")]) == 2
    assert "is 320x240 but the calibration is 640x480" in capsys.readouterr().err
