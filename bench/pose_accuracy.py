"""The "done when" figures of issue 5, measured on synthetic data with known truth (UTM 17N), each against a
baseline measured in the same run.

PnP: 12 GCPs, 0.4 px noise, one 40 px blunder, over `--scenes` random scenes: worst camera-centre and attitude
error, blunders missed, good points flagged. Baseline: plain `cv2.solvePnP(SQPNP)` + `solvePnPRefineLM` on
centred coordinates (no blunder handling).

Rig solve: the 20 s drive (straight, 90-degree turn, straight; 12 m/s; 5 Hz GNSS) past 40 surveyed points, front
and back cameras misaligned by 1-3 deg, lever arms and a 0.1 s clock offset unknown, marks with 0.5 px noise.
After the solve, every frame is re-posed as an export would (same trajectory interpolator): worst centre and
attitude error against the export a perfect calibration would give, and against the analytic truth; clock
offset error. Baseline: the nominal rig (no solve).

    .venv/bin/python bench/pose_accuracy.py [--scenes 200]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.geo.rotations import angle_between_rotations_deg  # noqa: E402
from core.pose.pnp import solve_image_pose  # noqa: E402
from core.pose.rig_solve import collect_observations, solve_rig_camera, solved_rig_camera  # noqa: E402
from core.synthetic.drive import camera_truth  # noqa: E402
from core.synthetic.scenes import (exported_poses, frame_records, interpolator_for, make_rig_scene,  # noqa: E402
                                   make_scene, marks_by_image)


def plain_pnp(scene):
    ids = [m[0] for m in scene.marks]
    X = np.array([scene.gcps[i] for i in ids])
    origin = X.mean(axis=0)
    uv = np.array([m[1:] for m in scene.marks])
    _, rvec, tvec = cv2.solvePnP(X - origin, uv, scene.camera.K, scene.camera.dist, flags=cv2.SOLVEPNP_SQPNP)
    rvec, tvec = cv2.solvePnPRefineLM(X - origin, uv, scene.camera.K, scene.camera.dist, rvec, tvec)
    R, _ = cv2.Rodrigues(rvec)
    return origin - R.T @ tvec.ravel(), R.T


def bench_pnp(n_scenes: int) -> None:
    worst = {"ours": [0.0, 0.0], "plain": [0.0, 0.0]}
    missed = false_flags = 0
    for seed in range(n_scenes):
        scene = make_scene(seed, n_points=12, noise_px=0.4, blunder_px=40.0)
        pose = solve_image_pose(scene.camera, scene.gcps, scene.marks)
        flagged = {p.id for p in pose.points if p.status != "OK"}
        missed += not set(scene.blunders) <= flagged
        false_flags += len(flagged - set(scene.blunders))
        C, R = plain_pnp(scene)
        for name, (c, r) in (("ours", (pose.position, pose.R_world_camera)), ("plain", (C, R))):
            worst[name][0] = max(worst[name][0], float(np.linalg.norm(c - scene.C_world)))
            worst[name][1] = max(worst[name][1], angle_between_rotations_deg(r, scene.R_world_camera))
    print(f"PnP over {n_scenes} scenes (12 GCPs, 0.4 px, one 40 px blunder): worst centre "
          f"{worst['ours'][0] * 100:.1f} cm, attitude {worst['ours'][1]:.3f} deg (target 5 cm, 0.1 deg); "
          f"blunders missed {missed}, good points flagged {false_flags}")
    print(f"  baseline plain SQPnP + LM: worst centre {worst['plain'][0] * 100:.1f} cm, attitude "
          f"{worst['plain'][1]:.3f} deg; ratio {worst['plain'][0] / worst['ours'][0]:.1f}x (centre)")


def _errors(scene, name, frames, poses, ideal):
    centre_ideal = np.linalg.norm(poses.C_world - ideal.C_world, axis=1).max()
    attitude_ideal = max(angle_between_rotations_deg(a, b) for a, b in zip(poses.R_world_camera, ideal.R_world_camera))
    centre_truth, attitude_truth = 0.0, 0.0
    truth = scene.truth[name]
    for frame, C, R in zip(frames, poses.C_world, poses.R_world_camera):
        pose = camera_truth(scene.drive.truth_at(frame["true_t"]), truth)
        centre_truth = max(centre_truth, float(np.linalg.norm(C - pose.C_world[0])))
        attitude_truth = max(attitude_truth, angle_between_rotations_deg(R, pose.R_world_camera[0]))
    return centre_ideal, attitude_ideal, centre_truth, attitude_truth


def bench_rig() -> None:
    scene = make_rig_scene(seed=0)
    interpolator = interpolator_for(scene.drive)
    observations, _ = collect_observations(frame_records(scene), marks_by_image(scene.marks), scene.gcps)
    n_marks = sum(len(o.ids) for o in observations.values())
    print(f"Rig solve: 20 s drive, {len(scene.gcps)} points, {n_marks} marks, cameras {', '.join(observations)}")
    for name, obs in observations.items():
        solution = solve_rig_camera(scene.camera, scene.nominal[name], obs, interpolator.vehicle_poses)
        solved = solved_rig_camera(scene.nominal[name], solution)
        frames, ideal = exported_poses(scene, interpolator, scene.truth[name], scene.offset_s)
        nominal = scene.nominal[name]
        for label, rig_camera, offset in (("solved", solved, solved.time_offset_s),
                                          ("nominal (baseline)", nominal, nominal.time_offset_s)):
            _, poses = exported_poses(scene, interpolator, rig_camera, offset)
            ci, ai, ct, at = _errors(scene, name, frames, poses, ideal)
            print(f"  {name} {label}: worst centre {ci * 100:.1f} cm / attitude {ai:.3f} deg vs the ideal export; "
                  f"{ct * 100:.1f} cm / {at:.3f} deg vs the analytic truth; offset error "
                  f"{(offset - scene.offset_s) * 1000:+.1f} ms")
        print(f"  {name}: {solution.verdict}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=200)
    args = parser.parse_args()
    bench_pnp(args.scenes)
    bench_rig()
    return 0


if __name__ == "__main__":
    sys.exit(main())
