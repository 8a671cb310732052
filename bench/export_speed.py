"""Export speed against the decode-and-encode floor.

Data: a rendered synthetic drive, 30 s of 36 fps 1280x960 H.264 (GPST .pos at 5 Hz, the front camera's rig).
Floor: one process that decodes every frame (PyAV, the same decoder threads as Georig) and JPEG-encodes the
frames that a 5 fps export keeps (OpenCV, quality 95), writing them to files: the work no export can avoid.
Georig: `core.export.export_frames` with the defaults (probe, plan, interpolation, lever arm, tags, atomic
writes, sidecars). The two alternate `--repeat` times (default 5); each one's best wall and CPU time is kept.

    .venv/bin/python bench/export_speed.py [--seconds 30] [--repeat 5] [--data DIR]
"""
from __future__ import annotations

import argparse
import resource
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def floor_export(video: Path, outdir: Path, fps: float, quality: int = 95) -> int:
    """Decode every frame, JPEG-encode the ones nearest a `fps` grid by PTS, write them: the floor."""
    import av
    import cv2

    from core.video.reader import frame_indices_at_rate, probe

    keep = set(frame_indices_at_rate(probe(video).frame_times_s, fps).tolist())
    outdir.mkdir(parents=True, exist_ok=True)
    written = 0
    with av.open(str(video)) as container:
        stream = container.streams.video[0]
        stream.thread_type = "AUTO"
        for index, frame in enumerate(container.decode(stream)):
            if index in keep:
                ok, data = cv2.imencode(".jpg", frame.to_ndarray(format="bgr24"),
                                        [cv2.IMWRITE_JPEG_QUALITY, quality])
                (outdir / f"{index:06d}.jpg").write_bytes(data.tobytes())
                written += 1
    return written


def georig_export(video: Path, trajectory, rig, outdir: Path, fps: float) -> int:
    from core.export import export_frames

    return export_frames([video], trajectory, rig, outdir, fps=fps).frames_written


def _cpu_s() -> float:
    """CPU seconds (user + system) of this process, all threads."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def interleaved_best(repeat: int, runs: dict, tmp: Path) -> dict:
    """Run each candidate `repeat` times, alternating, and keep each one's best wall and CPU time.

    Alternating and keeping the minimum makes the ratio robust to other load on the machine.
    """
    best = {name: {"wall": float("inf"), "cpu": float("inf"), "frames": 0} for name in runs}
    for _ in range(repeat):
        for name, run in runs.items():
            outdir = tmp / name
            shutil.rmtree(outdir, ignore_errors=True)
            cpu0, wall0 = _cpu_s(), time.perf_counter()
            frames = run(outdir)
            wall, cpu = time.perf_counter() - wall0, _cpu_s() - cpu0
            entry = best[name]
            entry["wall"], entry["cpu"], entry["frames"] = min(entry["wall"], wall), min(entry["cpu"], cpu), frames
    return best


def dataset(folder: Path, seconds: float):
    """The rendered drive in `folder` (rendered once; reused when it is already there)."""
    from core.synthetic.drive import make_drive, write_drive_dataset

    video, pos, rig = folder / "front.mp4", folder / "trajectory.pos", folder / "rig.json"
    if not (video.exists() and pos.exists() and rig.exists()):
        start = time.perf_counter()
        write_drive_dataset(folder, make_drive("turn", duration_s=seconds), video_size=(1280, 960), fps=36.0)
        print(f"rendered {seconds:g} s of 36 fps 1280x960 in {time.perf_counter() - start:.1f} s")
    return video, pos, rig


def bench_arguments(description: str) -> argparse.ArgumentParser:
    """The options both export benchmarks take: clip length, repeats, export rate, where the data stays."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--fps", type=float, default=5.0)
    parser.add_argument("--data", metavar="DIR", help="keep the rendered drive here and reuse it on the next run")
    return parser


def main() -> int:
    parser = bench_arguments(__doc__.splitlines()[0])
    args = parser.parse_args()

    from core.rig import Rig
    from core.trajectory import read_trajectory

    with tempfile.TemporaryDirectory(prefix="georig-bench-") as tmp:
        tmp = Path(tmp)
        video, pos, rig_path = dataset(Path(args.data) if args.data else tmp / "data", args.seconds)
        trajectory = read_trajectory(pos)
        rig = Rig.load(rig_path)
        best = interleaved_best(args.repeat, {
            "floor": lambda out: floor_export(video, out, args.fps),
            "georig": lambda out: georig_export(video, trajectory, rig, out, args.fps)}, tmp)
    floor, georig = best["floor"], best["georig"]
    print(f"floor (decode all + JPEG-encode kept): wall {floor['wall']:.2f} s, CPU {floor['cpu']:.2f} s, "
          f"{floor['frames']} frames")
    print(f"georig export_frames:                  wall {georig['wall']:.2f} s, CPU {georig['cpu']:.2f} s, "
          f"{georig['frames']} frames")
    print(f"ratio georig / floor: wall {georig['wall'] / floor['wall']:.2f}, CPU {georig['cpu'] / floor['cpu']:.2f} "
          f"(target <= 1.3; best of {args.repeat}, alternated)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
