"""Heading accuracy in a turn: Georig's smoothing-spline velocity against the issue's centred chords and the
paper's look-ahead bearings (the baselines), on the same trajectory in the same run.

Drive: 20 s at 11.2 m/s through a smooth 90-degree turn, GNSS at 5 Hz (core.synthetic.drive), exact epochs and
epochs with 5 mm horizontal noise (3 seeds). Errors are against the analytic heading every 50 ms.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.georef.interpolate import TrajectoryInterpolator  # noqa: E402
from core.synthetic.drive import make_drive  # noqa: E402


def _wrapped(a: np.ndarray) -> np.ndarray:
    return np.abs((a + 180.0) % 360.0 - 180.0)


def main() -> int:
    print("max |heading error| (deg) in the turn drive     spline   centred  look-ahead")
    for noise_m in (0.0, 0.005):
        worst = np.zeros(3)
        for seed in (3, 4, 5):
            truth = make_drive("turn", duration_s=20, speed_mps=11.2, seed=seed,
                               noise_h_m=noise_m, noise_v_m=2 * noise_m)
            t = truth.video_start_utc + np.arange(0.0, 20.0, 0.05)
            true_heading = truth.truth_at(t).heading_grid_deg
            spline = TrajectoryInterpolator(truth.trajectory(), truth.crs, heading_model="spline")
            centred = TrajectoryInterpolator(truth.trajectory(), truth.crs, heading_model="centred")
            errors = [_wrapped(spline.vehicle_poses(t).heading_grid_deg - true_heading).max(),
                      _wrapped(centred.vehicle_poses(t).heading_grid_deg - true_heading).max(),
                      _wrapped(spline.lookahead_heading_grid_deg(t) - true_heading).max()]
            worst = np.maximum(worst, errors)
        label = "exact epochs" if noise_m == 0 else f"{noise_m * 1000:.0f} mm noise, 3 seeds"
        print(f"  {label:45s} {worst[0]:7.3f}  {worst[1]:7.3f}  {worst[2]:9.3f}   "
              f"(ratio centred/spline {worst[1] / max(worst[0], 1e-6):.0f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
