"""`georig sync VIDEO_OR_FOLDER... --trajectory FILE [--time-source S] [--tz ZONE] [--json]`.

For each clip (folders are searched below, TeslaCam layout or not), the clock offset between its frame times
(from the chosen time source) and the GNSS trajectory, matched on the car's SEI telemetry (`core.sync.offset`).
"""
from __future__ import annotations

import sys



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
    parser.set_defaults(run=run)


def _videos(inputs: list[str]):
    """The clips to sync: files as given, folders searched below (each TeslaCam slot+camera once)."""
    from pathlib import Path

    from core.tesla.clips import find_clips

    videos = []
    for given in inputs:
        path = Path(given)
        if path.is_dir():
            clips, _duplicates, others = find_clips(path)
            videos.extend(sorted([clip.path for clip in clips] + others))
        else:
            videos.append(path)
    return videos


def run(args) -> int:
    from cli.terminal import summary, terminal_progress
    from core.errors import GeorigInputError
    from core.fileio import to_json_text
    from core.telemetry.sync import estimate_video_offset
    from core.timing.frame_times import clip_start_utc, frame_times_utc
    from core.timing.utc import iso_utc_ms
    from core.trajectory import read_trajectory
    from core.video.reader import probe

    if not args.max_offset > 0:
        raise GeorigInputError(f"--max-offset must be a positive number of seconds, not {args.max_offset}")
    videos = _videos(args.inputs)
    if not videos:
        raise GeorigInputError(f"no video found in {', '.join(args.inputs)}")
    entries, failures = [], []
    with terminal_progress() as progress:
        trajectory = read_trajectory(args.trajectory, gnss_time=args.gnss_time, progress=progress)
        for video in videos:
            entry = {"video": str(video), "time_source": args.time_source}
            try:
                info = probe(video)
                timing = clip_start_utc(info, args.time_source, tz=args.tz, start=args.start, end=args.end)
                for warning in timing.warnings:
                    progress.warn(warning)
                entry["start_utc"] = iso_utc_ms(timing.start_utc)
                result = estimate_video_offset(info, frame_times_utc(info, timing), trajectory, progress=progress,
                                               max_offset_s=args.max_offset)
            except GeorigInputError as exc:
                if len(videos) == 1:
                    raise
                progress.warn(exc.one_line())
                failures.append(exc)
                entries.append({**entry, "time_offset_s": None, "sigma_s": None, "method": None,
                                "error": exc.one_line()})
                continue
            for warning in result.warnings:
                progress.warn(warning)
            details = result.as_dict()
            entries.append({**entry, "time_offset_s": result.time_offset_s, "sigma_s": result.sigma_s,
                            "method": result.method, "verdict": result.verdict,
                            "speed_scale": result.speed_scale, "channels": details["channels"]})
            if not args.json:
                print(result.message)
    synced = [e for e in entries if e.get("time_offset_s") is not None]
    if not synced:
        raise GeorigInputError(f"no clip could be synced ({failures[0].one_line()})")
    offsets = [e["time_offset_s"] for e in synced]
    line = (f"sync: {len(synced)} of {len(entries)} clips synced, offsets {min(offsets):+.3f} .. "
            f"{max(offsets):+.3f} s, {sum(e['verdict'] == 'constrained' for e in synced)} constrained")
    if args.json:
        sys.stdout.write(to_json_text({"format": "georig-sync", "version": 1, "trajectory": args.trajectory,
                                       "clips": entries}))
        sys.stdout.flush()
        print(line, file=sys.stderr)
        return 0
    summary(line)
    return 0


