"""PnP exterior orientation: accuracy, blunder detection, the Pix4D angles, degenerate input, 1-sigma."""
from __future__ import annotations

import numpy as np
import pytest

from core.errors import GeorigInputError
from core.geo.crs import ProjectedCRS
from core.geo.rotations import (R_VEHICLE_CV_AHEAD, R_world_vehicle_from_attitude, Rx, Ry, Rz,
                                angle_between_rotations_deg)
from core.pose.pnp import POSE_OK, POSE_REJECTED, solve_image_pose

from core.synthetic.scenes import make_scene
from core.synthetic.site import default_camera_model


def _flagged(pose):
    return sorted(p.id for p in pose.points if p.status != "OK")


@pytest.mark.parametrize("seed", range(8))
def test_twelve_gcps_one_40px_blunder(seed):
    scene = make_scene(seed, n_points=12, noise_px=0.4, blunder_px=40.0)
    pose = solve_image_pose(scene.camera, scene.gcps, scene.marks, image="frame.jpg")
    assert pose.status == POSE_OK
    assert np.linalg.norm(pose.position - scene.C_world) < 0.05
    assert angle_between_rotations_deg(pose.R_world_camera, scene.R_world_camera) < 0.1
    assert _flagged(pose) == scene.blunders
    blunder = next(p for p in pose.points if p.id == scene.blunders[0])
    assert 25.0 < blunder.residual_px < 60.0
    assert any(scene.blunders[0] in w for w in pose.warnings)
    assert pose.rmse_px < 1.0


def test_omega_phi_kappa_follow_pix4d_on_the_conventions_test_vector():
    # CONVENTIONS.md: a level front camera, heading 20.000 deg true at 40.0011 N, 83.0154 W, EPSG:32617:
    # omega = 90.000, phi = -21.296, kappa = 0.000.
    heading_grid = float(ProjectedCRS("EPSG:32617").grid_from_true_azimuth(20.0, 40.0011, -83.0154))
    R_world_camera = R_world_vehicle_from_attitude(heading_grid) @ R_VEHICLE_CV_AHEAD
    scene = make_scene(3, noise_px=0.2, n_blunders=0)
    C = scene.C_world
    rng = np.random.default_rng(7)
    gcps, marks = {}, []
    while len(gcps) < 10:
        X_camera = np.array([rng.uniform(-8, 8), rng.uniform(-3, 2), rng.uniform(8, 40)])
        X = C + R_world_camera @ X_camera
        uv = scene.camera.project_world(X[None], R_world_camera.T, C)[0]
        if 0 < uv[0] < 1280 and 0 < uv[1] < 960:
            gcps[f"P{len(gcps)}"] = X
            marks.append((f"P{len(gcps) - 1}", *(uv + rng.normal(0, 0.2, 2))))
    pose = solve_image_pose(scene.camera, gcps, marks)
    omega, phi, kappa = pose.opk_deg
    assert omega == pytest.approx(90.0, abs=0.03)
    assert phi == pytest.approx(-21.296, abs=0.03)
    assert kappa == pytest.approx(0.0, abs=0.03)
    # and the definition itself: R_world_patb = Rx(omega) Ry(phi) Rz(kappa)
    R_patb = Rx(omega) @ Ry(phi) @ Rz(kappa)
    assert np.allclose(R_patb, pose.R_world_camera @ np.diag([1.0, -1.0, -1.0]), atol=1e-12)


def test_fisheye_camera_and_two_gross_blunders():
    scene = make_scene(11, n_points=16, noise_px=0.4, blunder_px=150.0, n_blunders=2, camera=default_camera_model(model="fisheye"))
    pose = solve_image_pose(scene.camera, scene.gcps, scene.marks)
    assert _flagged(pose) == sorted(scene.blunders)
    assert np.linalg.norm(pose.position - scene.C_world) < 0.05
    assert angle_between_rotations_deg(pose.R_world_camera, scene.R_world_camera) < 0.1


def test_clean_marks_flag_nothing_and_rmse_matches_noise():
    scene = make_scene(5, n_points=25, noise_px=0.5, n_blunders=0)
    pose = solve_image_pose(scene.camera, scene.gcps, scene.marks)
    assert _flagged(pose) == []
    # RMS of 2-D residual norms of per-axis noise 0.5 px, shrunk by the 6 fitted parameters: about 0.66 px.
    assert 0.45 < pose.rmse_px < 0.9
    assert 0.35 < pose.sigma_px < 0.65


def test_one_sigma_matches_the_scatter_of_repeated_solutions():
    truth = make_scene(21, n_points=10, noise_px=0.0, n_blunders=0)
    rng = np.random.default_rng(0)
    errors, predicted = [], []
    for _ in range(40):
        marks = [(i, u + rng.normal(0, 1.0), v + rng.normal(0, 1.0)) for i, u, v in truth.marks]
        pose = solve_image_pose(truth.camera, truth.gcps, marks)
        errors.append(pose.position - truth.C_world)
        predicted.append([pose.std["E_m"], pose.std["N_m"], pose.std["H_m"]])
    ratio = np.std(errors, axis=0) / np.median(predicted, axis=0)
    assert np.all((ratio > 0.6) & (ratio < 1.6)), ratio


def test_fewer_than_four_marks_is_an_input_error():
    scene = make_scene(1, n_blunders=0)
    with pytest.raises(GeorigInputError, match="at least 4"):
        solve_image_pose(scene.camera, scene.gcps, scene.marks[:3], image="IMG_7.jpg")


def test_unknown_gcp_is_named_in_a_warning_and_left_out():
    scene = make_scene(2, n_blunders=0)
    marks = scene.marks + [("NOPE-9", 100.0, 100.0)]
    pose = solve_image_pose(scene.camera, scene.gcps, marks)
    assert any("NOPE-9" in w for w in pose.warnings)
    assert "NOPE-9" not in [p.id for p in pose.points]
    assert np.linalg.norm(pose.position - scene.C_world) < 0.05


def test_unknown_gcps_leaving_three_points_is_an_input_error():
    scene = make_scene(2, n_blunders=0)
    marks = scene.marks[:3] + [("X1", 10.0, 10.0), ("X2", 20.0, 20.0)]
    with pytest.raises(GeorigInputError, match="only 3"):
        solve_image_pose(scene.camera, scene.gcps, marks)


def test_collinear_gcps_are_refused():
    scene = make_scene(4, n_blunders=0)
    C, R = scene.C_world, scene.R_world_camera
    gcps, marks = {}, []
    for k, s in enumerate(np.linspace(-6, 6, 7)):
        X = C + R @ np.array([s, 1.5, 20.0 + 0.8 * s])  # a straight kerb seen obliquely
        uv = scene.camera.project_world(X[None], R.T, C)[0]
        gcps[f"K{k}"] = X
        marks.append((f"K{k}", *uv))
    with pytest.raises(GeorigInputError, match="one line"):
        solve_image_pose(scene.camera, gcps, marks)


def test_gcps_at_one_place_are_refused():
    scene = make_scene(4, n_blunders=0)
    point = next(iter(scene.gcps.values()))
    gcps = {f"S{k}": point + np.array([0.001 * k, 0.0, 0.0005 * k]) for k in range(5)}
    marks = [(f"S{k}", 600.0 + k, 400.0) for k in range(5)]
    with pytest.raises(GeorigInputError, match="one place"):
        solve_image_pose(scene.camera, gcps, marks)


@pytest.mark.parametrize("seed", range(3))
def test_random_marks_are_rejected_not_reported_as_a_pose(seed):
    scene = make_scene(seed, n_points=8, noise_px=0.0, n_blunders=0)
    rng = np.random.default_rng(seed)
    marks = [(i, rng.uniform(0, 1280), rng.uniform(0, 960)) for i, _, _ in scene.marks]
    pose = solve_image_pose(scene.camera, scene.gcps, marks)
    assert pose.status == POSE_REJECTED
    assert "RMSE" in pose.message or "behind the camera" in pose.message


def test_marks_accept_mark_objects_and_centring_handles_utm_values():
    from core.records.marks import Mark

    scene = make_scene(8, n_blunders=0, noise_px=0.0)
    marks = [Mark("img.jpg", i, u, v) for i, u, v in scene.marks]
    pose = solve_image_pose(scene.camera, scene.gcps, marks)
    assert np.linalg.norm(pose.position - scene.C_world) < 1e-4  # noise-free: exact up to numerics
    assert angle_between_rotations_deg(pose.R_world_camera, scene.R_world_camera) < 1e-5
