"""Peak memory of an export against the length of the video: it must stay flat (streamed decode and encode).

For each duration (default 1 min and 3 min) a 640x480 36 fps clip of a straight synthetic drive is written, then
`georig export` runs in a fresh child process at 5 fps; its peak resident memory (ru_maxrss from wait4) is
printed. The baseline is the shortest clip's figure, measured in the same run: the ratio to it should stay ~1.

    .venv/bin/python bench/export_memory.py [--minutes 1 3]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
SIZE = (640, 480)
FPS = 36.0


def write_clip_dataset(folder: Path, seconds: float) -> tuple[Path, Path, Path]:
    """A moving-texture clip, its GPST .pos (straight drive) and a one-camera rig; the clip's mtime is its end."""
    import numpy as np

    from core.fileio import atomic_write_json
    from core.rig import Rig, RigCamera
    from core.synthetic.drive import make_drive, video_frame_times
    from core.synthetic.site import default_camera_model
    from core.trajectory.writers import write_rtklib_pos
    from core.video.reader import probe
    from core.video.writer import write_video

    folder.mkdir(parents=True)
    truth = make_drive("straight", duration_s=seconds)
    pos = write_rtklib_pos(folder / "trajectory.pos", truth.trajectory())
    model = default_camera_model(SIZE)
    calib = atomic_write_json(folder / "front.calib.json", {"format": "georig-calibration", "version": 1,
                                                            **model.to_dict()})
    rig = Rig([RigCamera("front", calib, np.array([1.85, 0.0, -0.4]))]).save(folder / "rig.json")
    base = np.random.default_rng(0).integers(0, 255, (SIZE[1], SIZE[0] * 3, 3), dtype=np.uint8)
    times = video_frame_times(seconds, FPS, 0.002)
    frames = (np.ascontiguousarray(np.roll(base, -3 * i, axis=1)[:, :SIZE[0]]) for i in range(len(times)))
    video = write_video(folder / "front.mp4", frames, times, fps=FPS, crf=28)
    end = truth.video_start_utc + probe(video).duration_s
    os.utime(video, (end, end))
    return video, pos, rig


def peak_rss_of_export(video: Path, pos: Path, rig: Path, outdir: Path) -> tuple[float, float, str]:
    """(peak RSS in MiB, wall seconds, summary line) of `georig export` in a child process."""
    command = [sys.executable, "-m", "cli.main", "export", str(video), "--trajectory", str(pos), "--rig", str(rig),
               "--fps", "5", "-o", str(outdir)]
    log = outdir.parent / "export.log"
    start = time.perf_counter()
    with open(log, "w") as output:
        child = subprocess.Popen(command, cwd=REPO, stdout=output, stderr=subprocess.STDOUT)
        _, status, usage = os.wait4(child.pid, 0)  # wait4 gives this child's own peak RSS
        child.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - start
    text = log.read_text().strip()
    if child.returncode != 0:
        raise SystemExit(f"export failed: {text}")
    return usage.ru_maxrss / 1024.0, wall, text.splitlines()[-1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, nargs="+", default=[1.0, 3.0])
    args = parser.parse_args()
    figures = []
    with tempfile.TemporaryDirectory(prefix="georig-bench-") as tmp:
        for minutes in args.minutes:
            folder = Path(tmp) / f"{minutes:g}min"
            video, pos, rig = write_clip_dataset(folder, minutes * 60.0)
            rss, wall, line = peak_rss_of_export(video, pos, rig, folder / "out")
            figures.append((minutes, rss))
            print(f"{minutes:g} min clip: peak RSS {rss:.0f} MiB, {wall:.1f} s ({line})")
    baseline = figures[0][1]
    for minutes, rss in figures[1:]:
        print(f"peak memory {minutes:g} min / {figures[0][0]:g} min: {rss / baseline:.2f} (flat: ~1.0)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
