"""Whole-process export speed: `georig export` against a process that only decodes and JPEG-encodes.

Data: the rendered synthetic drive of `bench/export_speed.py` (30 s of 36 fps 1280x960 H.264, a GPST .pos at
5 Hz, the front camera's rig). Floor: a Python process that imports PyAV and OpenCV, decodes every frame and
JPEG-encodes (quality 95) and writes the frames a 5 fps export keeps: the work no export can avoid, start-up
included. Georig: the `georig export` command a user runs (start-up, imports, trajectory reading and smoothing,
planning, tags, atomic writes, sidecars). The two alternate `--repeat` times (default 5); each one's best wall
time is kept, and the ratio is printed.

    .venv/bin/python bench/export_process.py [--seconds 30] [--repeat 5] [--data DIR]
"""
from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.export_speed import bench_arguments, dataset  # noqa: E402  (the same rendered drive and options)


def floor_main(video: str, outdir: str, fps: float) -> int:
    """The floor process's work (`--floor`): decode all, JPEG-encode and write the kept frames."""
    from bench.export_speed import floor_export

    return floor_export(Path(video), Path(outdir), fps)


def timed(command: list[str]) -> float:
    """Wall seconds of one whole process (it must succeed)."""
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def best_of(commands: dict[str, list[str]], repeat: int, tmp: Path) -> dict[str, float]:
    """Best wall seconds of each whole process over `repeat` alternated runs (`tmp / name`, its output folder,
    removed before each run)."""
    best = {name: float("inf") for name in commands}
    for _ in range(repeat):
        for name, command in commands.items():
            shutil.rmtree(tmp / name, ignore_errors=True)
            best[name] = min(best[name], timed(command))
    return best


def main() -> int:
    parser = bench_arguments(__doc__.splitlines()[0])
    parser.add_argument("--floor", nargs=2, metavar=("VIDEO", "OUTDIR"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.floor:
        floor_main(args.floor[0], args.floor[1], args.fps)
        return 0
    georig = Path(sys.executable).with_name("georig")
    with tempfile.TemporaryDirectory(prefix="georig-bench-") as tmp:
        tmp = Path(tmp)
        video, pos, rig = dataset(Path(args.data) if args.data else tmp / "data", args.seconds)
        commands = {
            "floor": [sys.executable, __file__, "--fps", str(args.fps), "--floor", str(video), str(tmp / "floor")],
            "georig": [str(georig), "export", str(video), "--trajectory", str(pos), "--rig", str(rig), "--fps",
                       str(args.fps), "-o", str(tmp / "georig")]}
        best = best_of(commands, args.repeat, tmp)
    print(f"floor process (decode all + JPEG-encode kept): {best['floor']:.2f} s")
    print(f"georig export process:                         {best['georig']:.2f} s")
    print(f"ratio georig / floor (whole processes): {best['georig'] / best['floor']:.2f} "
          f"(target <= 1.3; best of {args.repeat}, alternated)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
