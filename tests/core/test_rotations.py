"""The angle conventions of CONVENTIONS.md, checked against its test vector and by round trips."""
import numpy as np
import pytest

from core.geo.crs import ProjectedCRS, utm_epsg_for
from core.geo.rotations import (
    R_vehicle_camera_from_boresight, R_world_camera_from_opk, R_world_vehicle_from_attitude,
    angle_between_rotations_deg, boresight_from_R_vehicle_camera, opk_from_R_world_camera,
    optical_axis_azimuth_true, ypr_from_R_world_camera)


def test_conventions_test_vector_level_front_camera():
    """CONVENTIONS.md: heading 20 deg true at 40.0011 N, 83.0154 W in EPSG:32617."""
    lat, lon = 40.0011, -83.0154
    crs = ProjectedCRS("EPSG:32617")
    gamma = crs.meridian_convergence_deg(lat, lon)
    assert gamma == pytest.approx(-1.296, abs=0.001)
    heading_grid = float(crs.grid_from_true_azimuth(20.0, lat, lon))
    R_world_vehicle = R_world_vehicle_from_attitude(heading_grid)
    R_world_camera = R_world_vehicle @ R_vehicle_camera_from_boresight(0, 0, 0)
    omega, phi, kappa = opk_from_R_world_camera(R_world_camera)
    assert (omega, phi, kappa) == pytest.approx((90.0, -21.296, 0.0), abs=0.0005)
    assert ypr_from_R_world_camera(R_world_camera, gamma) == pytest.approx((20.0, 90.0, 0.0), abs=1e-6)
    assert optical_axis_azimuth_true(R_world_camera, gamma) == pytest.approx(20.0, abs=1e-9)


def test_lever_arm_rotation_is_eq7():
    heading_grid = 33.0
    lever = np.array([1.2, -0.4, 0.3])
    theta = np.radians(90 - heading_grid)
    d = R_world_vehicle_from_attitude(heading_grid) @ lever
    assert d[0] == pytest.approx(lever[0] * np.cos(theta) - lever[1] * np.sin(theta))
    assert d[1] == pytest.approx(lever[0] * np.sin(theta) + lever[1] * np.cos(theta))
    assert d[2] == pytest.approx(lever[2])


def test_boresight_directions():
    axis = lambda R: R[:, 2]  # optical axis in the vehicle frame
    assert axis(R_vehicle_camera_from_boresight(0, 0, 0)) == pytest.approx([1, 0, 0])
    assert axis(R_vehicle_camera_from_boresight(90, 0, 0)) == pytest.approx([0, -1, 0], abs=1e-12)  # right
    assert axis(R_vehicle_camera_from_boresight(180, 0, 0)) == pytest.approx([-1, 0, 0], abs=1e-12)
    assert axis(R_vehicle_camera_from_boresight(0, 10, 0))[2] > 0  # tilted up
    # roll clockwise seen from behind: the camera's right side (x) goes down
    assert R_vehicle_camera_from_boresight(0, 0, 10)[:, 0][2] < 0


@pytest.mark.parametrize("angles", [(0, 0, 0), (-135, 5, -2), (179, -20, 30), (45, 89.5, 1)])
def test_boresight_round_trip(angles):
    R = R_vehicle_camera_from_boresight(*angles)
    back = boresight_from_R_vehicle_camera(R)
    assert angle_between_rotations_deg(R, R_vehicle_camera_from_boresight(back["yaw"], back["pitch"], back["roll"])) < 1e-9
    assert (back["yaw"], back["pitch"], back["roll"]) == pytest.approx(angles, abs=1e-7)


@pytest.mark.parametrize("opk", [(90, -21.296, 0), (10, 5, -170), (-30, 60, 45)])
def test_opk_round_trip(opk):
    R = R_world_camera_from_opk(*opk)
    assert opk_from_R_world_camera(R) == pytest.approx(opk, abs=1e-9)


def test_xmp_nadir_camera_top_north_is_zero():
    # nadir camera, image top to the north: cv x (right) = E, cv y (down in image) = S, cv z = down
    R_world_camera = np.column_stack([[1, 0, 0], [0, -1, 0], [0, 0, -1]]).astype(float)
    assert ypr_from_R_world_camera(R_world_camera, 0.0) == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)


def test_xmp_level_camera_looking_east_tilted():
    R = R_world_vehicle_from_attitude(90.0) @ R_vehicle_camera_from_boresight(0, -10, 0)
    yaw, pitch, roll = ypr_from_R_world_camera(R, 0.0)
    assert (yaw, pitch, roll) == pytest.approx((90.0, 80.0, 0.0), abs=1e-9)


def test_utm_zone():
    assert utm_epsg_for(40.0, -83.0) == "EPSG:32617"
    assert utm_epsg_for(-33.9, 18.4) == "EPSG:32734"
    assert utm_epsg_for(45.2, 13.9) == "EPSG:32633"


def test_projected_round_trip():
    crs = ProjectedCRS("EPSG:32617")
    e, n, h = crs.to_projected(40.0011, -83.0154, 210.0)
    lat, lon, h2 = crs.to_geographic(e, n, h)
    assert (lat, lon, h2) == pytest.approx((40.0011, -83.0154, 210.0), abs=1e-9)
    assert 300_000 < e < 400_000 and 4_400_000 < n < 4_500_000


def test_independent_truth_construction_agrees_with_the_solvers_rotations_and_lenses():
    """core.synthetic.independent (vectors and written-out lens formulas, what synthetic truth is built with)
    against core.geo.rotations and CameraModel (what the solvers use): a convention error in either fails here."""
    from core.camera import CameraModel
    from core.geo.rotations import R_vehicle_camera_from_boresight, R_world_vehicle_from_attitude
    from core.synthetic.independent import boresight_axes, project, vehicle_axes

    rng = np.random.default_rng(4)
    for _ in range(50):
        h, p, r = rng.uniform(-180, 360), rng.uniform(-30, 30), rng.uniform(-30, 30)
        assert np.allclose(vehicle_axes(h, p, r), R_world_vehicle_from_attitude(h, p, r), atol=1e-12)
        y, p, r = rng.uniform(-180, 180), rng.uniform(-40, 40), rng.uniform(-40, 40)
        assert np.allclose(boresight_axes(y, p, r), R_vehicle_camera_from_boresight(y, p, r), atol=1e-12)
    X = np.column_stack([rng.uniform(-4, 4, 200), rng.uniform(-3, 3, 200), rng.uniform(2, 40, 200)])
    for camera in (CameraModel("pinhole", (1280, 960), [[1010.0, 0, 645.0], [0, 1005.0, 478.0], [0, 0, 1]],
                               [-0.21, 0.06, 0.0008, -0.0004, -0.01]),
                   CameraModel("fisheye", (1280, 960), [[520.0, 0, 641.0], [0, 520.0, 482.0], [0, 0, 1]],
                               [0.05, -0.01, 0.003, -0.001])):
        assert np.abs(project(camera.model, camera.K, camera.dist, X) - camera.project(X)).max() < 1e-6
