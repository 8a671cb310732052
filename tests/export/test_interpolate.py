"""Heading, lever arm and interpolation against analytic drives, and the paper's look-ahead heading's bias."""
from __future__ import annotations

import numpy as np
import pytest

from core.geo.crs import ProjectedCRS
from core.geo.rotations import Rz
from core.georef.camera_pose import camera_poses
from core.georef.interpolate import REASON_GAP, REASON_OUTSIDE, TrajectoryInterpolator
from core.rig import RigCamera
from core.synthetic.drive import make_drive
from core.trajectory.model import Trajectory


def _angle_error(a, b):
    return np.abs((np.asarray(a) - np.asarray(b) + 180.0) % 360.0 - 180.0)


def _frame_times(truth, fps=5.0, phase=0.0123):
    return truth.video_start_utc + phase + np.arange(0.0, truth.duration_s - 0.1, 1.0 / fps)


@pytest.fixture(scope="module")
def turn():
    return make_drive("turn")


def test_conventions_test_vector():
    """CONVENTIONS.md: level front camera, heading 20 deg true at 40.0011 N, 83.0154 W in EPSG:32617."""
    crs = ProjectedCRS("EPSG:32617")
    gamma = crs.meridian_convergence_deg(40.0011, -83.0154)
    e0, n0 = crs.to_projected(40.0011, -83.0154)
    t = 1.7e9 + np.arange(0.0, 4.0, 0.2)
    grid = np.radians(20.0 - gamma)
    lat, lon = crs.to_geographic(e0 + 10.0 * (t - t[0]) * np.sin(grid), n0 + 10.0 * (t - t[0]) * np.cos(grid))
    n = len(t)
    trajectory = Trajectory(t, lat, lon, np.full(n, 200.0), np.ones(n), np.full(n, 0.01), np.full(n, 0.02))
    vehicle = TrajectoryInterpolator(trajectory, crs).vehicle_poses([t[0]])
    poses = camera_poses(vehicle, RigCamera("front"))
    assert abs(vehicle.heading_true_deg[0] - 20.0) < 1e-6
    assert abs(poses.omega_deg[0] - 90.0) < 1e-3
    assert abs(poses.phi_deg[0] + 21.296) < 1e-3
    assert abs(poses.kappa_deg[0]) < 1e-3
    assert np.allclose([poses.yaw_deg[0], poses.pitch_deg[0], poses.roll_deg[0]], [20.0, 90.0, 0.0], atol=1e-3)
    assert abs(poses.img_direction_true_deg[0] - 20.0) < 1e-6


def test_centred_heading_beats_the_papers_look_ahead_in_the_turn(turn):
    """The issue: look-ahead bearings lag ~4.7 deg in this turn (17 cm at 1.85 m); centred windows < 0.4 deg."""
    times = _frame_times(turn, fps=36.0)
    truth = turn.truth_at(times)
    interpolator = TrajectoryInterpolator(turn.trajectory(), turn.crs)
    vehicle = interpolator.vehicle_poses(times)
    centred = _angle_error(vehicle.heading_grid_deg, truth.heading_grid_deg)
    look_ahead = _angle_error(interpolator.lookahead_heading_grid_deg(times), truth.heading_grid_deg)
    assert centred.max() < 0.4, centred.max()
    assert 4.2 < look_ahead.max() < 5.3, look_ahead.max()  # the 4.7 deg
    # What the heading error does to a 1.85 m lever arm: the camera centre with each heading.
    lever = np.array([1.85, 0.0, 0.0])
    poses = camera_poses(vehicle, RigCamera("front", lever_arm_m=lever))
    C_true = truth.antenna + np.einsum("nij,j->ni", truth.R_world_vehicle, lever)
    horizontal = np.hypot(*(poses.C_world - C_true)[:, :2].T)
    assert horizontal.max() < 0.03, horizontal.max()  # linear interpolation: the antenna chord error dominates
    R_look_ahead = np.stack([Rz(90.0 - h) for h in interpolator.lookahead_heading_grid_deg(times)])
    C_look_ahead = vehicle.position + np.einsum("nij,j->ni", R_look_ahead, lever)
    look_ahead_error = np.hypot(*(C_look_ahead - C_true)[:, :2].T)
    assert 0.13 < look_ahead_error.max() < 0.20, look_ahead_error.max()  # the 17 cm


def test_spline_interpolation_is_tighter_in_the_turn(turn):
    times = _frame_times(turn, fps=36.0)
    truth = turn.truth_at(times)
    errors = {}
    for method in ("linear", "spline"):
        vehicle = TrajectoryInterpolator(turn.trajectory(), turn.crs, method=method).vehicle_poses(times)
        errors[method] = np.hypot(*(vehicle.position - truth.antenna)[:, :2].T).max()
    assert errors["spline"] < 0.01
    assert errors["spline"] < errors["linear"] / 2


def test_lever_arm_uses_the_grid_azimuth_not_the_true_heading():
    """CONVENTIONS.md: rotating 1.85 m by the true heading instead of the grid azimuth lands ~4 cm off."""
    drive = make_drive("straight", duration_s=6.0)
    times = _frame_times(drive)
    truth = drive.truth_at(times)
    vehicle = TrajectoryInterpolator(drive.trajectory(), drive.crs).vehicle_poses(times)
    camera = drive.rig.cameras[0]
    poses = camera_poses(vehicle, camera)
    C_true = truth.cameras["front"].C_world
    assert np.hypot(*(poses.C_world - C_true)[:, :2].T).max() < 0.001
    gamma = vehicle.meridian_convergence_deg[0]
    wrong = vehicle.position + np.einsum("ij,nj->ni", Rz(gamma), poses.C_world - vehicle.position)
    assert 0.035 < np.hypot(*(wrong - C_true)[:, :2].T).min() < 0.05


def test_grade_gives_vehicle_pitch_and_a_pitched_lever_arm():
    drive = make_drive("grade", grade_percent=6.0, duration_s=8.0)
    times = _frame_times(drive)
    truth = drive.truth_at(times)
    vehicle = TrajectoryInterpolator(drive.trajectory(), drive.crs).vehicle_poses(times)
    assert np.abs(vehicle.pitch_deg - np.degrees(np.arctan(0.06))).max() < 0.05
    poses = camera_poses(vehicle, drive.rig.cameras[0])
    error = poses.C_world - truth.cameras["front"].C_world
    assert np.abs(error[:, 2]).max() < 0.005
    assert np.hypot(error[:, 0], error[:, 1]).max() < 0.005


def test_heading_is_held_while_the_vehicle_stands():
    drive = make_drive("stop", duration_s=20.0, noise_h_m=0.004, seed=3)
    times = _frame_times(drive)
    truth = drive.truth_at(times)
    vehicle = TrajectoryInterpolator(drive.trajectory(), drive.crs).vehicle_poses(times)
    standing = truth.speed_mps < 1e-6
    assert standing.sum() > 10 and np.all(vehicle.valid)
    assert np.all(vehicle.heading_held[standing])
    assert _angle_error(vehicle.heading_true_deg, truth.heading_true_deg).max() < 0.5


def test_noisy_gnss_heading_stays_within_half_a_degree(turn):
    noisy = make_drive("turn", noise_h_m=0.005, noise_v_m=0.01, seed=7)
    times = _frame_times(noisy)
    truth = noisy.truth_at(times)
    vehicle = TrajectoryInterpolator(noisy.trajectory(), noisy.crs).vehicle_poses(times)
    assert _angle_error(vehicle.heading_true_deg, truth.heading_true_deg).max() < 0.5
    assert np.abs(vehicle.pitch_deg).max() < 1.0


def test_gaps_and_the_span_make_frames_invalid_with_a_reason(turn):
    trajectory = turn.trajectory()
    t = trajectory.t_utc
    gap = (t > turn.video_start_utc + 5.0) & (t < turn.video_start_utc + 7.0)
    interpolator = TrajectoryInterpolator(trajectory.select(~gap), turn.crs, max_gap_s=1.0)
    query = turn.video_start_utc + np.array([4.0, 6.0, 8.0, -10.0, 40.0])
    vehicle = interpolator.vehicle_poses(query)
    assert list(vehicle.valid) == [True, False, True, False, False]
    assert vehicle.reason[1] == REASON_GAP and vehicle.reason[3] == REASON_OUTSIDE
    truth = turn.truth_at(query[[0, 2]])
    assert np.hypot(*(vehicle.position[[0, 2]] - truth.antenna)[:, :2].T).max() < 0.03
    # A gap shorter than the limit is bridged.
    bridged = TrajectoryInterpolator(trajectory.select(~gap), turn.crs, max_gap_s=3.0).vehicle_poses(query)
    assert bridged.valid[1]


def test_quality_and_sigmas_follow_the_epochs():
    drive = make_drive("straight", duration_s=10.0, float_span_s=(4.0, 6.0))
    vehicle = TrajectoryInterpolator(drive.trajectory(), drive.crs).vehicle_poses(
        drive.video_start_utc + np.array([2.0, 5.0]))
    assert list(vehicle.quality) == [1, 2]
    assert vehicle.sigma_h[1] > 5 * vehicle.sigma_h[0]


def test_real_gpx_car_track_gives_headings_along_the_track(real_data):
    """A real Garmin car track (gpxpy test data, ~1 Hz with pauses): heading and speed follow the epochs."""
    from core.trajectory import read_trajectory

    trajectory = read_trajectory(real_data / "gpx" / "around-visnjan-with-car.gpx")
    interpolator = TrajectoryInterpolator(trajectory, max_gap_s=30.0)
    assert interpolator.heading_windows_s == pytest.approx((0.5, 1.0, 1.5), rel=0.01)  # stretched for 1 Hz
    e, n = interpolator.crs.to_projected(trajectory.lat, trajectory.lon)
    mid = (trajectory.t_utc[1:] + trajectory.t_utc[:-1]) / 2.0
    vehicle = interpolator.vehicle_poses(mid)
    dt = np.diff(trajectory.t_utc)
    speed = np.hypot(np.diff(e), np.diff(n)) / dt
    bearing = np.degrees(np.arctan2(np.diff(e), np.diff(n))) % 360.0
    moving = (speed > 3.0) & (dt <= 1.5) & vehicle.valid
    assert moving.sum() > 40
    # No truth here (accuracy is measured on the analytic drives): the heading must point along the track. On this
    # winding road the 1 s chord and the smoothed +/-1.5 s windows differ by a few degrees.
    error = _angle_error(vehicle.heading_grid_deg[moving], bearing[moving])
    assert np.median(error) < 6.0 and np.percentile(error, 90) < 30.0
    assert np.median(np.abs(vehicle.speed_mps[moving] / speed[moving] - 1.0)) < 0.1
    assert np.all(np.isfinite(vehicle.heading_true_deg[vehicle.valid]))


def test_a_crs_in_feet_is_refused(turn):
    from core.errors import GeorigInputError

    with pytest.raises(GeorigInputError, match="US survey foot"):
        TrajectoryInterpolator(turn.trajectory(), ProjectedCRS("EPSG:3735"))  # Ohio South, US survey feet
