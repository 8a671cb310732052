"""Benchmark: calibrating a 20 s 1280x960 board video, Georig against the naive OpenCV loop, as whole processes.

Both are timed the way a user runs them, start-up and imports included, on the same file:
- Georig: `python -m cli calibrate VIDEO --board 9x6 --square 0.03 -o CALIB.json --quiet` (the board followed
  through every decoded frame, the clip cut at keyframes into parts that balance the cores, each part decoded and
  tracked on its own thread (core/calibration/sources.py, track.py): searched where there is no track, tracked
  elsewhere; every frame a candidate view (30 a second), diversity selection of up to
  600, F-test parameter selection, robust second pass, the fold check, diagnostics, the calibration JSON and the
  report);
- naive (the baseline, measured in the same run): `bench/naive_video_calibration.py`, every frame decoded by the
  same PyAV decoder, full-resolution `findChessboardCorners` + 11x11 `cornerSubPix` on each, one
  `calibrateCamera` on every detected view.
Both decode every frame with the same reader (core.video.reader); the decode floor is printed too, and each
program's start-up. The decode,
the start-up and the solve are Georig's floor: a 15 fps clip halves the naive loop's work and not that floor,
so the ratio is lower there. CPU seconds are printed beside wall seconds:
on a shared machine the wall clock of a process that decodes on one thread while another tracks (Georig) and
of one whose decoding is frame-threaded (the naive loop) are disturbed differently; the CPU ratio is the steadier
figure.
Accuracy of both: the projection difference to the true camera (mrcal style, after the best small rotation) on a
pixel grid over the image cells the views cover, and each solve's RMSE; Georig's stated 1-sigma against its true
RMS error.

Both decode every frame, B-frames included (Georig skipped the non-reference ones until it was measured that a
third of the views leaves it further from the truth than the naive loop); `--b-frames 2` re-encodes the rendered
clip as I B B P ... first (the coding of many cameras) and both methods read that.

Run: `.venv/bin/python bench/calibrate_video.py [--fps 30] [--seconds 20] [--repeat 3] [--cache DIR] [--b-frames 2] [--seed 7]`
or, for the stated 1-sigma over many clips (no timing), `... --honesty-seeds 43 --cache DIR [--lens fisheye] [--relocation always|never]`
or, for the tracker's grid check on one clip, `... --grid-check [--lens fisheye] [--seed N] --cache DIR`,
or the detection in 1 to 4 parts, `... --parts --cache DIR [--repeat 6]`,
or Georig's and the naive loop's accuracy over many clips, `... --versus-naive-seeds 43 --cache DIR [--sample-fps 10]`,
or long recordings (three clips' views a set) solved with 200 views and with the default cap, `... --long-sets 14
--cache DIR [--relocation always|never]`, or the relocation's speed, `... --relocation-speed --cache DIR [--seconds 60]`
(times: fastest of the alternated runs of each method, wall clock, with the CPU time of that run, and the ratio
run by run, each naive run over the Georig run before it; `--cache`
keeps the rendered clip for the next run).
"""
from __future__ import annotations

import argparse
import json
from contextlib import contextmanager
from fractions import Fraction
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import av
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core.calibration.defaults import DEFAULT_VIDEO_SAMPLE_FPS  # noqa: E402
from core.calibration.diagnostics import data_pixels, heat_map, projection_difference  # noqa: E402
from core.camera.model import CameraModel  # noqa: E402
from core.synthetic.checkerboard import render_calibration_video  # noqa: E402
from core.video.reader import iter_frames  # noqa: E402

BOARD = (9, 6)
SQUARE_M = 0.03
# The lens: fx / fy = 1105.0 / 1103.5 = 1.0014 (non-square pixels a calibration must free).
TRUTH = CameraModel("pinhole", (1280, 960), np.array([[1105.0, 0, 645.3], [0, 1103.5, 478.1], [0, 0, 1]]),
                    [-0.28, 0.08, 0.0005, -0.0003, 0.0])
# For --honesty-seeds --lens fisheye: the tests' fisheye (tests/calibration/calibration_truth.py), about 150 degrees
# across the diagonal, whose detector bias the relocation removes (core/calibration/rectified.py).
FISHEYE = CameraModel("fisheye", (800, 600), np.array([[270.0, 0, 401.2], [0, 270.8, 301.1], [0, 0, 1]]),
                      [0.04, -0.015, 0.003, -0.0008])
LENSES = {"pinhole": TRUTH, "fisheye": FISHEYE}


def timed(command: list[str]) -> tuple[float, float]:
    """Run a command to completion; (wall s, CPU s of the child: user + system)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(command, cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


@contextmanager
def clip_folder(args):
    """The folder the rendered clips go to: `--cache` (created), else a temporary one for this run."""
    if args.cache:
        args.cache.mkdir(parents=True, exist_ok=True)
        yield args.cache
        return
    with tempfile.TemporaryDirectory() as tmp:
        yield Path(tmp)


def rendered_clip(folder: Path, fps: float, seconds: float, b_frames: int = 0, seed: int = 7,
                  lens: str = "pinhole") -> Path:
    prefix = "board" if lens == "pinhole" else f"board_{lens}"
    video = folder / f"{prefix}_{fps:g}fps_{seconds:g}s_seed{seed}.mp4"
    if not video.exists():
        t0 = time.perf_counter()
        partial = video.with_suffix(".part.mp4")
        render_calibration_video(partial, LENSES[lens], BOARD, SQUARE_M, duration_s=seconds, fps=fps, seed=seed)
        partial.rename(video)
        print(f"rendered {video.name} in {time.perf_counter() - t0:.1f} s")
    if not b_frames:
        return video
    coded = folder / f"{video.stem}_b{b_frames}.mp4"
    if not coded.exists():
        partial = coded.with_suffix(".part.mp4")
        with_b_frames(video, partial, b_frames, fps)
        partial.rename(coded)
    return coded


def with_b_frames(source: Path, target: Path, b_frames: int, fps: float) -> None:
    """Re-encode `source` as H.264 with `b_frames` non-reference B-frames between references (I B B P B B P ...,
    as many cameras code), so both methods read the kind of clip most cameras write."""
    with av.open(str(source)) as inp, av.open(str(target), mode="w") as out:
        stream = out.add_stream("libx264", rate=Fraction(fps).limit_denominator(1000))
        stream.width, stream.height, stream.pix_fmt = TRUTH.image_size[0], TRUTH.image_size[1], "yuv420p"
        stream.options = {"crf": "18", "preset": "veryfast", "bf": str(b_frames),
                          "x264-params": "b-adapt=0:b-pyramid=0"}
        for frame in inp.decode(video=0):
            for packet in stream.encode(av.VideoFrame.from_ndarray(frame.to_ndarray(format="bgr24"),
                                                                   format="bgr24")):
                out.mux(packet)
        for packet in stream.encode():
            out.mux(packet)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fps", type=float, default=30.0, help="frame rate of the rendered clip (30, a camera's)")
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--seed", type=int, default=7, help="the board's path through the views (other seeds: other clips of the same lens)")
    parser.add_argument("--repeat", type=int, default=3,
                        help="time each method this many times, alternating, and keep the fastest (the machine is "
                             "shared: the minimum is the least disturbed run)")
    parser.add_argument("--cache", type=Path, help="keep the rendered clip in this folder and reuse it")
    parser.add_argument("--b-frames", type=int, default=0,
                        help="re-encode the clip with this many B-frames between references (a camera's coding; "
                             "the default 0 is the rendered clip: every frame a reference)")
    parser.add_argument("--lens", choices=sorted(LENSES), default="pinhole",
                        help="with --honesty-seeds: the issue's pinhole lens (default) or a fisheye")
    parser.add_argument("--relocation", choices=("auto", "always", "never"), default="auto",
                        help="with --honesty-seeds or --long-sets: relocate the video views as the bias check "
                             "says (auto), or "
                             "whatever it says (what the relocation brings, or what it saves)")
    parser.add_argument("--honesty-seeds", type=int, metavar="N",
                        help="instead of timing: calibrate the clips of seeds 1..N (rendered once into --cache) and "
                             "compare the stated 1-sigma with the true error over them")
    parser.add_argument("--versus-naive-seeds", type=int, metavar="N",
                        help="no timing: Georig's and the naive loop's p95 from the truth on the clips of seeds 1..N")
    parser.add_argument("--sample-fps", type=float, default=DEFAULT_VIDEO_SAMPLE_FPS,
                        help="Georig's candidate views per second (timing, --versus-naive-seeds, --honesty-seeds)")
    parser.add_argument("--relocation-speed", action="store_true",
                        help="no calibration: the tangent-plane relocation of one clip's views, one view at a time "
                             "against rectified.tangent_plane_corners_of_views")
    parser.add_argument("--long-sets", type=int, metavar="N",
                        help="no timing: N sets of three clips' views each (seeds 1..3N), solved with 200 views and "
                             "with the default cap")
    parser.add_argument("--grid-check", action="store_true",
                        help="instead of timing: the tracker's grid check on the clip (--seed, --lens): the largest "
                             "misfit of its quadratic map and of a homography, in corner spacings")
    parser.add_argument("--parts", action="store_true",
                        help="instead of timing whole processes: the board detection of the clip in-process, cut in "
                             "1 to 4 parts (the cut sources.split_times would choose for each count)")
    args = parser.parse_args()
    modes = {"parts": detection_by_parts, "honesty_seeds": honesty_over_clips,
             "versus_naive_seeds": versus_naive_over_clips, "long_sets": long_sets,
             "relocation_speed": relocation_speed, "grid_check": grid_check}
    for option, mode in modes.items():  # a mode instead of the timing below
        if getattr(args, option):
            return mode(args)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        folder = args.cache or tmp
        folder.mkdir(parents=True, exist_ok=True)
        video = rendered_clip(folder, args.fps, args.seconds, args.b_frames, args.seed)
        calib, naive_out = tmp / "calibration.json", tmp / "naive.npz"
        georig_cmd = [sys.executable, "-m", "cli", "calibrate", str(video), "--board", f"{BOARD[0]}x{BOARD[1]}",
                      "--square", str(SQUARE_M), "-o", str(calib), "--quiet",
                      "--sample-fps", f"{args.sample_fps:g}"]
        naive_cmd = [sys.executable, str(ROOT / "bench" / "naive_video_calibration.py"), str(video),
                     f"{BOARD[0]}x{BOARD[1]}", str(SQUARE_M), str(naive_out)]
        georig_runs, naive_runs = [], []
        for _ in range(max(1, args.repeat)):
            georig_runs.append(timed(georig_cmd))
            naive_runs.append(timed(naive_cmd))
        georig_s, georig_cpu = min(georig_runs)
        naive_s, naive_cpu = min(naive_runs)
        # Start-up alone: what each program imports before its first frame (part of the times above).
        georig_imports = min(timed([sys.executable, "-c", "import cli.main, cli.commands.calibrate, "
                                    "core.workflows.calibrate, core.calibration.sources, cli.terminal"])[1] for _ in range(2))
        naive_imports = min(timed([sys.executable, "-c", "import cv2, numpy, core.video.reader"])[1]
                            for _ in range(2))
        t0 = time.perf_counter()
        for _ in iter_frames(video, gray=True):
            pass
        decode_s = time.perf_counter() - t0
        document = json.loads(calib.read_text())
        naive = np.load(naive_out)

    print(f"clip: {args.seconds:g} s at {args.fps:g} fps, {TRUTH.image_size[0]}x{TRUTH.image_size[1]}, "
          f"{args.b_frames} B-frames between references")
    print("runs (wall s): georig " + ", ".join(f"{w:.2f}" for w, _ in georig_runs) + "; naive "
          + ", ".join(f"{w:.2f}" for w, _ in naive_runs))
    camera = CameraModel.from_dict(document)
    naive_camera = CameraModel("pinhole", TRUTH.image_size, naive["K"], naive["dist"])
    georig_points = np.vstack([np.asarray(f["corners"]).reshape(-1, 2) for f in document["frames"]
                               if f.get("corners") is not None])
    region = heat_map(np.vstack([georig_points, naive["points"]]), TRUTH.image_size)
    pixels = data_pixels(region, TRUTH.image_size)
    diff_georig = projection_difference(camera, TRUTH, pixels)
    diff_naive = projection_difference(naive_camera, TRUTH, pixels)
    used = sum(f.get("used", False) for f in document["frames"])
    print(f"naive  : {naive_s:6.2f} s (CPU {naive_cpu:5.2f} s)  {int(naive['views'])} views  RMSE "
          f"{float(naive['rms']):.3f} px  vs truth median {np.nanmedian(diff_naive):.3f} px, p95 "
          f"{np.nanpercentile(diff_naive, 95):.3f} px, max {np.nanmax(diff_naive):.3f} px")
    print(f"georig : {georig_s:6.2f} s (CPU {georig_cpu:5.2f} s)  {used} views  RMSE {document['rmse_px']:.3f} px  "
          f"vs truth median {np.nanmedian(diff_georig):.3f} px, p95 {np.nanpercentile(diff_georig, 95):.3f} px, "
          f"max {np.nanmax(diff_georig):.3f} px")
    stated = document["projection_uncertainty_px"]
    true_rms = float(np.sqrt(np.nanmean(diff_georig ** 2)))
    print(f"georig : fx/fy {camera.fx / camera.fy:.5f} (truth {TRUTH.fx / TRUTH.fy:.5f}); held: "
          f"{', '.join(document['fixed']) or 'none'}; stated 1-sigma {stated:.3f} px against a true RMS "
          f"error of {true_rms:.3f} px (ratio {true_rms / stated:.2f})")
    print(f"decode floor: {decode_s:.2f} s to decode every frame to gray in this process (both pay it); "
          f"start-up (imports, CPU): georig {georig_imports:.2f} s, naive {naive_imports:.2f} s")
    # The machine's speed drifts between runs (by a quarter on the shared 2-core machine): each naive run over the
    # Georig run just before it cancels the drift that the fastest of each leaves in.
    paired = [n / g for (g, _), (n, _) in zip(georig_runs, naive_runs)]
    print(f"speed-up {naive_s / georig_s:.1f}x (naive {naive_s:.2f} s / georig {georig_s:.2f} s, whole processes; "
          f"CPU {naive_cpu / georig_cpu:.1f}x; run by run {min(paired):.1f}-{max(paired):.1f}x, median "
          f"{float(np.median(paired)):.1f}x); accuracy ratio (p95 vs truth, naive / georig) "
          f"{np.nanpercentile(diff_naive, 95) / np.nanpercentile(diff_georig, 95):.2f}")
    return 0


def detection_by_parts(args) -> int:
    """The detection pass (`track.detect_many` over `sources.iter_gray_frames`) with the clip cut in 1 to
    MAX_PARTS parts: for each count the cut `split_times` picks when limited to it; wall and CPU time, median of
    --repeat runs (at least 5) alternated between the counts."""
    from core.calibration import sources, track

    with clip_folder(args) as folder:
        video = rendered_clip(folder, args.fps, args.seconds, args.b_frames, args.seed, args.lens)
        info = sources.probe(video)
        cuts, chosen = {}, sources.split_times(info)
        most = sources.MAX_PARTS
        for parts in range(1, most + 1):
            sources.MAX_PARTS = parts
            cut = sources.split_times(info, cores=parts)  # as many parts as allowed, where they can be
            if cut not in cuts.values():
                cuts[parts] = cut
        sources.MAX_PARTS = most
        real_split = sources.split_times
        times: dict = {parts: [] for parts in cuts}
        for _ in range(max(5, args.repeat)):
            for parts, cut in cuts.items():
                sources.split_times = lambda _info, cut=cut: cut
                start_wall, start_cpu = time.perf_counter(), time.process_time()
                list(track.detect_many(sources.CandidateFrames([video], 10.0), BOARD))
                times[parts].append((time.perf_counter() - start_wall, time.process_time() - start_cpu))
        sources.split_times = real_split
    print(f"keyframes at {', '.join(f'{t:.1f}' for t in info.keyframe_times_s)} s; split_times chooses "
          f"{[round(t, 2) for t in chosen]} on this machine")
    for parts, cut in cuts.items():
        wall, cpu = np.median(np.array(times[parts]), axis=0)
        print(f"cut at {[round(t, 2) for t in cut]} ({len(cut) + 1} parts): {wall:.3f} s wall, {cpu:.3f} s CPU "
              f"(medians of {len(times[parts])})")
    return 0


def grid_check(args) -> int:
    """The misfit the tracker's grid check (`track.off_the_grid`, a quadratic map of the previous grid) finds at
    every tracked candidate of the clip, and what a homography (the previous rule) finds on the same pairs, in
    corner spacings: the distribution that TRACK_CONSISTENCY sits above."""
    import cv2

    from core.calibration import track
    from core.calibration.detect import corner_spacing
    from core.calibration.sources import iter_gray_frames

    pairs = []
    check = track.off_the_grid

    def recorded(previous, refined):
        misfit = check(previous, refined)
        H, _ = cv2.findHomography(previous, refined, 0)
        mapped = cv2.perspectiveTransform(previous.reshape(-1, 1, 2), H).reshape(-1, 2)
        spacing = corner_spacing(previous, BOARD)
        pairs.append(((misfit / spacing).max(), (np.linalg.norm(refined - mapped, axis=1) / spacing).max()))
        return misfit

    track.off_the_grid = recorded
    with clip_folder(args) as folder:
        video = rendered_clip(folder, args.fps, args.seconds, args.b_frames, args.seed, args.lens)
        items = list(iter_gray_frames([video], 10.0))
        for info, image in items:
            list(track.iter_chain(info["part"] if "part" in info else [(info, image)], BOARD))
    quadratic, homography = np.array(pairs).T
    limit = track.TRACK_CONSISTENCY
    passed, both = quadratic <= limit, (quadratic <= limit) & (homography <= limit)
    print(f"{len(quadratic)} grid checks, limit {limit} spacing. Quadratic map: {int(np.sum(~passed))} over it, the "
          f"largest of the others {quadratic[passed].max():.3f} (median {np.median(quadratic):.3f}). Homography: "
          f"{int(np.sum(homography > limit))} over it, {int(np.sum(passed & (homography > limit)))} of them "
          f"passed by the quadratic map; the largest where both pass {homography[both].max():.3f} (median "
          f"{np.median(homography):.3f})")
    return 0


def force_relocation(choice: str) -> None:
    """`--relocation always|never`: the video check's verdict overridden (its measured bias kept), `auto` leaves it."""
    from core.calibration import relocation

    if choice != "auto":
        bias_check = relocation.video_check
        relocation.video_check = lambda *a: {**bias_check(*a), "relocated": choice == "always"}


def honesty_over_clips(args) -> int:
    """One calibration's true error is a single draw (dominated by the focal-length mode on these clips), so the
    stated 1-sigma is judged over clips: RMS(true) / RMS(stated) over the seeds' clips, with the p95 range; the
    fold check's ratio per clip, its correlation with true / covariance over the clips, and what the previous
    rule, covariance x max(1, ratio), would have stated."""
    from core.calibration import calibrate

    force_relocation(args.relocation)
    rows = []
    with clip_folder(args) as folder:
        for seed in range(1, args.honesty_seeds + 1):
            truth = LENSES[args.lens]
            video = rendered_clip(folder, args.fps, args.seconds, args.b_frames, seed, args.lens)
            start = time.perf_counter()
            result = calibrate([video], BOARD, SQUARE_M, model=truth.model, sample_fps=args.sample_fps)
            seconds = time.perf_counter() - start
            diff = projection_difference(result.camera, truth, data_pixels(result.heat, truth.image_size))
            true_rms = float(np.sqrt(np.nanmean(diff ** 2)))
            u = result.uncertainty
            rows.append((true_rms, result.uncertainty_px, float(np.nanpercentile(diff, 95)), u["covariance_px"],
                         u["fold_ratio"] or float("nan"), np.hypot(u["covariance_px"] * max(1.0, u["fold_ratio"] or 1.0),
                                                                  u["projection_test"].get("bias_px", 0.0))))
            check = result.relocation.get("video_check") or {}
            relocated = (f"; detector bias {check['video_bias_px']:+.4f} px against {check['limit_px']:.4f} px: "
                         + ("relocated" if check["relocated"] else "as detected")) if check else ""
            print(f"seed {seed:2d}: {result.n_used} views in {seconds:.1f} s, true RMS {true_rms:.4f} px, stated {result.uncertainty_px:.4f}"
                  f" px (ratio {true_rms / result.uncertainty_px:.2f}), p95 {rows[-1][2]:.3f} px, fold ratio "
                  f"{rows[-1][4]:.2f}, fx / fy {result.camera.fx / result.camera.fy:.5f} (truth "
                  f"{truth.fx / truth.fy:.5f}){relocated}", flush=True)
    table = np.array(rows)
    rms = lambda column: float(np.sqrt(np.mean(table[:, column] ** 2)))  # noqa: E731
    draws = np.random.default_rng(0).integers(0, len(rows), (2000, len(rows)))  # the clips resampled
    spread = np.percentile(np.sqrt(np.mean(table[draws, 0] ** 2, axis=1) / np.mean(table[draws, 1] ** 2, axis=1)),
                           [5, 95])
    print(f"over {len(rows)} clips: true RMS {rms(0):.4f} px, RMS(true) / RMS(stated) {rms(0) / rms(1):.2f} "
          f"(90 % of resampled clip sets {spread[0]:.2f}-{spread[1]:.2f}: one clip's ratio is one draw of its "
          f"focal-length mode, from ~0.05 to ~2; covariance alone {rms(0) / rms(3):.2f}; covariance x max(1, fold "
          f"ratio), the previous rule, {rms(0) / rms(5):.2f}); p95 from the truth "
          f"{table[:, 2].min():.3f}-{table[:, 2].max():.3f} px")
    if len(rows) > 2:
        print(f"fold ratio: RMS {rms(4):.2f}, correlation with true / covariance "
              f"{np.corrcoef(table[:, 0] / table[:, 3], table[:, 4])[0, 1]:.2f}")
    return 0


def versus_naive_over_clips(args) -> int:
    """Georig (in-process) and the naive loop (its program) on the clips of seeds 1..N: each one's p95 from the
    truth over the image cells either's views cover, and on how many clips Georig lands further. The naive loop
    solves on every frame's board (3x Georig's views at 30 fps), so where the error is the noise's, fewer views
    could land further; where it is the model's (k3 free on a lens without it, fx = fy forced), more cannot help."""
    from core.calibration import calibrate

    rows = []
    with clip_folder(args) as folder:
        for seed in range(1, args.versus_naive_seeds + 1):
            video = rendered_clip(folder, args.fps, args.seconds, args.b_frames, seed)
            result = calibrate([video], BOARD, SQUARE_M, model="pinhole", sample_fps=args.sample_fps)
            naive_out = folder / f"{video.stem}.naive.npz"  # kept with the clip
            if not naive_out.exists():
                subprocess.run([sys.executable, str(ROOT / "bench" / "naive_video_calibration.py"), str(video),
                                f"{BOARD[0]}x{BOARD[1]}", str(SQUARE_M), str(naive_out)], cwd=ROOT, check=True)
            naive = np.load(naive_out)
            naive_camera = CameraModel("pinhole", TRUTH.image_size, naive["K"], naive["dist"])
            pixels = data_pixels(result.heat + heat_map(naive["points"], TRUTH.image_size), TRUTH.image_size)
            p95_georig = float(np.nanpercentile(projection_difference(result.camera, TRUTH, pixels), 95))
            p95_naive = float(np.nanpercentile(projection_difference(naive_camera, TRUTH, pixels), 95))
            rows.append((p95_georig, p95_naive, result.camera.fx - TRUTH.fx, float(naive["K"][0, 0]) - TRUTH.fx))
            print(f"seed {seed:2d}: georig {result.n_used} views p95 {p95_georig:.3f} px, naive {int(naive['views'])} "
                  f"views p95 {p95_naive:.3f} px (naive / georig {p95_naive / p95_georig:.2f})", flush=True)
    table = np.array(rows)
    ratio = table[:, 1] / table[:, 0]
    print(f"over {len(rows)} clips: p95 georig median {np.median(table[:, 0]):.3f} px (max {table[:, 0].max():.3f}), "
          f"naive median {np.median(table[:, 1]):.3f} px (max {table[:, 1].max():.3f}); naive / georig median "
          f"{np.median(ratio):.2f}, min {ratio.min():.2f}; georig further on {int(np.sum(ratio < 1))} of {len(rows)}")
    n = len(rows)
    print(f"fx - truth over the clips: georig mean {table[:, 2].mean():+.3f} +- "
          f"{table[:, 2].std() / np.sqrt(n):.3f} px, "
          f"scatter (sd) {table[:, 2].std():.3f} px; naive mean {table[:, 3].mean():+.3f} +- "
          f"{table[:, 3].std() / np.sqrt(n):.3f} px, scatter {table[:, 3].std():.3f} px")
    return 0


def long_sets(args) -> int:
    """What the view cap (`defaults.DEFAULT_MAX_VIEWS`) does on long recordings: each set is the views of three
    clips (seeds 3k+1..3k+3, 10 candidates a second: about 565 boards, as many as the cap takes, a minute of board
    video at the previous default), detected once and solved with the old cap
    of 200 views and with the default; true RMS and p95 from the truth, the stated 1-sigma, the solve's time.
    `--relocation always|never` overrides the video check (relocation.VIDEO_BIAS_FLOOR_PX's figures)."""
    from core.calibration.defaults import DEFAULT_MAX_VIEWS
    from core.calibration.pipeline import solve_views
    from core.calibration.sources import CandidateFrames
    from core.calibration.track import detect_many

    force_relocation(args.relocation)
    caps = (200, DEFAULT_MAX_VIEWS)
    rows: dict[int, list] = {cap: [] for cap in caps}
    with clip_folder(args) as folder:
        for k in range(args.long_sets):
            clips = [rendered_clip(folder, args.fps, args.seconds, args.b_frames, 3 * k + i) for i in (1, 2, 3)]
            detections = list(detect_many(CandidateFrames(clips, 10.0), BOARD))
            line = f"set {k + 1:2d} ({sum(d.found for d in detections)} boards)"
            for cap in caps:
                start = time.perf_counter()
                result = solve_views(detections, BOARD, SQUARE_M, "pinhole", max_views=cap)
                seconds = time.perf_counter() - start
                diff = projection_difference(result.camera, TRUTH, data_pixels(result.heat, TRUTH.image_size))
                true_rms = float(np.sqrt(np.nanmean(diff ** 2)))
                rows[cap].append((true_rms, result.uncertainty_px, float(np.nanpercentile(diff, 95))))
                line += (f" | {result.n_used} views in {seconds:.2f} s: p95 {rows[cap][-1][2]:.3f} px, true RMS "
                         f"{true_rms:.4f} px, stated {result.uncertainty_px:.4f} px")
            print(line, flush=True)
    for cap in caps:
        table = np.array(rows[cap])
        print(f"cap {cap}: true RMS over the sets {np.sqrt(np.mean(table[:, 0] ** 2)):.4f} px, RMS(true) / "
              f"RMS(stated) {np.sqrt(np.mean(table[:, 0] ** 2) / np.mean(table[:, 1] ** 2)):.2f}, p95 from the "
              f"truth median {np.median(table[:, 2]):.3f} px, worst {table[:, 2].max():.3f} px")
    return 0


def relocation_speed(args) -> int:
    """The relocation of every found view of one clip (`--seconds`, `--seed`) through the true lens: one view at a
    time, one thread per view, and `tangent_plane_corners_of_views` (VIEWS_PER_JOB views a job on every core);
    seconds, fastest of `--repeat`, and whether the corners are the same (rectified.VIEWS_PER_JOB's figures)."""
    from concurrent.futures import ThreadPoolExecutor

    from core.calibration.rectified import tangent_plane_corners, tangent_plane_corners_of_views
    from core.calibration.sources import CandidateFrames
    from core.calibration.track import detect_many

    with clip_folder(args) as folder:
        video = rendered_clip(folder, args.fps, args.seconds, args.b_frames, args.seed)
        found = [d for d in detect_many(CandidateFrames([video], args.sample_fps), BOARD) if d.patches is not None]

    def one_at_a_time():
        return [tangent_plane_corners(d.patches, d.corners, TRUTH) for d in found]

    def thread_per_view():
        with ThreadPoolExecutor() as pool:
            return list(pool.map(lambda d: tangent_plane_corners(d.patches, d.corners, TRUTH), found))

    def batched():
        return tangent_plane_corners_of_views([d.patches for d in found], [d.corners for d in found], TRUTH)

    results = {}
    for name, method in (("one view at a time", one_at_a_time), ("one thread per view", thread_per_view),
                         ("batched on every core", batched)):
        times = []
        for _ in range(max(1, args.repeat)):
            start = time.perf_counter()
            results[name] = method()
            times.append(time.perf_counter() - start)
        same = all(np.array_equal(a, b) for a, b in zip(results[name], results["one view at a time"]))
        print(f"{name}: {min(times):.2f} s for {len(found)} views (fastest of {len(times)}), same corners: {same}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
