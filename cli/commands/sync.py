"""`georig sync VIDEO_OR_FOLDER... --trajectory FILE [--time-source S] [--tz ZONE] [--json]`.

For each clip (folders are searched below, TeslaCam layout or not), the clock offset between its frame times
(from the chosen time source) and the GNSS trajectory, matched on the car's SEI telemetry (`core.sync.offset`).
"""
from __future__ import annotations


def register(subparsers) -> None:
    from core.timing import TIME_SOURCES

    parser = subparsers.add_parser(
        "sync", help="measure each clip's clock offset against a GNSS trajectory (Tesla SEI, or a camera's own "
                     "GNSS: GoPro GPMF, CAMM; no control points)",
        description="Match the car's own SEI telemetry (speed, heading, GPS) in every frame, or a camera's own "
                    "GNSS track (GoPro GPMF, CAMM), with the motion of an external GNSS trajectory and report, per "
                    "clip, the seconds to add to its frame times to get true UTC, with a 1-sigma and a verdict.")
    parser.add_argument("inputs", nargs="+", metavar="VIDEO_OR_FOLDER", help="clips, or folders to search below")
    parser.add_argument("--trajectory", required=True, metavar="FILE", help="GNSS trajectory (.pos, NMEA, GPX, CSV)")
    parser.add_argument("--gnss-time", choices=("gpst", "utc"),
                        help="time scale of a trajectory file that does not state it")
    parser.add_argument("--time-source", choices=TIME_SOURCES, default="mtime",
                        help="where the clip's start comes from (default mtime: end of recording, Eq. 5)")
    parser.add_argument("--tz", metavar="ZONE", help="time zone of TeslaCam file names / --start / --end")
    parser.add_argument("--start", metavar="ISO8601", help="clip start for --time-source manual")
    parser.add_argument("--end", metavar="ISO8601", help="clip end for --time-source manual")
    parser.add_argument("--max-offset", type=float, default=120.0, metavar="S",
                        help="search the offset within ±S seconds (default 120)")
    parser.add_argument("--json", action="store_true",
                        help="print the results as JSON on stdout (the one-line summary then goes to stderr)")
    parser.set_defaults(run=run, ranges={"max_offset": "positive"})


def run(args) -> int:
    from cli.terminal import report, report_json, terminal_progress
    from core.workflows.sync import SyncOptions, run_sync

    options = SyncOptions(inputs=tuple(args.inputs), trajectory=args.trajectory, gnss_time=args.gnss_time,
                          time_source=args.time_source, tz=args.tz, start=args.start, end=args.end,
                          max_offset_s=args.max_offset)
    with terminal_progress() as progress:
        result = run_sync(options, progress)
    if args.json:
        report_json(result, result.document(args.trajectory))
    else:
        report(result)
    return 0
