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
(cluster export with 1 worker, less what the idle cluster costs over the same time, minus the in-process
export, per clip; and no-op tasks), and a
PROJECTION, from those measured costs, of a fleet's archive on W workers of `--cores-per-worker` cores kept
busy: T(W) = start + clips * (CPU-seconds a clip on the cluster) / (W * cores), with the scheduler's serial
cost per task (no-op tasks submitted at once) as the floor. The machine is shared: the load average is
printed, and CPU seconds (the process and its workers) are given next to wall seconds: they depend far less
on the load.

    .venv/bin/python bench/export_dask.py [--clips 6] [--seconds 10] [--size 1280x960] [--repeat 1]
        [--fleet-car-hours 1000] [--cameras 6] [--cores-per-worker 2] [--data DIR]
"""
from __future__ import annotations

import argparse
import filecmp
import os
import resource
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


def _cpu(who=resource.RUSAGE_SELF) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


def whole_process(videos, pos, rig, outdir: Path, *extra: str) -> dict:
    """Wall seconds and CPU seconds (the process and every process it started: the workers) of one
    `georig export`."""
    shutil.rmtree(outdir, ignore_errors=True)
    command = [sys.executable, "-m", "cli.main", "export", *map(str, videos), "--trajectory", str(pos), "--rig",
               str(rig), "--fps", str(EXPORT_FPS), "-o", str(outdir), *extra]
    cpu0, start = _cpu(resource.RUSAGE_CHILDREN), time.perf_counter()
    done = subprocess.run(command, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall, cpu = time.perf_counter() - start, _cpu(resource.RUSAGE_CHILDREN) - cpu0
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed:\n{done.stderr}")
    return {"wall": wall, "cpu": cpu}


def same_bytes(a: Path, b: Path) -> bool:
    names = sorted(p.name for p in a.iterdir() if p.suffix in (".jpg", ".csv"))
    if names != sorted(p.name for p in b.iterdir() if p.suffix in (".jpg", ".csv")):
        return False
    match, mismatch, errors = filecmp.cmpfiles(a, b, names, shallow=False)
    return not mismatch and not errors


def no_op() -> int:
    return 0


def no_op_of(_: int) -> int:
    return 0


def worker_cpu() -> float:
    return _cpu()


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
        many = 500
        t0 = time.perf_counter()
        client.gather(client.map(no_op_of, range(many), pure=False))
        per_task = (time.perf_counter() - t0) / many  # the scheduler's throughput, tasks submitted at once
        idle_s = 5.0  # what a running cluster costs doing nothing (event loops, heartbeats, monitors)
        workers_cpu0, cpu0 = sum(client.run(worker_cpu).values()), _cpu()
        time.sleep(idle_s)
        idle_cpu_per_s = (sum(client.run(worker_cpu).values()) - workers_cpu0 + _cpu() - cpu0) / idle_s
        outdir = tmp / f"inproc-dask{workers}"
        shutil.rmtree(outdir, ignore_errors=True)
        workers_cpu0, cpu0, t0 = sum(client.run(worker_cpu).values()), _cpu(), time.perf_counter()
        export_frames(videos, trajectory, rig, outdir, fps=EXPORT_FPS, runner=DaskRunner(client))
        export_s = time.perf_counter() - t0
        # CPU of the workers, and of this process (the client, and the LocalCluster's scheduler thread)
        cpu_s = sum(client.run(worker_cpu).values()) - workers_cpu0 + _cpu() - cpu0
    finally:
        client.close()
        cluster.close()
    return {"start": started, "wall": export_s, "cpu": cpu_s, "round_trip": round_trip,
            "per_task": per_task, "idle_cpu_per_s": idle_cpu_per_s}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clips", type=int, default=6)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--size", default="1280x960")
    parser.add_argument("--repeat", type=int, default=1, help="best of this many runs of each (alternated)")
    parser.add_argument("--fleet-car-hours", type=float, default=1000.0)
    parser.add_argument("--cameras", type=int, default=6)
    parser.add_argument("--cores-per-worker", type=int, default=2, help="for the projection")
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
        whole, inproc = {}, {}

        def keep_best(table, name, run):
            if name not in table or run["wall"] < table[name]["wall"]:
                table[name] = run

        for _ in range(args.repeat):
            keep_best(whole, "serial", whole_process(videos, pos, rig_path, tmp / "serial"))
            for w in (1, 2):
                keep_best(whole, w, whole_process(videos, pos, rig_path, tmp / f"local{w}", "--scheduler",
                                                  "local", "--workers", str(w)))
            shutil.rmtree(tmp / "inproc-serial", ignore_errors=True)
            cpu0, t0 = _cpu(), time.perf_counter()
            export_frames(videos, trajectory, rig, tmp / "inproc-serial", fps=EXPORT_FPS)
            keep_best(inproc, "serial", {"wall": time.perf_counter() - t0, "cpu": _cpu() - cpu0})
            for w in (1, 2):
                keep_best(inproc, w, in_process(videos, trajectory, rig, tmp, w))
        identical = all(same_bytes(tmp / name, tmp / "serial") for name in ("local1", "local2", "inproc-dask2"))
        jpeg_bytes = sum(p.stat().st_size for p in (tmp / "serial").glob("*.jpg"))
    n, video_s = args.clips, args.clips * args.seconds
    print(f"data: {n} clips x {args.seconds:g} s of 36 fps {size[0]}x{size[1]}, exported at {EXPORT_FPS:g} fps; "
          f"best of {args.repeat}; JPEGs and frames.csv byte-identical to the serial export: {identical}; "
          f"load average now {os.getloadavg()[0]:.1f}")
    print("whole processes (what a user waits for; CPU includes the worker processes):")
    names = {"serial": "georig export (in process)     ", 1: "--scheduler local --workers 1  ",
             2: "--scheduler local --workers 2  "}
    for name in ("serial", 1, 2):
        run = whole[name]
        print(f"  {names[name]} wall {run['wall']:6.2f} s ({video_s / run['wall']:.1f}x real time), "
              f"CPU {run['cpu']:6.2f} s ({run['cpu'] / whole['serial']['cpu']:.2f}x the in-process CPU)")
    print("in this process (cluster already running, its workers' imports done):")
    names = {"serial": "in-process export     ", 1: "cluster of 1 worker   ", 2: "cluster of 2 workers  "}
    for name in ("serial", 1, 2):
        run = inproc[name]
        started = f", cluster started in {run['start']:.1f} s" if name != "serial" else ""
        print(f"  {names[name]} wall {run['wall']:6.2f} s, CPU {run['cpu']:6.2f} s{started}")
    one, two = inproc[1], inproc[2]
    print(f"scaling efficiency E(2) = T(1) / (2 T(2)) = {one['wall'] / (2 * two['wall']):.2f} (wall; speed-up "
          f"{one['wall'] / two['wall']:.2f}x on {os.cpu_count()} cores shared with the load above); CPU of 2 "
          f"workers / 1 worker = {two['cpu'] / one['cpu']:.2f} (1.00 = no work added by splitting)")
    background = one["idle_cpu_per_s"] * one["wall"]  # the idle cluster's CPU over the export's wall time
    overhead_cpu = (one["cpu"] - background - inproc["serial"]["cpu"]) / n
    overhead_wall = (one["wall"] - inproc["serial"]["wall"]) / n
    round_trip = min(one["round_trip"], two["round_trip"])
    per_task = min(one["per_task"], two["per_task"])
    print(f"a running cluster of 1 worker costs {one['idle_cpu_per_s'] * 1000:.0f} ms CPU a second doing nothing "
          f"({background:.2f} CPU-s over this export's wall time, not counted per task below)")
    share = 100 * overhead_cpu / (inproc["serial"]["cpu"] / n)
    print(f"per-task overhead: CPU {overhead_cpu * 1000:+.0f} ms a clip ({share:+.1f} % of a clip's "
          f"{inproc['serial']['cpu'] / n:.2f} CPU-s; 1-worker cluster minus its idle cost minus in process), "
          f"wall {overhead_wall * 1000:+.0f} ms a clip (1-worker cluster minus in process)")
    print(f"no-op task: {round_trip * 1000:.1f} ms one at a time, {per_task * 1000:.2f} ms a task when 500 are "
          "submitted at once (the scheduler's throughput)")
    # The projection: a one-minute clip's CPU-seconds (in-process cost scaled by its length, plus the per-task
    # overhead), spread over W workers whose cores are all used; the scheduler's throughput is the floor.
    clip_cpu = inproc["serial"]["cpu"] / n * (TESLACAM_CLIP_S / args.seconds) + max(overhead_cpu, 0.0)
    fleet_clips = args.fleet_car_hours * 3600 / TESLACAM_CLIP_S * args.cameras
    start = two["start"]
    cores = args.cores_per_worker
    print(f"PROJECTION (from the costs above, not measured at scale): {args.fleet_car_hours:g} car-hours x "
          f"{args.cameras} cameras = {fleet_clips:,.0f} one-minute clips at {size[0]}x{size[1]}, "
          f"{clip_cpu:.1f} CPU-s a clip ({fleet_clips * clip_cpu / 3600:,.0f} CPU-hours), "
          f"{jpeg_bytes / video_s * 3600 / 1e9:.2f} GB of JPEGs per camera-hour onto the shared filesystem; "
          f"W workers of {cores} cores each, kept busy:")
    for workers in (1, 10, 100, 1000):
        compute = fleet_clips * clip_cpu / (workers * cores)
        scheduler = fleet_clips * 2 * per_task  # two tasks a clip (plan, export) through one scheduler
        bound = "  (scheduler-bound)" if scheduler > compute else ""
        print(f"  W = {workers:5d}: {(start + max(compute, scheduler)) / 3600:8.1f} h{bound}")
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
