"""PnP speed: `solve_image_pose` (undistortion, MSAC, LM, blunder test, 1-sigma) for 20 points with one
blunder, against the floor of a single plain `cv2.solvePnP(SQPNP)` + `cv2.solvePnPRefineLM` on the same points
(no robustness, no uncertainty), measured in the same run. The GUI calls `solve_image_pose` as marks change:
the target is < 50 ms."""
from __future__ import annotations

import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.pose.pnp import solve_image_pose  # noqa: E402
from core.synthetic.scenes import make_scene  # noqa: E402

REPEATS = 50


def main() -> int:
    scene = make_scene(0, n_points=20, noise_px=0.4, blunder_px=40.0)
    ids = [m[0] for m in scene.marks]
    X = np.array([scene.gcps[i] for i in ids])
    uv = np.array([m[1:] for m in scene.marks])
    X_centred = X - X.mean(axis=0)

    def baseline():
        _, rvec, tvec = cv2.solvePnP(X_centred, uv, scene.camera.K, scene.camera.dist, flags=cv2.SOLVEPNP_SQPNP)
        cv2.solvePnPRefineLM(X_centred, uv, scene.camera.K, scene.camera.dist, rvec, tvec)

    def ours():
        solve_image_pose(scene.camera, scene.gcps, scene.marks)

    timings = {}
    for name, function in (("baseline", baseline), ("solve_image_pose", ours)):
        function()  # warm up
        start = time.perf_counter()
        for _ in range(REPEATS):
            function()
        timings[name] = (time.perf_counter() - start) / REPEATS * 1000.0
    pose = solve_image_pose(scene.camera, scene.gcps, scene.marks)
    flagged = [p.id for p in pose.points if p.status != "OK"]
    print(f"PnP, 20 points, one 40 px blunder: solve_image_pose {timings['solve_image_pose']:.2f} ms "
          f"(target < 50 ms), plain SQPnP + LM {timings['baseline']:.2f} ms, ratio "
          f"{timings['solve_image_pose'] / timings['baseline']:.1f}x; flagged {flagged} (blunder {scene.blunders})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
