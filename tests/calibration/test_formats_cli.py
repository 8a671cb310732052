"""Calibration files (JSON, OpenCV YAML, COLMAP, Metashape), the spec-sheet camera, and `georig calibrate`."""
from __future__ import annotations

import json
import re

import cv2
import numpy as np
import pytest

from cli.main import main
from core.calibration import formats
from core.calibration.preview import undistorted
from core.calibration.specsheet import camera_from_spec_sheet, spec_sheet_document
from core.camera.model import CameraModel

PINHOLE = CameraModel("pinhole", (640, 480), np.array([[530.0, 0.4, 321.5], [0, 528.0, 238.2], [0, 0, 1]]),
                      [-0.27, 0.09, 0.0012, -0.0004, 0.03])
FISHEYE = CameraModel("fisheye", (800, 600), np.array([[270.0, 0, 401.2], [0, 270.8, 301.1], [0, 0, 1]]),
                      [0.04, -0.015, 0.003, -0.0008])


def _points(n=50):
    rng = np.random.default_rng(0)
    return np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(-0.4, 0.4, n), rng.uniform(1, 3, n)])


@pytest.mark.parametrize("camera", [PINHOLE, FISHEYE])
def test_opencv_yaml_round_trip(camera, tmp_path):
    path = formats.write_opencv_yaml(tmp_path / "c.yml", camera, 0.2)
    back = formats.read_opencv_yaml(path)
    assert back.model == camera.model and back.image_size == camera.image_size
    assert np.allclose(back.project(_points()), camera.project(_points()), atol=1e-9)


def test_colmap_line_shifts_the_principal_point_by_half_a_pixel():
    fields = formats.colmap_camera_line(PINHOLE).split()
    assert fields[1] == "FULL_OPENCV" and fields[2:4] == ["640", "480"]
    assert float(fields[6]) == pytest.approx(322.0) and float(fields[7]) == pytest.approx(238.7)
    no_k3 = CameraModel("pinhole", (640, 480), PINHOLE.K, [-0.27, 0.09, 0.0012, -0.0004, 0.0])
    assert formats.colmap_camera_line(no_k3).split()[1] == "OPENCV"
    fisheye = formats.colmap_camera_line(FISHEYE).split()
    assert fisheye[1] == "OPENCV_FISHEYE" and [float(v) for v in fisheye[8:]] == pytest.approx(list(FISHEYE.dist))


def test_metashape_xml_projects_like_the_camera(tmp_path):
    camera = CameraModel("pinhole", (640, 480), np.array([[530.0, 0, 321.5], [0, 528.0, 238.2], [0, 0, 1]]),
                         PINHOLE.dist)
    text = formats.write_metashape_xml(tmp_path / "c.xml", camera).read_text()
    assert "<projection>frame</projection>" in text and "<b1>2.0</b1>" in text
    assert np.allclose(formats.metashape_project(camera, _points()), camera.project(_points()), atol=1e-9)
    assert "<projection>fisheye</projection>" in formats.metashape_xml_text(FISHEYE)


def test_spec_sheet_k_is_eq_16():
    camera = camera_from_spec_sheet(13.0, (10.88, 8.704), (640, 512))
    assert camera.fx == pytest.approx(640 / 10.88 * 13.0) and camera.fy == pytest.approx(512 / 8.704 * 13.0)
    assert (camera.cx, camera.cy) == (319.5, 255.5)
    document = spec_sheet_document(13.0, (10.88, 8.704), (640, 512))
    assert document["health"][0]["code"] == "spec_sheet" and CameraModel.from_dict(document).fx == camera.fx


def test_undistorted_preview_straightens_the_board(real_data):
    image = cv2.imread(str(real_data / "opencv_left" / "left12.jpg"), cv2.IMREAD_GRAYSCALE)
    calib = formats.read_opencv_yaml(real_data / "opencv_left" / "left_intrinsics.yml")
    rectified, K_new = undistorted(image, calib, alpha=0.0)
    ok, corners = cv2.findChessboardCorners(rectified, (9, 6))
    assert ok and rectified.shape == image.shape
    corners = cv2.cornerSubPix(rectified, corners, (5, 5), (-1, -1), (3, 30, 1e-3)).reshape(6, 9, 2)
    # In the undistorted image every board row is a straight line: residual of a line fit, px.
    worst = 0.0
    for row in corners:
        centred = row - row.mean(axis=0)
        worst = max(worst, np.linalg.svd(centred, compute_uv=False)[1] / np.sqrt(len(row)))
    assert worst < 0.3
    ok, raw = cv2.findChessboardCorners(image, (9, 6))
    raw = raw.reshape(6, 9, 2)
    assert max(np.linalg.svd(r - r.mean(axis=0), compute_uv=False)[1] / 3 for r in raw) > 1.0


def test_cli_writes_every_output_and_camera_model_reads_it(real_data, tmp_path, capsys):
    out = tmp_path / "out"
    status = main(["calibrate", str(real_data / "opencv_left"), "--board", "9x6", "--square", "0.025",
                   "-o", str(out / "left.json"), "--preview", str(out / "preview"), "--export-opencv",
                   str(out / "left.yml"), "--export-colmap", str(out / "cameras.txt"), "--export-metashape",
                   str(out / "left.xml"), "--quiet"])
    printed = capsys.readouterr().out.strip().splitlines()
    assert status == 0
    assert printed[-1].startswith("calibrated pinhole 640x480: 13 frames, 13 boards found, 13 used, 0 rejected")
    assert "verdict" in printed[-1] and "coverage 76 %" in printed[-1]  # the top-left and bottom-left zones are thin
    relocated = next(line for line in printed if line.startswith("corners "))
    assert "in 13 views" in relocated and "outward bias" in relocated
    document = json.loads((out / "left.json").read_text())
    assert document["format"] == "georig-calibration" and document["version"] == 1
    assert document["rmse_px"] <= 0.25 and len(document["frames"]) == 13
    assert all(frame["used"] and frame["rmse_px"] > 0 for frame in document["frames"])
    assert {"fx", "fy", "cx", "cy", "k1"} <= set(document["std"])
    camera = CameraModel.load(out / "left.json")
    assert np.allclose(camera.K, document["K"])
    assert np.allclose(formats.read_opencv_yaml(out / "left.yml").K, camera.K)
    # one camera line: OPENCV, or FULL_OPENCV when k3 is free (it is, once the outlier corners leave the selection)
    assert len(re.findall(r"^1 (?:FULL_)?OPENCV ", (out / "cameras.txt").read_text(), re.M)) == 1
    assert sorted(p.name for p in (out / "preview").iterdir())[0] == "coverage.png"
    assert len(list((out / "preview").glob("preview_*.png"))) == 3


def test_cli_spec_sheet_writes_a_flagged_calibration(tmp_path, capsys):
    out = tmp_path / "spec.json"
    status = main(["calibrate", "--spec-sheet", "13", "10.88", "8.704", "640", "512", "-o", str(out)])
    assert status == 0
    assert capsys.readouterr().out.strip().splitlines()[-1].startswith("spec-sheet pinhole 640x512: fx 764.7 px")
    camera = CameraModel.load(out)
    assert camera.fx == pytest.approx(640 / 10.88 * 13) and np.all(camera.dist == 0)
    assert json.loads(out.read_text())["health"][0]["code"] == "spec_sheet"


def test_cli_without_board_is_a_usage_error(real_data, tmp_path, capsys):
    status = main(["calibrate", str(real_data / "opencv_left"), "-o", str(tmp_path / "c.json")])
    assert status == 2 and "--board COLSxROWS" in capsys.readouterr().err
