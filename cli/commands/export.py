"""`georig export VIDEO_OR_FOLDER... --trajectory FILE --rig RIG.json -o OUTDIR`: geotagged JPEGs for SfM."""
from __future__ import annotations

from contextlib import contextmanager


def register(subparsers) -> None:
    from core.timing import TIME_SOURCES

    parser = subparsers.add_parser(
        "export", help="extract frames as geotagged JPEGs (EXIF, Pix4D XMP) with geo.txt / Pix4D / Metashape files",
        description="Pick frames at --fps by their PTS, time them (paper Eq. 5: the file mtime is the end of "
                    "recording, or another --time-source), interpolate the trajectory, apply each rig camera's "
                    "lever arm and boresight, and write JPEGs with EXIF GPS, the Pix4D XMP packet, frames.csv, "
                    "geo.txt (OpenDroneMap), pix4d_geolocation.csv, metashape_reference.csv and colmap_ref_images.txt.")
    parser.add_argument("sources", nargs="+", metavar="VIDEO_OR_FOLDER",
                        help="video files, or folders of them (TeslaCam names are matched to rig cameras)")
    parser.add_argument("--trajectory", required=True, metavar="FILE", help="GNSS trajectory (.pos, NMEA, GPX, CSV)")
    parser.add_argument("--gnss-time", choices=("gpst", "utc"),
                        help="time scale of a trajectory file that does not state it")
    parser.add_argument("--min-quality", metavar="Q", help="drop trajectory epochs worse than Q (fix, float, ...)")
    parser.add_argument("--rig", required=True, metavar="RIG.json", help="rig: calibration, lever arm, boresight")
    parser.add_argument("--camera", metavar="NAME", help="export only this rig camera")
    parser.add_argument("--fps", type=float, default=5.0, help="frames per second to keep (default 5)")
    parser.add_argument("--crs", metavar="EPSG:xxxx", help="projected CRS (default: UTM zone of the trajectory)")
    parser.add_argument("--time-source", choices=TIME_SOURCES, default="mtime",
                        help="clip start: mtime - duration (default, Eq. 5), TeslaCam file name (needs --tz), "
                             "container creation_time, or manual (--start or --end)")
    parser.add_argument("--tz", metavar="ZONE", help="time zone of file names and naive times (America/New_York)")
    parser.add_argument("--start", metavar="ISO8601",
                        help="with --time-source manual: the clip's start; otherwise: export from this time on")
    parser.add_argument("--end", metavar="ISO8601",
                        help="with --time-source manual: the clip's end; otherwise: export up to this time")
    parser.add_argument("--time-offset", default="0", metavar="S|auto",
                        help="seconds added to every frame time, or 'auto' to estimate it per clip")
    parser.add_argument("--interp", choices=("linear", "spline"), default="spline",
                        help="trajectory interpolation between epochs: spline (default: follows turns) or linear "
                             "(the paper's; cuts the chord of a turn)")
    parser.add_argument("--max-gap", type=float, default=1.0, metavar="S",
                        help="never interpolate across trajectory gaps longer than S seconds (default 1)")
    parser.add_argument("--quality", type=int, default=95, help="JPEG quality 1..100 (default 95)")
    parser.add_argument("--undistort", action="store_true", help="write undistorted frames (same K, no distortion)")
    parser.add_argument("--overwrite", action="store_true", help="allow writing into a non-empty folder")
    parser.add_argument("--resume", action="store_true",
                        help="continue an interrupted export into the same folder: clips its manifest lists as "
                             "complete (with matching hashes) are kept, the others are exported")
    parser.add_argument("--scheduler", metavar="local|tcp://HOST:PORT",
                        help="run the clips on Dask: 'local' starts worker processes on this machine, "
                             "tcp://HOST:PORT joins a running 'dask scheduler' (needs georig[dask]; the inputs "
                             "and the output folder must be paths every worker can reach)")
    parser.add_argument("--workers", type=int, metavar="N",
                        help="with --scheduler local: number of worker processes (default: one per core)")
    parser.add_argument("-o", "--output", required=True, metavar="OUTDIR", help="output folder")
    parser.set_defaults(run=run)


def _time_offset(text: str):
    from core.errors import GeorigInputError

    if text.strip().lower() == "auto":
        return "auto"
    try:
        return float(text)
    except ValueError:
        raise GeorigInputError(f"--time-offset must be seconds or 'auto', not {text!r}") from None


@contextmanager
def _runner(args):
    """The in-process export, or a Dask runner for --scheduler (SIGTERM then stops it as Ctrl-C does)."""
    if args.scheduler is None:
        yield None
        return
    import signal

    from core.export.distributed import open_runner

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        with open_runner(args.scheduler, args.workers) as runner:
            print(runner.describe(), flush=True)
            yield runner
    finally:
        signal.signal(signal.SIGTERM, previous)


def _clip_line(clip, runner) -> str:
    budget = clip.sync_budget
    line = f"{clip.video} ({clip.camera}): {clip.frames_written} frames"
    if budget:
        line += (f", start {clip.time_source} offset {clip.time_offset_s:+.3f} s ({clip.offset_method}); sync "
                 f"budget: {budget['time_sigma_s'] * 1000:.0f} ms at {budget['speed_mps']:.1f} m/s -> "
                 f"{budget['position_sigma_m'] * 100:.1f} cm; expected horizontal 1-sigma "
                 f"{clip.expected_sigma_h_m * 100:.1f} cm")
    run = getattr(runner, "runs", {}).get((clip.path, clip.camera))
    if run is not None:
        line += f"; {run.seconds:.1f} s on {run.worker}"
    return line


def run(args) -> int:
    import sys
    from pathlib import Path

    from cli.terminal import summary, terminal_progress
    from core.errors import Cancelled
    from core.export import export_frames
    from core.fileio import prepare_output_dir
    from core.rig import Rig
    from core.trajectory import read_trajectory

    offset = _time_offset(args.time_offset)
    if Path(args.output).exists() and not args.resume:
        prepare_output_dir(args.output, args.overwrite)  # refuse early, before reading anything
    rig = Rig.load(args.rig)
    with terminal_progress() as progress:
        trajectory = read_trajectory(args.trajectory, gnss_time=args.gnss_time, min_quality=args.min_quality,
                                     progress=progress)
        try:
            with _runner(args) as runner:
                result = export_frames(args.sources, trajectory, rig, args.output, fps=args.fps, crs=args.crs,
                                       camera=args.camera, time_source=args.time_source, tz=args.tz,
                                       time_offset_s=offset, start=args.start, end=args.end,
                                       quality=args.quality, undistort=args.undistort, overwrite=args.overwrite,
                                       interp=args.interp, max_gap_s=args.max_gap, resume=args.resume,
                                       runner=runner, progress=progress)
        except (KeyboardInterrupt, Cancelled):
            if Path(args.output, "manifest").is_dir():
                print(f"georig: the complete clips are kept in {args.output}; the same command with --resume "
                      "exports the others", file=sys.stderr)
            raise
    for clip in result.clips:
        if clip.sync_budget or args.scheduler:
            print(_clip_line(clip, runner))
    for failure in result.failed:
        print(f"georig: error: {failure.message}", file=sys.stderr)
    summary(result.summary())
    return 2 if result.failed else 0
