"""An export on Dask: serial vs a LocalCluster of 1 and 2 worker processes, and what W workers would do.

Data: one rendered drive (default 10 s of 36 fps 1280x960 H.264, TeslaCam's size; GPST .pos at 5 Hz) copied
into N folders (default 6): N clips of one camera, exported at 5 fps.
Measured, in this run, on this machine:
- whole processes, as a user runs them: `georig export` (in process), `--scheduler local --workers 1` and
  `--workers 2` (cluster start included); the byte-identity of their JPEGs and frames.csv is checked;
- in this process: the in-process export, the LocalCluster start (workers up, Georig's modules imported), the
  export on a cluster of 1 and 2 workers (`DaskRunner`, the cluster already up), and the round trip of a no-op
  task (the scheduler's cost per task).
Reported: speed-up and scaling efficiency E(W) = T(1 worker) / (W * T(W workers)), the per-task overhead
(cluster export with 1 worker minus the in-process export, per clip; and the no-op round trip), and a
PROJECTION, from those measured costs, of a fleet's archive on W workers (each a machine like this one running
one `dask worker` process): T(W) = start + clips * (clip cost + overhead) / W, with the scheduler's serial
cost per task (no-op round trip) as the floor. The machine is shared: the load average is printed.

    .venv/bin/python bench/export_dask.py [--clips 6] [--seconds 10] [--size 1280x960] [--repeat 1]
        [--fleet-car-hours 1000] [--cameras 6] [--data DIR]
"""
from __future__ import annotations

import argparse
import filecmp
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

EXPORT_FPS = 5.0
TESLACAM_CLIP_S = 60.0


def dataset(folder: Path, seconds: float, size: tuple[int, int], clips: int):
    """`clips` copies of one rendered drive, each in its own folder (rendered once; reused when present)."""
    from core.synthetic.drive import make_drive, write_drive_dataset

    source = folder / "drive"
    video = source / "front.mp4"
    if not video.exists():
        start = time.perf_counter()
        write_drive_dataset(source, make_drive("turn", duration_s=seconds), video_size=size, fps=36.0)
        print(f"rendered {seconds:g} s of 36 fps {size[0]}x{size[1]} in {time.perf_counter() - start:.1f} s")
    videos = []
    for k in range(clips):
        target = folder / f"clip{k:02d}" / "front.mp4"
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(video, target)
        videos.append(target)
    return videos, source / "trajectory.pos", source / "rig.json"


def whole_process(videos, pos, rig, outdir: Path, *extra: str) -> float:
    """Wall seconds of one `georig export` process."""
    shutil.rmtree(outdir, ignore_errors=True)
    command = [sys.executable, "-m", "cli.main", "export", *map(str, videos), "--trajectory", str(pos), "--rig",
               str(rig), "--fps", str(EXPORT_FPS), "-o", str(outdir), *extra]
    start = time.perf_counter()
    done = subprocess.run(command, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed:\n{done.stderr}")
    return wall


def same_bytes(a: Path, b: Path) -> bool:
    names = sorted(p.name for p in a.iterdir() if p.suffix in (".jpg", ".csv"))
    if names != sorted(p.name for p in b.iterdir() if p.suffix in (".jpg", ".csv")):
        return False
    match, mismatch, errors = filecmp.cmpfiles(a, b, names, shallow=False)
    return not mismatch and not errors


def no_op() -> int:
    return 0


def import_export_modules() -> None:
    """What a worker imports for its first clip (OpenCV, PyAV, SciPy, pyproj): once per worker process."""
    import importlib

    for name in ("core.export.distributed", "core.export.planning", "core.export.worker"):
        importlib.import_module(name)


def in_process(videos, trajectory, rig, tmp: Path, workers: int) -> dict:
    """Cluster start, export on the running cluster, no-op round trip (this process is the client)."""
    from distributed import Client, LocalCluster

    from core.export import export_frames
    from core.export.distributed import DaskRunner

    start = time.perf_counter()
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                           host="127.0.0.1")
    client = Client(cluster)
    client.wait_for_workers(workers)
    client.run(import_export_modules)
    started = time.perf_counter() - start
    try:
        client.submit(no_op, pure=False).result()  # warm
        rounds = 50
        t0 = time.perf_counter()
        for _ in range(rounds):
            client.submit(no_op, pure=False).result()
        round_trip = (time.perf_counter() - t0) / rounds
        outdir = tmp / f"inproc-dask{workers}"
        shutil.rmtree(outdir, ignore_errors=True)
        t0 = time.perf_counter()
        export_frames(videos, trajectory, rig, outdir, fps=EXPORT_FPS, runner=DaskRunner(client))
        export_s = time.perf_counter() - t0
    finally:
        client.close()
        cluster.close()
    return {"start": started, "export": export_s, "round_trip": round_trip}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clips", type=int, default=6)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--size", default="1280x960")
    parser.add_argument("--repeat", type=int, default=1, help="best of this many runs of each (alternated)")
    parser.add_argument("--fleet-car-hours", type=float, default=1000.0)
    parser.add_argument("--cameras", type=int, default=6)
    parser.add_argument("--data", metavar="DIR", help="keep the rendered clips here and reuse them")
    args = parser.parse_args()
    size = tuple(int(v) for v in args.size.lower().split("x"))

    from core.export import export_frames
    from core.rig import Rig
    from core.trajectory import read_trajectory

    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} (shared: figures are noisy)")
    with tempfile.TemporaryDirectory(prefix="georig-bench-dask-") as tmp:
        tmp = Path(tmp)
        videos, pos, rig_path = dataset(Path(args.data) if args.data else tmp / "data", args.seconds, size,
                                        args.clips)
        trajectory, rig = read_trajectory(pos), Rig.load(rig_path)
        whole = {"serial": float("inf"), "local1": float("inf"), "local2": float("inf")}
        inproc = {"serial": float("inf"), 1: None, 2: None}
        for _ in range(args.repeat):
            whole["serial"] = min(whole["serial"], whole_process(videos, pos, rig_path, tmp / "serial"))
            for w in (1, 2):
                whole[f"local{w}"] = min(whole[f"local{w}"], whole_process(
                    videos, pos, rig_path, tmp / f"local{w}", "--scheduler", "local", "--workers", str(w)))
            t0 = time.perf_counter()
            shutil.rmtree(tmp / "inproc-serial", ignore_errors=True)
            export_frames(videos, trajectory, rig, tmp / "inproc-serial", fps=EXPORT_FPS)
            inproc["serial"] = min(inproc["serial"], time.perf_counter() - t0)
            for w in (1, 2):
                run = in_process(videos, trajectory, rig, tmp, w)
                if inproc[w] is None or run["export"] < inproc[w]["export"]:
                    inproc[w] = run
        identical = all(same_bytes(tmp / name, tmp / "serial") for name in ("local1", "local2", "inproc-dask2"))
        jpeg_bytes = sum(p.stat().st_size for p in (tmp / "serial").glob("*.jpg"))
    n, video_s = args.clips, args.clips * args.seconds
    print(f"data: {n} clips x {args.seconds:g} s of 36 fps {size[0]}x{size[1]}, exported at {EXPORT_FPS:g} fps; "
          f"best of {args.repeat}; JPEGs and frames.csv byte-identical to the serial export: {identical}")
    print("whole processes (what a user waits for):")
    print(f"  georig export (in process)       {whole['serial']:6.2f} s  ({video_s / whole['serial']:.1f}x real time)")
    for w in (1, 2):
        t = whole[f"local{w}"]
        print(f"  --scheduler local --workers {w}    {t:6.2f} s  ({video_s / t:.1f}x real time; "
              f"{whole['serial'] / t:.2f}x the in-process speed)")
    serial, one, two = inproc["serial"], inproc[1]["export"], inproc[2]["export"]
    print("in this process (cluster already running):")
    print(f"  in-process export                {serial:6.2f} s  ({serial / n:.2f} s a clip)")
    print(f"  cluster of 1 worker              {one:6.2f} s  (started in {inproc[1]['start']:.1f} s)")
    print(f"  cluster of 2 workers             {two:6.2f} s  (started in {inproc[2]['start']:.1f} s)")
    efficiency = one / (2 * two)
    overhead = (one - serial) / n
    round_trip = min(inproc[1]["round_trip"], inproc[2]["round_trip"])
    print(f"scaling efficiency E(2) = T(1) / (2 T(2)) = {efficiency:.2f} (speed-up {one / two:.2f}x on "
          f"{os.cpu_count()} cores; the in-process export already runs decode and 2 encode threads)")
    print(f"per-task overhead: {overhead * 1000:+.0f} ms a clip (1-worker cluster minus in process, "
          f"{100 * overhead / (serial / n):+.1f} % of a clip's cost); no-op task round trip "
          f"{round_trip * 1000:.1f} ms")
    # The projection: each worker a machine like this one running one worker process, one clip at a time.
    clip_cost = one / n * (TESLACAM_CLIP_S / args.seconds)  # seconds of one worker per one-minute clip
    fleet_clips = args.fleet_car_hours * 3600 / TESLACAM_CLIP_S * args.cameras
    start = inproc[2]["start"]
    print(f"PROJECTION (from the costs above, not measured at scale): {args.fleet_car_hours:g} car-hours x "
          f"{args.cameras} cameras = {fleet_clips:,.0f} one-minute clips at {size[0]}x{size[1]}, "
          f"{clip_cost:.1f} worker-seconds a clip, JPEGs {jpeg_bytes / video_s * 3600 / 1e9:.2f} GB per "
          "camera-hour written to the shared filesystem:")
    for workers in (1, 10, 100, 1000):
        wall = start + max(fleet_clips * clip_cost / workers, fleet_clips * round_trip)
        bound = "scheduler-bound" if fleet_clips * round_trip > fleet_clips * clip_cost / workers else ""
        print(f"  W = {workers:5d} workers: {wall / 3600:8.1f} h  {bound}")
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
