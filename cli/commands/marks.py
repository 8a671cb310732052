"""`georig marks propagate --frames FRAMES.csv --calib CALIB.json --marks SEED.csv [--gcps GCPS.csv]
[--crs EPSG:xxxx] [--video CLIP.mp4 ...] -o MARKS.csv`: from one seed mark per point, its marks in the other
exported frames, each with a score and a status (accepted / needs_review / rejected)."""
from __future__ import annotations

from cli.arguments import add_points_datum


def register(subparsers) -> None:
    parser = subparsers.add_parser("marks", help="work on image marks (propagate seed marks to other frames)")
    actions = parser.add_subparsers(dest="marks_command", metavar="ACTION")
    actions.required = True
    propagate = actions.add_parser(
        "propagate", help="find each seed-marked point in the other exported frames",
        description="Points with coordinates (--gcps) are predicted from the frames' poses and found by template "
                    "matching; points without are tracked through the video (--video, default: the clip named "
                    "in frames.csv next to it or one folder up) or between the exported frames.")
    propagate.add_argument("--frames", required=True, metavar="FRAMES.csv", help="frames.csv written by export")
    propagate.add_argument("--calib", required=True, metavar="CALIB.json", help="the exported frames' calibration")
    propagate.add_argument("--marks", required=True, metavar="SEED.csv",
                           help="one seed mark per point: image,id,u,v (distorted px)")
    propagate.add_argument("--gcps", metavar="GCPS.csv",
                           help="coordinates of the points that have them: id,easting,northing,height or "
                                "id,lat,lon,height")
    add_points_datum(propagate, "--gcp-datum", "control points")
    propagate.add_argument("--crs", metavar="EPSG:xxxx",
                           help="CRS of projected GCP coordinates: must be frames.csv's (the default)")
    propagate.add_argument("--video", action="append", default=[], metavar="CLIP",
                           help="the source clip(s) of the exported frames, for tracking (repeatable)")
    propagate.add_argument("--search-px", type=int, default=None,
                           help="search radius before the prediction error is measured (px, default 16)")
    propagate.add_argument("-o", "--output", required=True, metavar="MARKS.csv",
                           help="proposals: image,id,u,v,score,status,sigma_px,reason")
    propagate.set_defaults(run=run, outputs={"output": "file"}, ranges={"search_px": "positive"})


def run(args) -> int:
    from pathlib import Path

    from cli.terminal import summary, terminal_progress
    from core.camera import CameraModel
    from core.errors import GeorigInputError
    from core.marks.propagate import find_videos, propagate_marks, seeds_from_marks
    from core.marks.records import write_proposed_marks
    from core.marks.with_coordinates import PropagationOptions
    from core.measure import read_frame_table
    from core.pose.gcps import read_gcps
    from core.records.marks import read_marks

    output = Path(args.output)
    inputs = [args.frames, args.calib, args.marks, args.gcps, *args.video]
    for given in inputs:
        if given and output.resolve() == Path(given).resolve():
            raise GeorigInputError("the output is one of the inputs: choose another -o", output)
    options = PropagationOptions()
    if args.search_px is not None:
        if args.search_px < 2:
            raise GeorigInputError(f"--search-px must be at least 2, not {args.search_px}")
        options.initial_radius_px = args.search_px
    table = read_frame_table(args.frames)
    camera = CameraModel.load(args.calib)
    seeds = seeds_from_marks(read_marks(args.marks))
    points = {}
    if args.gcps:
        if args.crs and args.crs.strip().upper() != table.crs.strip().upper():
            raise GeorigInputError(f"--crs {args.crs}: frames.csv is in {table.crs}; give projected GCPs in that CRS "
                                   "(or lat/lon)", args.gcps)
        points = read_gcps(args.gcps, table.crs, args.gcp_datum).points
    with terminal_progress() as progress:
        result = propagate_marks(table, camera, seeds, points, find_videos(table, args.video), options, progress,
                                 seeds_path=Path(args.marks))
        for text in result.warnings:
            progress.warn(text)
    write_proposed_marks(output, result.marks)
    summary(f"marks propagate: {result.summary()} -> {output}")
    return 0
