"""`georig export VIDEO_OR_FOLDER... --trajectory FILE --rig RIG.json -o OUTDIR`: geotagged JPEGs for SfM (from
videos, or folders of JPEG stills)."""
from __future__ import annotations


def register(subparsers) -> None:
    from core.timing import DEFAULT_TIME_SOURCE, TIME_SOURCES

    parser = subparsers.add_parser(
        "export", help="extract frames as geotagged JPEGs (EXIF, Pix4D XMP) with the files SfM programs import",
        description="Pick frames at --fps by their PTS, time them (paper Eq. 5: the file mtime is the end of "
                    "recording, or another --time-source), interpolate the trajectory, apply each rig camera's "
                    "lever arm and boresight, and write JPEGs with EXIF GPS (heights above EGM96 unless "
                    "--vertical-datum says otherwise), the Pix4D XMP packet, frames.csv, geo.txt (OpenDroneMap), "
                    "pix4dmatic_geolocation.csv, pix4d_geolocation.csv, metashape_reference.csv (+ import script), "
                    "colmap_ref_images.txt, the OpenSfM / ODM camera and accuracy files, and IMPORT.md, the import "
                    "guide for this export.")
    parser.add_argument("sources", nargs="+", metavar="VIDEO_OR_FOLDER",
                        help="video files, folders of them (TeslaCam names are matched to rig cameras), or "
                             "folders of JPEG stills (timed by their EXIF; copied without re-encoding)")
    parser.add_argument("--trajectory", required=True, metavar="FILE",
                        help="GNSS trajectory (.pos, NMEA, GPX, CSV), or a clip whose own telemetry has GNSS")
    parser.add_argument("--gnss-time", choices=("gpst", "utc"),
                        help="time scale of a trajectory file that does not state it")
    parser.add_argument("--min-quality", metavar="Q", help="drop trajectory epochs worse than Q (fix, float, ...)")
    parser.add_argument("--rig", required=True, metavar="RIG.json", help="rig: calibration, lever arm, boresight")
    parser.add_argument("--camera", metavar="NAME", help="export only this rig camera")
    parser.add_argument("--fps", type=float, default=5.0,
                        help="frames per second to keep of a video (default 5; every still of a folder is kept)")
    parser.add_argument("--crs", metavar="EPSG:xxxx", help="projected CRS (default: UTM zone of the trajectory)")
    parser.add_argument("--time-source", choices=TIME_SOURCES, default=DEFAULT_TIME_SOURCE,
                        help="clip start: auto (default: the GPS clock of a clip's own telemetry, GoPro GPMF or "
                             "CAMM, else mtime), mtime - duration (Eq. 5), TeslaCam file name (needs --tz), "
                             "container creation_time, manual (--start or --end), or telemetry")
    parser.add_argument("--tz", metavar="ZONE",
                        help="time zone of file names, naive times and EXIF times without OffsetTimeOriginal "
                             "(America/New_York, or +HH:MM)")
    parser.add_argument("--interval", type=float, metavar="S",
                        help="with --time-source manual on a folder of stills: seconds between images (in file "
                             "name order; --start is the first image's time, --end the last's)")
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
    parser.add_argument("--boresight-from-telemetry", action="store_true",
                        help="camera angles from each clip's own orientation (CAMM) against the trajectory, for a "
                             "rig whose boresight is not known")
    parser.add_argument("--vertical-datum", choices=("egm96", "egm2008", "ellipsoid"), default="egm96",
                        help="heights in EXIF GPSAltitude and the sidecars: above the EGM96 geoid (default, what "
                             "EXIF and Pix4D mean), EGM2008 (pip install 'georig[egm2008]') or WGS84 ellipsoidal")
    parser.add_argument("--xmp-angles", action="store_true",
                        help="also write yaw/pitch/roll into the XMP and geo.txt (OpenSfM and ODM misread them: "
                             "see IMPORT.md)")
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
    parser.set_defaults(run=run, outputs={"output": "folder"},
                        ranges={"fps": "positive", "max_gap": "positive", "quality": (1, 100),
                                "interval": "positive"})


def run(args) -> int:
    import sys
    from pathlib import Path

    from cli.terminal import report, terminal_progress
    from core.errors import Cancelled
    from core.export.manifest import interrupted_export
    from core.workflows.export import ExportOptions, parse_time_offset, run_export

    options = ExportOptions(
        sources=tuple(args.sources), trajectory=args.trajectory, rig=args.rig, output=args.output,
        gnss_time=args.gnss_time, min_quality=args.min_quality, camera=args.camera, fps=args.fps, crs=args.crs,
        time_source=args.time_source, tz=args.tz, start=args.start, end=args.end,
        time_offset_s=parse_time_offset(args.time_offset), interp=args.interp, max_gap_s=args.max_gap,
        quality=args.quality, undistort=args.undistort, overwrite=args.overwrite,
        vertical_datum=args.vertical_datum, xmp_angles=args.xmp_angles,
        boresight_from_telemetry=args.boresight_from_telemetry, resume=args.resume, scheduler=args.scheduler,
        workers=args.workers, still_interval_s=args.interval)
    with terminal_progress() as progress:
        try:
            result = run_export(options, progress, on_cluster=lambda text: print(text, flush=True))
        except (KeyboardInterrupt, Cancelled):  # Ctrl-C, SIGTERM, SIGHUP (cli.main), the cancel token
            kept = interrupted_export(Path(args.output))
            if kept is not None:
                print(f"georig: the complete clips are kept in {kept} ({args.output} is as it was); the same "
                      "command with --resume exports the others, any other export into it removes them",
                      file=sys.stderr)
            raise
    for failure in result.export.failed:
        print(f"georig: error: {failure.message}", file=sys.stderr)
    report(result)
    return 2 if result.export.failed else 0
