"""GCPs as check points in the PnP (leave-one-out): a surveyed point with a blunder stands out."""
from __future__ import annotations

import json

import numpy as np
import pytest

from cli.main import main
from core.accuracy import assess
from core.accuracy.leave_one_out import pnp_leave_one_out, pose_cov6_from_pnp
from core.geo.rotations import R_vehicle_camera_from_boresight, R_world_vehicle_from_attitude
from core.records.marks import Mark
from core.synthetic.independent import boresight_axes, project_world, vehicle_axes
from core.synthetic.site import SITE, default_camera_model

CAMERA = default_camera_model()
ORIGIN = SITE.origin_enh()
BLUNDER_ID, BLUNDER_M = "G05", np.array([0.12, -0.08, 0.05])


@pytest.fixture(scope="module")
def scene():
    """Ten control points (ground marks and posts) 12-25 m ahead of six frames 2.4 m apart; marks with 0.4 px
    noise; G05's surveyed coordinates are off by (12, -8, 5) cm."""
    rng = np.random.default_rng(3)
    truth = {f"G{k:02d}": ORIGIN + [rng.uniform(-7, 7), rng.uniform(12, 25), rng.choice([0.0, 1.2, 2.0])]
             for k in range(1, 11)}
    surveyed = dict(truth)
    surveyed[BLUNDER_ID] = truth[BLUNDER_ID] + BLUNDER_M
    marks = {}
    for i in range(6):
        C = ORIGIN + [-6.0 + 2.4 * i, 0.2 * i, 1.6]  # a 12 m baseline across the view
        R = vehicle_axes(0.0) @ boresight_axes(0.0, -4.0 - 0.05 * i, 0.0)  # truth apart from core.geo.rotations
        marks[f"img{i}.jpg"] = []
        for g, X in truth.items():
            uv = project_world(CAMERA, X, R, C)[0] + rng.normal(0, 0.4, 2)
            if 10 <= uv[0] <= 1270 and 10 <= uv[1] <= 950:
                marks[f"img{i}.jpg"].append(Mark(f"img{i}.jpg", g, float(uv[0]), float(uv[1])))
    return truth, surveyed, marks


def test_blundered_gcp_stands_out(scene):
    truth, surveyed, marks = scene
    measured, checks = pnp_leave_one_out(CAMERA, surveyed, marks, SITE.crs)
    a = assess(measured, checks)
    assert a.n == 10
    by_id = {r.point_id: r for r in a.residuals}
    # each point measured without itself lands near its true position, so its residual against the survey is
    # the survey's own error for G05 ...
    assert by_id[BLUNDER_ID].d == pytest.approx(-BLUNDER_M, abs=0.04)
    # ... and small for the others, G05 being the largest by far
    others = [r.d3 for pid, r in by_id.items() if pid != BLUNDER_ID]
    assert max(others) < 0.06
    assert by_id[BLUNDER_ID].d3 > 2 * max(others)
    assert by_id[BLUNDER_ID].nees > max(r.nees for pid, r in by_id.items() if pid != BLUNDER_ID)


def test_pose_covariance_conversion_keeps_positions_and_maps_angles():
    R = R_world_vehicle_from_attitude(30.0) @ R_vehicle_camera_from_boresight(10.0, -5.0, 2.0)
    cov = np.diag([1e-4, 2e-4, 3e-4, 0.01, 0.02, 0.03])  # m^2 and deg^2
    out = pose_cov6_from_pnp(cov, R)
    assert np.allclose(out[:3, :3], cov[:3, :3])
    # a rotation vector's total variance equals the sum of the angle variances only for orthogonal axes; the
    # omega/phi/kappa axes are not orthogonal in general, but the result must be positive definite and of the
    # right size (degrees to radians)
    assert np.all(np.linalg.eigvalsh(out[3:, 3:]) > 0)
    assert np.trace(out[3:, 3:]) == pytest.approx(np.radians(1.0) ** 2 * 0.06, rel=0.5)


def test_accuracy_cli_leave_one_out(scene, tmp_path, capsys):
    truth, surveyed, marks = scene
    gcps = tmp_path / "gcps.csv"
    gcps.write_text("id,easting,northing,height\n" + "".join(
        f"{g},{X[0]:.4f},{X[1]:.4f},{X[2]:.4f}\n" for g, X in surveyed.items()))
    marks_csv = tmp_path / "marks.csv"
    marks_csv.write_text("image,id,u,v\n" + "".join(
        f"{image},{m.point_id},{m.u:.3f},{m.v:.3f}\n" for image, ms in marks.items() for m in ms))
    calib = tmp_path / "calib.json"
    calib.write_text(json.dumps({"format": "georig-calibration", "version": 1, **CAMERA.to_dict()}))
    assert main(["accuracy", "--gcps", str(gcps), "--marks", str(marks_csv), "--calib", str(calib), "--crs",
                 SITE.crs, "-o", str(tmp_path / "loo")]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1].startswith("accuracy (PnP leave-one-out): 10 check")
    document = json.loads((tmp_path / "loo" / "accuracy.json").read_text())
    worst = max(document["points"], key=lambda p: p["d3D"])
    assert worst["id"] == BLUNDER_ID
    assert main(["accuracy", "--gcps", str(gcps), "--calib", str(calib)]) == 2
    assert "--marks" in capsys.readouterr().err
