"""Rig calibration on synthetic drives in UTM 17N with known misalignment, lever arm and clock offset."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from core.geo.rotations import angle_between_rotations_deg
from core.pose.rig_solve import collect_observations, solve_rig_camera, solved_rig_camera
from core.synthetic.drive import camera_truth
from core.synthetic.scenes import (RIG_DRIVE, exported_poses, frame_records, interpolator_for, make_rig_scene,
                                   marks_by_image)


def _analytic_truth(scene, name, frame):
    pose = camera_truth(scene.drive.truth_at(frame["true_t"]), scene.truth[name])
    return pose.C_world[0], pose.R_world_camera[0]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["front", "back"])
def test_drive_recovers_boresight_lever_and_offset(solved_drive, name):
    scene, interpolator, solutions = solved_drive
    solution = solutions[name]
    truth = scene.truth[name]
    assert solution.residuals["marks"] > 300
    assert angle_between_rotations_deg(solution.R_vehicle_camera, truth.R_vehicle_camera) < 0.05
    assert np.linalg.norm(solution.lever_arm_m - truth.lever_arm_m) < 0.03
    assert abs(solution.time_offset_s - scene.offset_s) < 0.010
    assert solution.separable, solution.verdict
    assert solution.residuals["outliers"] <= 0.03 * solution.residuals["marks"]
    # the 1-sigma are those of a well-fixed solution, not zeros or garbage
    assert 0 < solution.std["time_offset_s"] < 0.005 and 0 < solution.std["yaw_deg"] < 0.05


@pytest.mark.slow
@pytest.mark.parametrize("name", ["front", "back"])
def test_reexport_with_the_solved_rig_places_the_frames(solved_drive, name):
    scene, interpolator, solutions = solved_drive
    solved = solved_rig_camera(scene.nominal[name], solutions[name])
    frames, poses = exported_poses(scene, interpolator, solved, solved.time_offset_s)
    _, ideal = exported_poses(scene, interpolator, scene.truth[name], scene.offset_s)
    # Against the export a perfect calibration would give (same trajectory model): every frame.
    assert np.max(np.linalg.norm(poses.C_world - ideal.C_world, axis=1)) < 0.05
    assert max(angle_between_rotations_deg(a, b) for a, b in zip(poses.R_world_camera, ideal.R_world_camera)) < 0.15
    # Against the analytic truth: centres everywhere; attitudes where the trajectory's own heading is exact
    # (outside the turn, whose smoothed tangent heading errs by up to 0.4 deg: core/georef's budget, not ours).
    centre_errors, straight_attitude_errors = [], []
    for frame, C, R in zip(frames, poses.C_world, poses.R_world_camera):
        C_true, R_true = _analytic_truth(scene, name, frame)
        centre_errors.append(np.linalg.norm(C - C_true))
        t = frame["true_t"] - scene.drive.video_start_utc
        turn_start, turn_end = scene.drive.options.turn_span_s
        if not turn_start - 1.0 < t < turn_end + 1.0:
            straight_attitude_errors.append(angle_between_rotations_deg(R, R_true))
    assert max(centre_errors) < 0.05
    assert len(straight_attitude_errors) > 50 and max(straight_attitude_errors) < 0.15


def test_rig_json_carries_the_solution(solved_drive, tmp_path):
    from core.rig import Rig

    scene, _, solutions = solved_drive
    rig = Rig([solved_rig_camera(scene.nominal[n], s) for n, s in solutions.items()])
    back = Rig.load(rig.save(tmp_path / "rig_solved.json"))
    front = back.camera("front")
    assert front.time_offset_s == pytest.approx(solutions["front"].time_offset_s)
    assert front.boresight_deg["yaw"] == pytest.approx(scene.truth["front"].boresight_deg["yaw"], abs=0.05)
    assert set(front.extra["std"]) >= {"yaw_deg", "pitch_deg", "roll_deg", "lever_x_m", "time_offset_s"}
    report = front.extra["rig_solve"]
    matrix = np.array(report["correlation"]["matrix"])
    assert matrix.shape == (len(report["correlation"]["parameters"]),) * 2
    assert np.allclose(np.diag(matrix), 1.0) and np.allclose(matrix, matrix.T, atol=1e-3)
    assert report["residuals"]["rms_px"] < 2.0 and report["verdict"]


@pytest.mark.slow
def test_straight_drive_at_constant_speed_cannot_separate_lever_x_and_offset():
    scene = make_rig_scene(seed=3, drive=replace(RIG_DRIVE, turn_deg=0.0), camera_names=("front",), frame_step=2)
    interpolator = interpolator_for(scene.drive)
    observations, _ = collect_observations(frame_records(scene), marks_by_image(scene.marks), scene.gcps)
    solution = solve_rig_camera(scene.camera, scene.nominal["front"], observations["front"],
                                interpolator.vehicle_poses)
    assert not solution.separable
    assert "lever_x_m" in solution.verdict and "time_offset_s" in solution.verdict
    assert "--fix-lever" in solution.verdict
    k = solution.parameters.index("lever_x_m"), solution.parameters.index("time_offset_s")
    assert abs(solution.correlation[k]) > 0.99
    assert solution.std["time_offset_s"] > 0.005  # each of the pair is poorly fixed ...
    assert solution.residuals["camera_centre_sigma_m"] < 0.02  # ... but not where the camera is
    # Only the sum is fixed, but that is what places the frames: the camera centres are still right.
    solved = solved_rig_camera(scene.nominal["front"], solution)
    _, poses = exported_poses(scene, interpolator, solved, solved.time_offset_s)
    _, ideal = exported_poses(scene, interpolator, scene.truth["front"], scene.offset_s)
    assert np.max(np.linalg.norm(poses.C_world - ideal.C_world, axis=1)) < 0.05
    # With the lever arm measured (here: the true one), the offset is determined.
    measured = scene.nominal["front"]
    measured.lever_arm_m = scene.truth["front"].lever_arm_m.copy()
    fixed = solve_rig_camera(scene.camera, measured, observations["front"], interpolator.vehicle_poses,
                             fix_lever=True)
    assert fixed.separable, fixed.verdict
    assert abs(fixed.time_offset_s - scene.offset_s) < 0.010
    assert np.allclose(fixed.lever_arm_m, scene.truth["front"].lever_arm_m)


@pytest.mark.slow
def test_blundered_marks_are_left_out():
    scene = make_rig_scene(seed=5, camera_names=("back",), frame_step=2)
    rng = np.random.default_rng(9)
    images = sorted(scene.marks)
    blundered = []
    for image in rng.choice(images, 6, replace=False):
        point_id, u, v = scene.marks[image][0]
        scene.marks[image][0] = (point_id, u + 35.0, v - 20.0)
        blundered.append((image, point_id))
    interpolator = interpolator_for(scene.drive)
    observations, _ = collect_observations(frame_records(scene), marks_by_image(scene.marks), scene.gcps)
    solution = solve_rig_camera(scene.camera, scene.nominal["back"], observations["back"],
                                interpolator.vehicle_poses)
    flagged = {(o["image"], o["id"]) for o in solution.outliers}
    assert set(blundered) <= flagged
    assert len(flagged) <= len(blundered) + 3
    assert angle_between_rotations_deg(solution.R_vehicle_camera, scene.truth["back"].R_vehicle_camera) < 0.05
    assert abs(solution.time_offset_s - scene.offset_s) < 0.010


def test_frames_without_a_vehicle_pose_are_left_out_with_a_warning():
    scene = make_rig_scene(seed=8, camera_names=("front",), frame_step=3)
    records = frame_records(scene)
    late = sorted(scene.marks)[-2:]
    for image in late:  # a minute after the trajectory ends
        records[image] = records[image].__class__(**{**records[image].__dict__, "utc_s": records[image].utc_s + 60})
    interpolator = interpolator_for(scene.drive)
    observations, _ = collect_observations(records, marks_by_image(scene.marks), scene.gcps)
    solution = solve_rig_camera(scene.camera, scene.nominal["front"], observations["front"],
                                interpolator.vehicle_poses)
    assert any("2 marked frame(s) left out" in w and "outside the trajectory" in w for w in solution.warnings)
    assert not {f["image"] for f in solution.frames} & set(late)
    assert abs(solution.time_offset_s - scene.offset_s) < 0.010
