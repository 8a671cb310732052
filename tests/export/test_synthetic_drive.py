"""The synthetic drive and its dataset: exact truth, GPST epochs, Eq. 5 mtime, VFR frames, a faithful render."""
from __future__ import annotations

import csv

import cv2
import numpy as np
import pytest

from core.geo.rotations import Rx
from core.synthetic.drive import GroundRenderer, make_drive
from core.synthetic.site import default_camera_model
from core.timing.gpstime import gpst_from_utc
from core.video.reader import probe

pytestmark = pytest.mark.xdist_group("export")


def test_dataset_files_match_the_truth(turn_drive):
    from core.trajectory import read_trajectory

    truth, paths = turn_drive
    info = probe(paths.videos["front"])
    assert info.frame_count == 720 and abs(info.nominal_fps - 36.0) < 0.05
    spacing = np.diff(info.frame_times_s)
    assert spacing.std() > 5e-4  # variable frame times: only PTS gives them
    assert abs(info.mtime_utc - (truth.video_start_utc + info.duration_s)) < 1e-5  # Eq. 5 holds
    trajectory = read_trajectory(paths.trajectory_pos)
    assert trajectory.time_scale == "GPST"
    assert np.abs(trajectory.t_utc - truth.gnss_t_utc).max() < 1e-3
    gpst = gpst_from_utc(trajectory.t_utc)
    assert np.abs(gpst * 5 - np.round(gpst * 5)).max() < 1e-3  # epochs on the receiver's 0.2 s GPST grid
    assert abs(np.median(np.diff(trajectory.t_utc)) - 0.2) < 1e-6
    e, n = truth.crs.to_projected(trajectory.lat, trajectory.lon)
    exact = truth.truth_at(trajectory.t_utc)
    assert np.hypot(e - exact.antenna[:, 0], n - exact.antenna[:, 1]).max() < 0.001
    with open(paths.gcps_csv, newline="") as handle:
        gcps = list(csv.DictReader(handle))
    assert len(gcps) == len(truth.gcps) >= 15 and float(gcps[0]["easting"]) > 300000


def test_lever_arm_and_speed_of_the_truth():
    drive = make_drive("turn")
    sample = drive.truth_at(drive.video_start_utc + np.array([0.0, 10.0, 19.9]))
    lever = sample.cameras["front"].C_world - sample.antenna
    assert np.allclose(np.linalg.norm(lever, axis=1), np.linalg.norm([1.85, -0.15, -0.40]))
    assert np.allclose(sample.speed_mps, 11.2)
    assert abs(((sample.heading_true_deg[2] - sample.heading_true_deg[0]) % 360.0) - 90.0) < 0.01


def test_renderer_maps_every_pixel_to_the_ground_point_the_camera_model_sees():
    """Exact geometry of the render: a pixel's texture lookup is where the camera model's ray meets the ground."""
    drive = make_drive("grade", duration_s=4.0)  # a tilted ground plane
    model = default_camera_model((640, 480))
    renderer = GroundRenderer(drive, model)
    pose = drive.truth_at([drive.video_start_utc + 1.0]).cameras["front"]
    C, R_world_camera = pose.C_world[0], pose.R_world_camera[0]
    map_u, map_v = renderer.texture_coordinates(C, R_world_camera)
    pixels = np.array([[5.0, 470.0], [320.0, 400.0], [630.0, 300.0], [100.0, 260.0], [600.0, 475.0]])
    rays = model.rays(pixels) @ R_world_camera.T
    E0, N0, h0, gE, gN = drive.ground
    for (u, v), ray in zip(pixels.astype(int), rays):
        # Intersect C + s * ray with h = h0 + gE (E - E0) + gN (N - N0).
        normal = np.array([-gE, -gN, 1.0])
        s = (h0 - gE * E0 - gN * N0 - normal @ C) / (normal @ ray)
        X = C + s * ray
        assert s > 0
        expected = renderer.texture_pixel_of(X[0], X[1])
        assert abs(map_u[v, u] - expected[0]) < 0.02 and abs(map_v[v, u] - expected[1]) < 0.02


def test_rendered_target_shows_its_checker_where_the_camera_model_projects_it():
    drive = make_drive("straight", duration_s=4.0)
    model = default_camera_model((640, 480))
    renderer = GroundRenderer(drive, model)
    gcp = drive.gcps[0]
    X = np.array([gcp.easting, gcp.northing, gcp.height])
    C = X + np.array([0.9, 0.3, 3.0])
    # Looking down, image x to the east, image y to the south, off-centre so that the distortion matters.
    R_world_camera = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]) @ Rx(-4.0)
    image = cv2.cvtColor(renderer.render(C, R_world_camera), cv2.COLOR_BGR2GRAY).astype(float)

    def value_at(d_east, d_north):
        uv = model.project_world((X + [d_east, d_north, 0.0])[None], R_world_camera.T, C)[0]
        return image[int(round(uv[1])), int(round(uv[0]))]

    # White quadrants north-east and south-west of the centre, black ones south-east and north-west.
    white = [value_at(0.17, 0.17), value_at(-0.17, -0.17)]
    black = [value_at(0.17, -0.17), value_at(-0.17, 0.17)]
    assert min(white) > max(black) + 100, (white, black)
    # The sky is above the horizon of a forward camera.
    forward = drive.truth_at([drive.video_start_utc]).cameras["front"]
    view = renderer.render(forward.C_world[0], forward.R_world_camera[0])
    assert tuple(view[5, 320]) != tuple(view[470, 320]) and view[5, 320, 0] > view[5, 320, 2]
