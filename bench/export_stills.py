"""Whole-process export of a folder of JPEG stills: `georig export FOLDER` against copying the files, and against
decoding and re-encoding them (what exporting the stills as frames, like a video's, would cost).

Data: `--count` (default 60) 4000x3000 JPEGs (12 MP, a GoPro's photo size; quality 90, textured so that they
compress like photos, 1 s apart) with EXIF capture times inside a synthetic drive's trajectory (GPST .pos at
5 Hz), and the drive's front-camera rig (its 4:3 calibration scaled to the stills). Three whole processes,
alternated `--repeat` times (default 3), best wall time of each:
- copy: a Python process that copies every file (`shutil.copyfile`): the I/O no export can avoid;
- re-encode: a Python process that decodes every image and JPEG-encodes it at quality 95 (OpenCV);
- georig: the `georig export` a user runs (start-up, trajectory, EXIF reading, planning, tags, atomic writes,
  SHA-256 for the manifest, sidecars).

    .venv/bin/python bench/export_stills.py [--count 60] [--repeat 3]
"""
from __future__ import annotations

import argparse
import datetime as dt
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.export_process import best_of  # noqa: E402  (alternated best-of-N whole processes)

STILL_SIZE = (4000, 3000)


def make_dataset(folder: Path, count: int) -> tuple[Path, Path, Path]:
    """(stills folder, trajectory .pos, rig.json) in `folder`."""
    import cv2
    import numpy as np
    import pyexiv2

    from core.synthetic.drive import make_drive, write_drive_dataset

    truth = make_drive("turn", duration_s=count + 2.0, speed_mps=11.2)
    paths = write_drive_dataset(folder / "drive", truth, video_size=(160, 120), fps=10.0)
    stills = folder / "front"
    stills.mkdir()
    rng = np.random.default_rng(3)
    w, h = STILL_SIZE
    for k in range(count):
        coarse = cv2.resize(rng.uniform(40, 215, (h // 40, w // 40, 3)).astype(np.float32), (w, h),
                            interpolation=cv2.INTER_CUBIC)
        image = np.clip(coarse + rng.normal(0, 6, (h, w, 3)), 0, 255).astype(np.uint8)
        encoded = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 90])[1].tobytes()
        when = dt.datetime.fromtimestamp(truth.video_start_utc + 1.0 + k, tz=dt.timezone.utc)
        data = pyexiv2.ImageData(encoded)
        data.modify_exif({"Exif.Photo.DateTimeOriginal": when.strftime("%Y:%m:%d %H:%M:%S"),
                          "Exif.Photo.SubSecTimeOriginal": f"{when.microsecond // 1000:03d}",
                          "Exif.Photo.OffsetTimeOriginal": "+00:00"})
        (stills / f"GOPR{k:04d}.JPG").write_bytes(data.get_bytes())
        data.close()
    return stills, paths.trajectory_pos, paths.rig_json


def copy_main(source: Path, target: Path) -> None:
    target.mkdir()
    for path in sorted(source.glob("*.JPG")):
        shutil.copyfile(path, target / path.name)


def reencode_main(source: Path, target: Path) -> None:
    import cv2
    import numpy as np

    target.mkdir()
    for path in sorted(source.glob("*.JPG")):
        image = cv2.imdecode(np.frombuffer(path.read_bytes(), np.uint8), cv2.IMREAD_COLOR)
        (target / path.name).write_bytes(cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 95])[1].tobytes())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=60)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--copy", nargs=2, help=argparse.SUPPRESS)
    parser.add_argument("--reencode", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.copy or args.reencode:
        (copy_main if args.copy else reencode_main)(*map(Path, args.copy or args.reencode))
        return 0
    georig = Path(sys.executable).with_name("georig")
    with tempfile.TemporaryDirectory(prefix="georig-bench-stills-") as tmp:
        tmp = Path(tmp)
        stills, pos, rig = make_dataset(tmp, args.count)
        megabytes = sum(p.stat().st_size for p in stills.iterdir()) / 1e6
        commands = {
            "copy": [sys.executable, __file__, "--copy", str(stills), str(tmp / "copy")],
            "reencode": [sys.executable, __file__, "--reencode", str(stills), str(tmp / "reencode")],
            "georig": [str(georig), "export", str(stills), "--trajectory", str(pos), "--rig", str(rig), "-o",
                       str(tmp / "georig")]}
        best = best_of(commands, args.repeat, tmp)
        written = len(list((tmp / "georig").glob("*.jpg")))
    print(f"{args.count} stills of {STILL_SIZE[0]}x{STILL_SIZE[1]}, {megabytes:.0f} MB; georig wrote {written}")
    labels = {"copy": "copy process (shutil.copyfile)", "reencode": "re-encode process (decode + JPEG q95)",
              "georig": "georig export process"}
    for name, label in labels.items():
        print(f"{label + ':':42s}{best[name]:.2f} s")
    ratios = "; ".join(f"georig / {name}: {best['georig'] / best[name]:.2f}" for name in ("copy", "reencode"))
    print(f"ratio {ratios} (whole processes, best of {args.repeat}, alternated)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
