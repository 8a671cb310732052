"""GCP and marks files, POSES.json and `georig pnp` end to end, including the bad-input cases of issue 8."""
from __future__ import annotations

import json

import numpy as np
import pytest

from cli.main import main
from core.errors import GeorigInputError
from core.geo.crs import ProjectedCRS
from core.geo.rotations import angle_between_rotations_deg
from core.pose.gcps import read_gcps
from core.records.marks import Mark, group_by_image, read_marks, write_marks
from core.pose.poses_io import read_poses

from core.synthetic.scenes import make_scene
from core.synthetic.site import SITE


def _write_calibration(path, camera):
    document = {"format": "georig-calibration", "version": 1, **camera.to_dict(), "rmse_px": 0.3}
    path.write_text(json.dumps(document))
    return path


def _write_gcps(path, gcps):
    lines = ["id,easting,northing,height"] + [f"{i},{x:.4f},{y:.4f},{z:.4f}" for i, (x, y, z) in gcps.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


def _write_scene_files(tmp_path, scenes):
    gcps = {}
    marks = []
    for k, scene in enumerate(scenes):
        gcps.update({f"{i}_{k}": x for i, x in scene.gcps.items()})
        marks += [Mark(f"img{k}.jpg", f"{i}_{k}", u, v) for i, u, v in scene.marks]
    return (_write_calibration(tmp_path / "calib.json", scenes[0].camera), _write_gcps(tmp_path / "gcps.csv", gcps),
            write_marks(tmp_path / "marks.csv", marks))


def test_gcp_reader_projected_and_geographic(tmp_path):
    path = tmp_path / "g.csv"
    path.write_text("# surveyed 2026-05-01\nid,easting,northing,height\nA,330000.125,4430000.5,221.3\n\n"
                    "B,330010,4430005,222\n")
    gcps = read_gcps(path, crs=SITE.crs)
    assert gcps.crs == SITE.crs and len(gcps) == 2
    assert np.allclose(gcps.points["A"], [330000.125, 4430000.5, 221.3])
    geo = tmp_path / "geo.csv"
    geo.write_text("id,lat,lon,height\nP1,40.0011,-83.0154,221.0\nP2,40.0012,-83.0150,222.5\n")
    gcps = read_gcps(geo)
    assert gcps.crs == SITE.crs  # the UTM zone of the centroid
    e, n = ProjectedCRS(SITE.crs).to_projected(40.0012, -83.0150)
    assert np.allclose(gcps.points["P2"], [e, n, 222.5], atol=1e-6)


def test_non_numeric_gcp_coordinate_names_the_line(tmp_path):
    path = tmp_path / "g.csv"
    path.write_text("id,easting,northing,height\nA,330000,4430000,221\nB,330010,44300O5,222\n")
    with pytest.raises(GeorigInputError) as info:
        read_gcps(path)
    assert info.value.line == 3
    assert "g.csv:3" in str(info.value) and "northing" in str(info.value) and "44300O5" in str(info.value)


@pytest.mark.parametrize("text, fragment", [
    ("id,easting,northing,height\nA,1,2,3\nA,4,5,6\n", "listed twice"),
    ("name,x\nA,1\n", "header"),
    ("id,lat,lon,height\nA,95,10,1\n", "out of range"),
    ("id,easting,northing,height\nA,1,2\n", "missing height"),
    ("", "empty"),
])
def test_bad_gcp_files(tmp_path, text, fragment):
    path = tmp_path / "g.csv"
    path.write_text(text)
    with pytest.raises(GeorigInputError, match=fragment):
        read_gcps(path)


def test_marks_round_trip_and_errors(tmp_path):
    marks = [Mark("a b.jpg", "G1", 10.5, 20.25), Mark("a b.jpg", "G,2", 30.0, 40.0), Mark("c.jpg", "G1", 1.0, 2.0)]
    path = write_marks(tmp_path / "m.csv", marks)
    back = group_by_image(read_marks(path))
    assert [(m.point_id, m.u, m.v) for m in back["a b.jpg"]] == [("G1", 10.5, 20.25), ("G,2", 30.0, 40.0)]
    assert back["c.jpg"][0].line == 4
    bad = tmp_path / "bad.csv"
    bad.write_text("image,id,u,v\na.jpg,G1,10,20\na.jpg,G2,ten,20\n")
    with pytest.raises(GeorigInputError, match=r"bad.csv:3: u 'ten' is not a number"):
        read_marks(bad)


def test_cli_pnp_writes_poses_with_health_table(tmp_path, capsys):
    scenes = [make_scene(seed, n_points=12) for seed in (31, 32)]
    calib, gcps, marks = _write_scene_files(tmp_path, scenes)
    out = tmp_path / "poses.json"
    assert main(["pnp", "--calib", str(calib), "--gcps", str(gcps), "--marks", str(marks), "--crs", SITE.crs,
                 "-o", str(out)]) == 0
    captured = capsys.readouterr()
    assert "2 image(s) solved" in captured.out.strip().splitlines()[-1]
    document = read_poses(out)
    assert document["format"] == "georig-poses" and document["crs"] == SITE.crs
    for k, scene in enumerate(scenes):
        entry = next(e for e in document["images"] if e["image"] == f"img{k}.jpg")
        assert np.linalg.norm(entry["position"] - scene.C_world) < 0.05
        assert angle_between_rotations_deg(entry["R_world_camera"], scene.R_world_camera) < 0.1
        flagged = [p["id"] for p in entry["points"] if p["status"] == "OUTLIER"]
        assert flagged == [f"{scene.blunders[0]}_{k}"]
        assert set(entry["std"]) == {"E_m", "N_m", "H_m", "omega_deg", "phi_deg", "kappa_deg"}
        assert 0 < entry["std"]["E_m"] < 0.05
    health = {p["id"]: p for p in document["points"]}
    assert len(health) == 24
    blunder = health[f"{scenes[0].blunders[0]}_0"]
    assert blunder["observations"] == 1 and blunder["status"] == "OUTLIER" and blunder["mean_error_px"] > 20
    good = health["G1_1"] if "G1_1" not in [f"{s.blunders[0]}_1" for s in scenes] else health["G2_1"]
    assert good["status"] == "OK" and good["rms_error_px"] < 2.0


def test_cli_pnp_fewer_than_four_marks_exits_2(tmp_path, capsys):
    scene = make_scene(40, n_points=12, n_blunders=0)
    scene.marks[:] = scene.marks[:3]
    calib, gcps, marks = _write_scene_files(tmp_path, [scene])
    status = main(["pnp", "--calib", str(calib), "--gcps", str(gcps), "--marks", str(marks), "-o",
                   str(tmp_path / "p.json")])
    err = capsys.readouterr().err.strip()
    assert status == 2 and "Traceback" not in err
    error = err.splitlines()[-1]
    assert error.startswith("georig: error: ") and "marks.csv:2" in error
    assert "img0.jpg" in error and "at least 4" in error
    assert not (tmp_path / "p.json").exists()


def test_cli_pnp_unknown_gcp_warns_with_its_name(tmp_path, capsys):
    scene = make_scene(41, n_points=10, n_blunders=0)
    calib, gcps, marks = _write_scene_files(tmp_path, [scene])
    with open(marks, "a") as handle:
        handle.write("img0.jpg,GHOST-17,100.0,200.0\n")
    assert main(["pnp", "--calib", str(calib), "--gcps", str(gcps), "--marks", str(marks), "--crs", SITE.crs,
                 "-o", str(tmp_path / "p.json")]) == 0
    err = capsys.readouterr().err
    assert "GHOST-17" in err and "warning" in err


def test_cli_pnp_non_numeric_gcp_exits_2_with_line(tmp_path, capsys):
    scene = make_scene(42, n_points=6, n_blunders=0)
    calib, gcps, marks = _write_scene_files(tmp_path, [scene])
    lines = gcps.read_text().splitlines()
    lines[4] = lines[4].split(",")[0] + ",abc,4430000,221"
    gcps.write_text("\n".join(lines) + "\n")
    assert main(["pnp", "--calib", str(calib), "--gcps", str(gcps), "--marks", str(marks), "-o",
                 str(tmp_path / "p.json")]) == 2
    err = capsys.readouterr().err
    assert "gcps.csv:5" in err and "easting 'abc' is not a number" in err


def test_cli_pnp_collinear_gcps_exit_2(tmp_path, capsys):
    scene = make_scene(43, n_points=6, n_blunders=0)
    C, R = scene.C_world, scene.R_world_camera
    gcps = {}
    marks = []
    for k, s in enumerate(np.linspace(-5, 5, 6)):
        X = C + R @ np.array([s, 1.2, 15.0])
        gcps[f"L{k}"] = X
        marks.append((f"L{k}", *scene.camera.project_world(X[None], R.T, C)[0]))
    scene.gcps.clear(); scene.gcps.update(gcps); scene.marks[:] = marks
    calib, gcps_path, marks_path = _write_scene_files(tmp_path, [scene])
    assert main(["pnp", "--calib", str(calib), "--gcps", str(gcps_path), "--marks", str(marks_path), "-o",
                 str(tmp_path / "p.json")]) == 2
    assert "one line" in capsys.readouterr().err


def test_cli_pnp_skip_bad_keeps_the_good_images(tmp_path, capsys):
    good, bad = make_scene(44, n_points=8, n_blunders=0), make_scene(45, n_points=8, n_blunders=0)
    bad.marks[:] = bad.marks[:2]
    calib, gcps, marks = _write_scene_files(tmp_path, [good, bad])
    out = tmp_path / "p.json"
    assert main(["pnp", "--calib", str(calib), "--gcps", str(gcps), "--marks", str(marks), "--crs", SITE.crs,
                 "--skip-bad", "-o", str(out)]) == 0
    assert "img1.jpg" in capsys.readouterr().err
    document = read_poses(out)
    assert [e["image"] for e in document["images"]] == ["img0.jpg"]
    assert document["rejected"][0]["image"] == "img1.jpg" and "at least 4" in document["rejected"][0]["reason"]
