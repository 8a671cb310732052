"""`georig rig solve` end to end: an RTKLIB .pos, frames.csv as the export writes it, lat/lon GCPs, marks."""
from __future__ import annotations

import datetime as dt
import json

import numpy as np
import pytest

from cli.main import main
from core.geo.rotations import angle_between_rotations_deg
from core.records.marks import Mark, write_marks
from core.rig import Rig
from core.trajectory.writers import write_rtklib_pos

from core.synthetic.scenes import make_rig_scene
from core.synthetic.site import SITE


def _iso_ms(t: float) -> str:
    ms = int(round(t * 1000))
    return dt.datetime.fromtimestamp(ms // 1000, tz=dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S") + \
        f".{ms % 1000:03d}Z"


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    scene = make_rig_scene(seed=7, camera_names=("front",), frame_step=2)
    folder = tmp_path_factory.mktemp("rigcli")
    write_rtklib_pos(folder / "drive.pos", scene.drive.trajectory(), time_scale="GPST")
    rows = ["image,camera,video,frame_index,video_time_s,utc,crs,time_offset_s"]
    for f in scene.frames:
        name = f["image"].split("/")[-1]
        rows.append(f"{name},{f['camera']},front.mp4,{f['frame_index']},{f['frame_index'] * 0.2:.3f},"
                    f"{_iso_ms(f['utc_s'])},{SITE.crs},0")
    (folder / "frames.csv").write_text("\n".join(rows) + "\n")
    crs = SITE.projected()
    lines = ["id,lat,lon,height"]
    for point_id, (e, n, h) in scene.gcps.items():
        lat, lon = crs.to_geographic(e, n)
        lines.append(f"{point_id},{lat:.10f},{lon:.10f},{h:.4f}")
    (folder / "gcps.csv").write_text("\n".join(lines) + "\n")
    # marks name the images with their folder, as a user's tool might; frames.csv has bare names
    write_marks(folder / "marks.csv", [Mark(image, *m) for image, marks in scene.marks.items() for m in marks])
    calib = {"format": "georig-calibration", "version": 1, **scene.camera.to_dict()}
    (folder / "calib.json").write_text(json.dumps(calib))
    nominal = scene.nominal["front"]
    rig = {"format": "georig-rig", "version": 1, "cameras": [
        {"name": "front", "calibration": "calib.json", "lever_arm_m": nominal.lever_arm_m.tolist(),
         "boresight_deg": nominal.boresight_deg, "time_offset_s": 0.0, "make": "Tesla"}]}
    (folder / "rig.json").write_text(json.dumps(rig))
    return scene, folder


def _args(folder, *extra):
    return ["rig", "solve", "--rig", str(folder / "rig.json"), "--trajectory", str(folder / "drive.pos"),
            "--frames", str(folder / "frames.csv"), "--gcps", str(folder / "gcps.csv"),
            "--marks", str(folder / "marks.csv"), *extra]


@pytest.mark.slow
def test_cli_rig_solve_writes_the_solved_rig(project, tmp_path, capsys):
    scene, folder = project
    out = tmp_path / "out" / "rig_solved.json"
    assert main(_args(folder, "-o", str(out))) == 0
    printed = capsys.readouterr().out.strip().splitlines()
    assert printed[-1].startswith("rig solve: 1 camera(s) solved (front ok)")
    solved = Rig.load(out)
    front = solved.camera("front")
    assert front.calibration == (folder / "calib.json").resolve()  # the path is rewritten relative to the output
    assert front.extra["make"] == "Tesla"                          # unknown keys survive
    assert angle_between_rotations_deg(front.R_vehicle_camera, scene.truth["front"].R_vehicle_camera) < 0.05
    assert np.linalg.norm(front.lever_arm_m - scene.truth["front"].lever_arm_m) < 0.03
    assert abs(front.time_offset_s - scene.offset_s) < 0.010
    assert front.extra["std"]["time_offset_s"] > 0


def test_cli_rig_solve_unknown_camera_exits_2(project, tmp_path, capsys):
    _, folder = project
    assert main(_args(folder, "--camera", "rear", "-o", str(tmp_path / "r.json"))) == 2
    err = capsys.readouterr().err
    assert "no camera named 'rear'" in err and "Traceback" not in err
    assert not (tmp_path / "r.json").exists()


def test_cli_rig_solve_gcps_in_the_wrong_crs_exit_2(project, tmp_path, capsys):
    _, folder = project
    wrong = tmp_path / "gcps_wrong.csv"
    wrong.write_text("id,easting,northing,height\nA,500000,5000000,200\nB,500010,5000010,200\n")
    args = _args(folder, "-o", str(tmp_path / "r.json"))
    args[args.index(str(folder / "gcps.csv"))] = str(wrong)
    assert main(args) == 2
    assert "km from the trajectory" in capsys.readouterr().err
