"""`georig trajectory FILE [--gnss-time gpst|utc] [--min-quality Q] [--max-gap S] [--csv OUT.csv] [--json]
[--attitude]`."""
from __future__ import annotations

QUALITY_NAMES = ("fix", "float", "sbas", "dgps", "single", "ppp", "estimated")


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "trajectory", help="read a GNSS trajectory (.pos, NMEA, GPX, CSV), summarise it, write a clean CSV",
        description="Read a trajectory (format detected from its content), print a summary (epochs, rate, span "
                    "in UTC, time scale, quality, gaps, speed) and optionally write its epochs as CSV.")
    parser.add_argument("file", metavar="FILE", help="RTKLIB/Emlid .pos, NMEA log, GPX, CSV, or MP4 with telemetry")
    parser.add_argument("--gnss-time", choices=("gpst", "utc"),
                        help="time scale of a file that does not state it (a .pos without its header)")
    parser.add_argument("--min-quality", choices=QUALITY_NAMES, metavar="Q",
                        help=f"drop epochs worse than Q ({', '.join(QUALITY_NAMES)}; best first)")
    parser.add_argument("--max-gap", type=float, default=1.0, metavar="S",
                        help="intervals longer than S seconds are reported as gaps (default 1)")
    parser.add_argument("--csv", metavar="OUT.csv", help="write the epochs: utc, lat, lon, height_m, q, sigma_h_m, "
                                                        "sigma_v_m")
    parser.add_argument("--json", action="store_true",
                        help="print the summary as JSON on stdout (the one-line summary then goes to stderr)")
    parser.add_argument("--attitude", action="store_true",
                        help="for a clip with its own telemetry (GoPro GPMF, CAMM): the camera's clock against the "
                             "container time and mtime, and its orientation against the track's heading")
    parser.set_defaults(run=run, outputs={"csv": "file"}, ranges={"max_gap": "positive"})


def run(args) -> int:
    from cli.terminal import report, report_json, terminal_progress
    from core.workflows.trajectory import TrajectoryOptions, run_trajectory

    options = TrajectoryOptions(file=args.file, gnss_time=args.gnss_time, min_quality=args.min_quality,
                                max_gap_s=args.max_gap, csv=args.csv, attitude=args.attitude)
    with terminal_progress() as progress:
        result = run_trajectory(options, progress)
    if args.json:
        report_json(result, result.document(args.csv))
    else:
        report(result)
    return 0
