"""`georig trajectory FILE [--gnss-time gpst|utc] [--min-quality Q] [--max-gap S] [--csv OUT.csv] [--json]
[--attitude]`."""
from __future__ import annotations

import sys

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
    parser.set_defaults(run=run)


def run(args) -> int:
    from cli.terminal import summary, terminal_progress
    from core.errors import GeorigInputError
    from core.fileio import to_json_text
    from core.trajectory import read_trajectory
    from core.trajectory.summary import summarize

    if not args.max_gap > 0:
        raise GeorigInputError(f"--max-gap must be a positive number of seconds, not {args.max_gap}")
    with terminal_progress() as progress:
        trajectory = read_trajectory(args.file, gnss_time=args.gnss_time, min_quality=args.min_quality,
                                     progress=progress)
    report = summarize(trajectory, max_gap_s=args.max_gap)
    clip_report = None
    if args.attitude:
        from core.telemetry.attitude import clip_clock_and_attitude_text

        clip_report = clip_clock_and_attitude_text(args.file, trajectory)
    if args.csv:
        _write_csv(trajectory, args.csv)
    gaps = "gap" if len(report.gaps) == 1 else "gaps"
    line = (f"trajectory: {report.epochs} epochs ({report.format}, {report.time_scale}) "
            f"{report.start_utc} .. {report.end_utc}, {len(report.gaps)} {gaps} > {args.max_gap:g} s"
            + (f", CSV written to {args.csv}" if args.csv else ""))
    if args.json:
        document = {**report.to_dict(), "source_format": report.format, "format": "georig-trajectory-summary",
                    "version": 1}
        if args.csv:
            document["csv"] = args.csv
        sys.stdout.write(to_json_text(document))
        sys.stdout.flush()
        print(line, file=sys.stderr)
        return 0
    print(report.text())
    if clip_report:
        print(clip_report)
    summary(line)
    return 0


def _write_csv(trajectory, path) -> None:
    """The clean epochs CSV; for a Tesla clip's own track, every telemetry field of every frame as well."""
    from core.tesla.telemetry import TESLA_SEI_FORMAT, write_telemetry_csv
    from core.trajectory.summary import write_trajectory_csv

    if trajectory.format == TESLA_SEI_FORMAT:
        write_telemetry_csv(trajectory, path)
    else:
        write_trajectory_csv(trajectory, path)
