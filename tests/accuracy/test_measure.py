"""Measuring points: accuracy against known truth, honest covariances (NEES), robustness, single rays, files."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2, kstest

from core.camera import CameraModel
from core.errors import GeorigInputError
from core.geo.rotations import R_vehicle_camera_from_boresight, R_world_vehicle_from_attitude
from core.measure import ErrorModel, read_frame_table, read_marks_csv, read_points_csv, write_points_csv
from core.measure.ellipse import horizontal_ellipse
from core.measure.frames import FramePose
from core.measure.intersect import intersect_rays
from core.measure.plane import GroundPlane, fit_local_plane, horizontal_plane, intersect_ground, intersect_plane
from core.measure.rays import RayObservation


def test_points_from_three_or_more_frames_land_within_5_cm(close_range):
    drive, points = close_range
    assert len(points) == 12
    for p in points:
        assert p.n_rays >= 3 and p.status == "OK", (p.point_id, p.status, p.notes)
        err = np.linalg.norm(p.X - drive.truth[p.point_id])
        assert err < 0.05, (p.point_id, err)
        # marked at 10-20 m from every camera that saw it
        assert p.angle_spread_deg > 5.0


@pytest.mark.slow
def test_nees_follows_chi_square_3(many_drives):
    nees = []
    for drive, points in many_drives:
        for p in points:
            e = p.X - drive.truth[p.point_id]
            nees.append(float(e @ np.linalg.solve(p.cov, e)))
    nees = np.array(nees)
    n = len(nees)
    assert n >= 100
    # mean of n chi2(3) values: two-sided 99 % interval
    lo, hi = chi2.ppf(0.005, 3 * n) / n, chi2.ppf(0.995, 3 * n) / n
    assert lo <= nees.mean() <= hi, nees.mean()
    assert kstest(nees, chi2(3).cdf).pvalue > 0.01
    assert 0.90 <= np.mean(nees <= chi2.ppf(0.95, 3)) <= 0.99


@pytest.mark.slow
def test_covariance_is_not_inflated(many_drives):
    """The same drives with every sigma doubled in the model: NEES must fall to about 3/4 (so the test above
    would catch a covariance four times too large)."""
    nees = []
    from core.measure import measure_points
    for drive, _ in many_drives[:20]:
        m = drive.model
        doubled = ErrorModel(sigma_mark_px=2 * m.sigma_mark_px, sigma_attitude_deg=2 * m.sigma_attitude_deg,
                             sigma_time_s=2 * m.sigma_time_s, gnss_correlation_s=m.gnss_correlation_s,
                             common_clock=m.common_clock, cameras=m.cameras)
        frames = read_frame_table(drive.frames_csv)
        # frames.csv carries its own attitude/time sigmas: double them too
        for f in frames.frames:
            f.sigma_h_m, f.sigma_v_m = 2 * f.sigma_h_m, 2 * f.sigma_v_m
            f.sigma_attitude_deg, f.sigma_time_s = 2 * f.sigma_attitude_deg, 2 * f.sigma_time_s
        points = measure_points(read_marks_csv(drive.marks_csv), frames, drive.camera, doubled)
        for p in points:
            e = p.X - drive.truth[p.point_id]
            nees.append(float(e @ np.linalg.solve(p.cov, e)))
    assert np.mean(nees) < 1.6  # chi2(3)/4 has mean 0.75; honest covariances give 3


def test_one_bad_mark_is_rejected(bad_mark_drive):
    drive, points = bad_mark_drive
    first = points[0]
    assert first.rejected_images == [drive.bad_mark_image]
    assert first.n_rays == drive.mark_count[first.point_id] - 1
    e = first.X - drive.truth[first.point_id]
    assert float(e @ np.linalg.solve(first.cov, e)) < chi2.ppf(0.999, 3)
    assert all(not p.rejected_images for p in points[1:])


def _frame(C, R_world_camera, name="f.jpg", sigma_h=0.01, sigma_v=0.02, t=0.0) -> FramePose:
    return FramePose(name, "front", "v.mp4", t, np.asarray(C, float), R_world_camera, sigma_h, sigma_v, 0.05, 0.0)


@pytest.fixture(scope="module")
def wide_camera():
    return CameraModel("pinhole", (1280, 960), np.array([[700.0, 0, 641.0], [0, 700.0, 478.0], [0, 0, 1]]),
                       np.array([-0.32, 0.12, 0.001, -0.0005, -0.02]))


def test_single_ray_meets_horizontal_plane_through_strong_distortion(wide_camera):
    R_world_camera = R_world_vehicle_from_attitude(20.0) @ R_vehicle_camera_from_boresight(0.0, -8.0, 0.0)
    C = np.array([1000.0, 2000.0, 101.6])
    truth = np.array([1000.0 + 14.0, 2000.0 + 8.0, 100.0])  # far off the axis: near the image edge
    uv = wide_camera.project_world(truth, R_world_camera.T, C)[0]
    pinhole = CameraModel("pinhole", wide_camera.image_size, wide_camera.K, np.zeros(5))
    assert np.linalg.norm(uv - pinhole.project_world(truth, R_world_camera.T, C)[0]) > 30.0  # px of distortion
    obs = RayObservation.from_mark("P", _frame(C, R_world_camera), wide_camera, uv)
    X, cov = intersect_plane(obs, horizontal_plane(100.0, 0.01), ErrorModel(sigma_mark_px=0.5))
    assert np.linalg.norm(X - truth) < 1e-4
    assert np.all(np.linalg.eigvalsh(cov) > 0)


def test_single_ray_covariance_matches_monte_carlo(wide_camera):
    """Draw the frame's pose and the mark from the model, intersect, compare the scatter with the propagation."""
    rng = np.random.default_rng(5)
    R_world_camera = R_world_vehicle_from_attitude(20.0) @ R_vehicle_camera_from_boresight(0.0, -8.0, 0.0)
    C = np.array([1000.0, 2000.0, 101.6])
    truth = np.array([1004.0, 2012.0, 100.0])
    uv = wide_camera.project_world(truth, R_world_camera.T, C)[0]
    model = ErrorModel(sigma_mark_px=0.8)
    frame = _frame(C, R_world_camera)
    plane = horizontal_plane(100.0, 0.02)
    _, cov = intersect_plane(RayObservation.from_mark("P", frame, wide_camera, uv), plane, model)
    samples = []
    att = math.radians(frame.sigma_attitude_deg)
    for _ in range(600):
        theta = att * rng.standard_normal(3)
        K = np.array([[0, -theta[2], theta[1]], [theta[2], 0, -theta[0]], [-theta[1], theta[0], 0]])
        noisy = _frame(C + rng.standard_normal(3) * [0.01, 0.01, 0.02], R_world_camera @ (np.eye(3) + K))
        obs = RayObservation.from_mark("P", noisy, wide_camera, uv + 0.8 * rng.standard_normal(2))
        X, _ = intersect_plane(obs, horizontal_plane(100.0 + 0.02 * rng.standard_normal()), model)
        samples.append(X)
    sample_cov = np.cov(np.array(samples).T)
    for i in range(3):
        assert sample_cov[i, i] == pytest.approx(cov[i, i], rel=0.15)


def test_single_ray_on_plane_fitted_to_nearby_points(wide_camera):
    # ground sloping 4 % up to the north-east, known points around
    def ground(E, N):
        return 100.0 + 0.03 * (E - 1000.0) + 0.025 * (N - 2000.0)

    rng = np.random.default_rng(2)
    EN = np.array([1000.0, 2000.0]) + rng.uniform(-25, 25, (30, 2))
    pts = np.column_stack([EN, ground(EN[:, 0], EN[:, 1])])
    R_world_camera = R_world_vehicle_from_attitude(0.0) @ R_vehicle_camera_from_boresight(0.0, -10.0, 0.0)
    C = np.array([1000.0, 2000.0, ground(1000.0, 2000.0) + 1.6])
    truth = np.array([1002.0, 2011.0, ground(1002.0, 2011.0)])
    uv = wide_camera.project_world(truth, R_world_camera.T, C)[0]
    obs = RayObservation.from_mark("P", _frame(C, R_world_camera), wide_camera, uv)
    X, cov, plane = intersect_ground(obs, pts, ErrorModel(), point_sigma_m=0.005)
    assert plane.source.startswith("fitted to")
    assert np.linalg.norm(X - truth) < 1e-3
    # a horizontal plane at the camera's ground height would be ~0.3 m off in height
    X_flat, _ = intersect_plane(obs, horizontal_plane(ground(1000.0, 2000.0)), ErrorModel())
    assert abs(X_flat[2] - truth[2]) > 0.2


def test_plane_fit_parameters_and_degenerate_fallback():
    pts = np.array([[0, 0, 1.0], [10, 0, 2.0], [0, 10, 3.0], [10, 10, 4.0]])
    plane = fit_local_plane(pts, 5.0, 5.0)
    assert (plane.a, plane.b, plane.c) == pytest.approx((2.5, 0.1, 0.2))
    line = np.array([[0, 0, 1.0], [1, 1, 1.2], [2, 2, 1.4]])
    flat = fit_local_plane(line, 0.0, 0.0)
    assert flat.b == 0 and flat.c == 0 and flat.a == pytest.approx(1.2)
    assert isinstance(flat, GroundPlane)


def test_two_close_frames_are_flagged_narrow(close_range, tmp_path):
    drive, _ = close_range
    frames = read_frame_table(drive.frames_csv)
    marks = [m for m in read_marks_csv(drive.marks_csv) if m.point_id == "P03"]
    # the two consecutive frames: a baseline of 1.6 m at 10-20 m
    chosen = marks[:2]
    assert int(chosen[1].image[-9:-4]) - int(chosen[0].image[-9:-4]) <= 2
    from core.measure import measure_points
    (point,) = measure_points(chosen, frames, drive.camera, drive.model, min_angle_deg=8.0)
    assert point.status == "NARROW_ANGLE" and point.n_rays == 2
    assert point.angle_spread_deg < 8.0


def test_intersection_needs_two_rays_and_rejects_points_behind(wide_camera):
    R = R_world_vehicle_from_attitude(0.0) @ R_vehicle_camera_from_boresight(0.0, 0.0, 0.0)
    a = RayObservation.from_mark("P", _frame([0, 0, 0], R, "a"), wide_camera, [640.0, 480.0])
    assert intersect_rays([a], ErrorModel()).failure
    # two cameras looking north, side by side, rays diverging: they meet behind both
    b = RayObservation.from_mark("P", _frame([1, 0, 0], R, "b"), wide_camera, [900.0, 480.0])
    c = RayObservation.from_mark("P", _frame([0, 0, 0], R, "c"), wide_camera, [400.0, 480.0])
    result = intersect_rays([b, c], ErrorModel())
    assert not result.ok


def test_ellipse_axes_and_azimuth():
    # major axis along azimuth 30 deg (from north), sigmas 0.05 and 0.02
    az = math.radians(30.0)
    v = np.array([math.sin(az), math.cos(az)])
    w = np.array([math.cos(az), -math.sin(az)])
    cov = np.zeros((3, 3))
    cov[:2, :2] = 0.05 ** 2 * np.outer(v, v) + 0.02 ** 2 * np.outer(w, w)
    major, minor, azimuth = horizontal_ellipse(cov)
    assert (major, minor, azimuth) == pytest.approx((0.05, 0.02, 30.0))


def test_points_csv_round_trip(close_range, tmp_path):
    _, points = close_range
    path = write_points_csv(tmp_path / "points.csv", points)
    header = path.read_text().splitlines()[0].split(",")
    assert header[:16] == ["id", "easting", "northing", "height_m", "crs", "lat", "lon", "cov_ee", "cov_en",
                           "cov_eu", "cov_nn", "cov_nu", "cov_uu", "n_rays", "angle_spread_deg", "status"]
    back = read_points_csv(path)
    for a, b in zip(points, back):
        assert b.point_id == a.point_id and b.status == a.status and b.n_rays == a.n_rays
        assert np.allclose(a.X, b.X, atol=1e-4)
        assert np.allclose(a.cov, b.cov, rtol=1e-5, atol=1e-12)
        assert b.lat == pytest.approx(a.lat, abs=1e-8)
    assert 39.9 < back[0].lat < 40.1 and -83.1 < back[0].lon < -82.9


def test_bad_inputs_name_file_and_line(close_range, tmp_path):
    drive, _ = close_range
    text = drive.frames_csv.read_text().splitlines()
    header = text[0].split(",")
    broken = tmp_path / "frames.csv"
    broken.write_text("\n".join([",".join(h for h in header if h != "kappa_deg")] + text[1:3]) + "\n")
    with pytest.raises(GeorigInputError, match="kappa_deg") as info:
        read_frame_table(broken)
    assert info.value.line == 1
    bad_row = text[2].split(",")
    bad_row[header.index("easting")] = "east"
    broken.write_text("\n".join([text[0], text[1], ",".join(bad_row)]) + "\n")
    with pytest.raises(GeorigInputError, match="easting") as info:
        read_frame_table(broken)
    assert info.value.line == 3
    marks = tmp_path / "marks.csv"
    marks.write_text("image,id,u,v\nnot_a_frame.jpg,P1,10,10\n")
    from core.measure import measure_points
    with pytest.raises(GeorigInputError, match="not_a_frame.jpg") as info:
        measure_points(read_marks_csv(marks), read_frame_table(drive.frames_csv), drive.camera, marks_path=marks)
    assert info.value.line == 2
    marks.write_text("image,id,u,v\nfront_00001.jpg,P1,10,10\nfront_00001.jpg,P1,11,10\n")
    with pytest.raises(GeorigInputError, match="twice") as info:
        read_marks_csv(marks)
    assert info.value.line == 3


@pytest.mark.parametrize("layout", ["bad_between", "bad_after_two_adjacent"])
def test_one_bad_mark_among_three_rays(bad_mark_drive, layout):
    """Three rays, one 30 px off: the blunder is found even when the two good frames are adjacent (the blunder
    then lies partly along their epipolar line, and the largest leave-one-out statistic would blame a good ray)."""
    from core.measure import measure_points

    drive, _ = bad_mark_drive
    marks = [m for m in read_marks_csv(drive.marks_csv) if m.point_id == "P01"]
    bad = next(m for m in marks if m.image == drive.bad_mark_image)
    good = [m for m in marks if m is not bad]
    pick = [good[0], bad, good[-1]] if layout == "bad_between" else [good[0], good[1], bad]
    (point,) = measure_points(pick, read_frame_table(drive.frames_csv), drive.camera, drive.model)
    assert point.rejected_images == [drive.bad_mark_image]
    assert point.status in ("OK", "NARROW_ANGLE") and point.n_rays == 2


@pytest.mark.slow
def test_nees_with_the_command_line_defaults(tmp_path):
    """Frames with independent per-frame errors as frames.csv states them (GNSS, attitude, time columns), marks
    with 0.6 px noise that nobody states: the default model (independent frames) with the mark noise estimated
    from the rays gives honest covariances over 120 independent points."""
    from core.measure import measure_points
    from core.synthetic.measure_drive import DriveSpec, simulate_drive

    nees, estimates = [], []
    for seed in range(10):
        drive = simulate_drive(tmp_path / f"d{seed}", DriveSpec(
            seed=700 + seed, sigma_mark_px=0.6, gnss_correlation_s=0.0, common_clock=False,
            sigma_lever_m=(0.0, 0.0, 0.0), sigma_boresight_deg=(0.0, 0.0, 0.0)))
        points = measure_points(read_marks_csv(drive.marks_csv), read_frame_table(drive.frames_csv), drive.camera,
                                ErrorModel(), estimate_mark_noise=True)
        estimates.append(float(points[0].assumptions.split("sigma_mark_px=")[1].split(";")[0]))
        for p in points:
            e = p.X - drive.truth[p.point_id]
            nees.append(float(e @ np.linalg.solve(p.cov, e)))
    n = len(nees)
    assert chi2.ppf(0.005, 3 * n) / n <= np.mean(nees) <= chi2.ppf(0.995, 3 * n) / n, np.mean(nees)
    assert kstest(nees, chi2(3).cdf).pvalue > 0.01
    assert 0.5 < np.mean(estimates) < 0.8  # 0.6 px, plus what the stated per-frame errors do not quite cover


def test_degenerate_ray_sets_fail_with_a_reason(wide_camera):
    R = R_world_vehicle_from_attitude(0.0) @ R_vehicle_camera_from_boresight(0.0, -5.0, 0.0)
    same = [RayObservation.from_mark("P", _frame([0, 0, 0], R, f"f{i}"), wide_camera, [700.0, 600.0])
            for i in range(3)]
    assert "parallel" in intersect_rays(same, ErrorModel()).failure
    fan = [RayObservation.from_mark("P", _frame([0, 0, 0], R, f"f{i}"), wide_camera, [700.0, 600.0 + 5 * i])
           for i in range(3)]
    assert "behind the camera" in intersect_rays(fan, ErrorModel()).failure
