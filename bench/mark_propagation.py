"""Mark propagation against marking every frame from the truth, and its speed against the export of the clip.

Data: a rendered drive (core.synthetic.targets, seed 11: not the tests' scene), 20 s of 36 fps 1280x960 H.264
past 25 checker targets on the ground and on posts (one twin, parked vans hiding some), exported at 6 fps with
`georig export`. One seed mark per target (in the middle of the exported frames where it is visible, clicked with
0.7 px noise). Three ways to mark the points:
- clicked: every visible (frame, target) pair marked from the truth with 0.7 px click noise (the baseline: a
  person marking every frame);
- propagated with coordinates: `georig marks propagate --gcps` (prediction, template, X-corner fit);
- propagated by tracking: `georig marks propagate --video` (Lucas-Kanade through the 36 fps video, no
  coordinates).
For each: found fraction of the visible pairs, pixel error percentiles, false marks, and the points measured
from the marks (median 3D error, mean NEES; 3 for an honest covariance). Speed: wall and CPU time of the
propagate processes over those of the `georig export` process of the same clip (whole processes, run alternately
`--repeat` times, each one's best kept), and of two processes that only decode the clip: as the export does
(deblocked) and as tracking does (the luma of every frame, without the deblocking filter): the floor of each.

    .venv/bin/python bench/mark_propagation.py [--seconds 20] [--targets 25] [--size 1280x960] [--keep DIR]
"""
from __future__ import annotations

import argparse
import math
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

CLICK_SIGMA_PX = 0.7


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _georig(*args) -> tuple[float, float]:
    """(wall, CPU) seconds of one `georig` process."""
    return _process([sys.executable, "-m", "cli", *map(str, args)])


def _process(command: list) -> tuple[float, float]:
    """(wall, CPU) seconds of one whole process."""
    start, cpu = time.perf_counter(), _children_cpu_s()
    subprocess.run(command, check=True, cwd=REPO, stdout=subprocess.PIPE)
    return time.perf_counter() - start, _children_cpu_s() - cpu


def _decode_only(video: str, deblock: bool) -> int:
    """The `--decode-only` process: decode every frame, as the export does (`deblock`: the frames it keeps
    converted to BGR, here none) or as tracking does (the luma of every frame, no deblocking filter)."""
    from core.video.reader import iter_frames

    if deblock:
        return sum(1 for _ in iter_frames(video, keep=[]))
    return sum(1 for _ in iter_frames(video, gray=True, luma=True, deblock=False))


def _measured(marks, table, camera, truth):
    from core.measure import ErrorModel, measure_points

    points = measure_points(marks, table, camera, ErrorModel(sigma_mark_px=CLICK_SIGMA_PX))
    errors, nees = [], []
    for point in points:
        if not point.has_position:
            continue
        e = point.X - truth[point.point_id]
        errors.append(np.linalg.norm(e))
        nees.append(float(e @ np.linalg.solve(point.cov, e)))
    return np.array(errors), np.array(nees), len(points)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--targets", type=int, default=25)
    parser.add_argument("--size", default="1280x960")
    parser.add_argument("--keep", type=Path, help="render into this folder (and reuse it if it holds a render)")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each process, alternating (best kept)")
    parser.add_argument("--decode-only", metavar="VIDEO", help=argparse.SUPPRESS)
    parser.add_argument("--deblock", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.decode_only:
        _decode_only(args.decode_only, args.deblock)
        return 0
    width, height = (int(v) for v in args.size.lower().split("x"))

    from core.camera import CameraModel
    from core.measure import read_frame_table
    from core.records.marks import Mark, read_marks
    from core.synthetic.targets import score_marks, write_target_drive

    folder = args.keep or Path(tempfile.mkdtemp(prefix="georig-marks-bench-"))
    t0 = time.perf_counter()
    drive = write_target_drive(folder / "drive", duration_s=args.seconds, fps=36.0, video_size=(width, height),
                               n_targets=args.targets, seed=11, reuse_video=args.keep is not None)
    print(f"rendered {args.seconds:g} s at 36 fps, {width}x{height}, {len(drive.scene.targets)} targets in "
          f"{time.perf_counter() - t0:.0f} s")
    export_dir = folder / "export"
    if export_dir.exists():
        import shutil
        shutil.rmtree(export_dir)
    export_args = ("export", drive.video, "--trajectory", drive.trajectory_pos, "--rig", drive.rig_json, "--fps", 6,
                   "--overwrite", "-o", export_dir)
    export_s = _georig(*export_args)
    table = read_frame_table(export_dir / "frames.csv")
    camera = CameraModel.load(drive.calibration)
    frame_index_of = {f.image: f.frame_index for f in table.frames}
    truth = {t.id: t.position for t in drive.scene.targets}
    rng = np.random.default_rng(1)
    seeds, clicked = ["image,id,u,v"], []
    for target in drive.scene.targets:
        visible = [f for f in table.frames if drive.truth_marks(f.frame_index)[target.id][1]]
        for f in visible:
            uv = drive.truth_marks(f.frame_index)[target.id][0] + rng.normal(0.0, CLICK_SIGMA_PX, 2)
            clicked.append(Mark(f.image, target.id, float(uv[0]), float(uv[1])))
        if visible:
            f = visible[len(visible) // 2]
            uv = drive.truth_marks(f.frame_index)[target.id][0] + rng.normal(0.0, CLICK_SIGMA_PX, 2)
            seeds.append(f"{f.image},{target.id},{uv[0]:.2f},{uv[1]:.2f}")
    seeds_csv = folder / "seeds.csv"
    seeds_csv.write_text("\n".join(seeds) + "\n", encoding="utf-8")
    common = ["marks", "propagate", "--frames", export_dir / "frames.csv", "--calib", drive.calibration, "--marks",
              seeds_csv]
    runs = {"export": [sys.executable, "-m", "cli", *export_args],
            "gcps": [sys.executable, "-m", "cli", *common, "--gcps", drive.gcps_csv, "-o", folder / "marks_gcps.csv"],
            "tracked": [sys.executable, "-m", "cli", *common, "--video", drive.video, "-o",
                        folder / "marks_tracked.csv"],
            "decode": [sys.executable, __file__, "--decode-only", drive.video],
            "decode_deblocked": [sys.executable, __file__, "--decode-only", drive.video, "--deblock"]}
    best = {name: (math.inf, math.inf) for name in runs}
    best["export"] = export_s
    for _ in range(args.repeat):  # alternate the processes; keep each one's best wall and CPU time
        for name, command in runs.items():
            wall, cpu = _process([str(part) for part in command])
            best[name] = (min(best[name][0], wall), min(best[name][1], cpu))
    export_s, with_gcps_s, tracked_s = best["export"], best["gcps"], best["tracked"]
    decode_s, deblocked_s = best["decode"], best["decode_deblocked"]
    print(f"{len(seeds) - 1} seeds, {len(clicked)} visible (frame, target) pairs in {len(table.frames)} frames")
    print(f"{'marks':<28}{'found %':>8}{'<=0.6px %':>10}{'p50 px':>8}{'p90 px':>8}{'false %':>8}"
          f"{'pts':>5}{'med cm':>8}{'NEES':>7}")
    for name, marks in (("clicked every frame (truth)", clicked),
                        ("propagated with GCPs", read_marks(folder / "marks_gcps.csv")),
                        ("propagated by tracking", read_marks(folder / "marks_tracked.csv"))):
        score = score_marks(drive, frame_index_of, marks)
        errors, nees, n = _measured(marks, table, camera, truth)
        p50, p90 = np.percentile(score.errors_px, [50, 90])
        print(f"{name:<28}{100 * score.found_fraction:8.1f}{100 * score.within(0.6):10.1f}{p50:8.2f}{p90:8.2f}"
              f"{100 * score.false_fraction:8.1f}{n:5d}{100 * np.median(errors):8.2f}{nees.mean():7.2f}")
    print(f"speed (whole processes, best wall / CPU seconds): export {export_s[0]:.1f} / {export_s[1]:.1f} s")
    for name, (wall, cpu) in (("propagate with GCPs", with_gcps_s),
                              (f"propagate by tracking through all {math.ceil(args.seconds * 36)} video frames",
                               tracked_s)):
        print(f"  {name}: {wall:.1f} / {cpu:.1f} s = {wall / export_s[0]:.2f}x / {cpu / export_s[1]:.2f}x the export")
    print(f"  decoding the clip alone: as the export does {deblocked_s[0]:.1f} / {deblocked_s[1]:.1f} s, as tracking "
          f"does (luma, no deblocking) {decode_s[0]:.1f} / {decode_s[1]:.1f} s; beyond its decoding, tracking "
          f"{tracked_s[1] - decode_s[1]:.1f} s CPU, the export {export_s[1] - deblocked_s[1]:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
