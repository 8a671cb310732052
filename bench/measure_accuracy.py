"""Benchmark: point measurement accuracy, Georig's weighted robust intersection against the naive midpoint.

Data: synthetic drives past surveyed points (`core.synthetic.measure_drive`, default front camera, all error sources:
time-correlated GNSS, one clock offset per clip, lever arm, boresight, attitude, 0.7 px marks), each point marked
in 3-6 frames at 10-20 m; in every drive one mark of the first point is 30 px off (a slip of the hand).
Baseline (same run, same marks): the unweighted least-squares point closest to all rays, every mark used, the
textbook "midpoint" triangulation. Georig: `core.measure.measure_points` (correlated-error GLS, leave-one-out
rejection). Figures: 3D RMSE against the truth, worst 3D error, and Georig's mean NEES (3 = honest covariances).

Run: `.venv/bin/python bench/measure_accuracy.py [--drives 20]`
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.measure import measure_points, read_frame_table, read_marks_csv  # noqa: E402
from core.measure.intersect import closest_point_to_rays  # noqa: E402
from core.measure.measure import observations_from_marks  # noqa: E402
from core.synthetic.measure_drive import DriveSpec, simulate_drive  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--drives", type=int, default=20)
    args = parser.parse_args()
    naive_err, georig_err, nees, clean = [], [], [], []
    t_naive = t_georig = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.drives):
            drive = simulate_drive(Path(tmp) / f"d{seed}", DriveSpec(seed=500 + seed, n_points=8, bad_mark_px=30.0))
            frames, marks = read_frame_table(drive.frames_csv), read_marks_csv(drive.marks_csv)
            start = time.perf_counter()
            grouped = observations_from_marks(marks, frames, drive.camera)
            naive = {pid: closest_point_to_rays(obs) for pid, obs in grouped.items()}
            t_naive += time.perf_counter() - start
            start = time.perf_counter()
            points = measure_points(marks, frames, drive.camera, drive.model)
            t_georig += time.perf_counter() - start
            for p in points:
                truth = drive.truth[p.point_id]
                naive_err.append(np.linalg.norm(naive[p.point_id] - truth))
                georig_err.append(np.linalg.norm(p.X - truth))
                e = p.X - truth
                nees.append(float(e @ np.linalg.solve(p.cov, e)))
                clean.append(p.point_id != "P01")  # P01 carries the blunder
    naive_err, georig_err = np.array(naive_err), np.array(georig_err)
    rmse_naive = float(np.sqrt(np.mean(naive_err ** 2)))
    rmse_georig = float(np.sqrt(np.mean(georig_err ** 2)))
    print(f"points: {len(georig_err)} in {args.drives} drives (one 30 px blunder per drive)")
    print(f"baseline midpoint : 3D RMSE {100 * rmse_naive:.2f} cm, worst {100 * naive_err.max():.1f} cm, "
          f"{1000 * t_naive / len(naive_err):.2f} ms/point")
    print(f"georig measure    : 3D RMSE {100 * rmse_georig:.2f} cm, worst {100 * georig_err.max():.1f} cm, "
          f"{1000 * t_georig / len(georig_err):.2f} ms/point, mean NEES {np.mean(nees):.2f} (expect 3)")
    print(f"ratio (baseline / georig RMSE): {rmse_naive / rmse_georig:.2f}")
    clean = np.array(clean)
    rmse_naive_clean = float(np.sqrt(np.mean(naive_err[clean] ** 2)))
    rmse_georig_clean = float(np.sqrt(np.mean(georig_err[clean] ** 2)))
    print(f"without the blundered points: baseline {100 * rmse_naive_clean:.2f} cm, georig "
          f"{100 * rmse_georig_clean:.2f} cm, ratio {rmse_naive_clean / rmse_georig_clean:.2f}")


if __name__ == "__main__":
    main()
