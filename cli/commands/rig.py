"""`georig rig solve --rig RIG.json --trajectory FILE --frames FRAMES.csv --gcps GCPS.csv --marks MARKS.csv
[--camera NAME] [--fix-lever] [--crs EPSG:xxxx] -o RIG_SOLVED.json`: boresight, lever arm and clock offset of
each rig camera from control points marked in exported frames."""
from __future__ import annotations

from cli.arguments import add_points_datum


def register(subparsers) -> None:
    parser = subparsers.add_parser("rig", help="rig calibration (boresight, lever arm, clock offset)")
    rig_commands = parser.add_subparsers(dest="rig_command", metavar="RIG_COMMAND")
    rig_commands.required = True
    solve = rig_commands.add_parser(
        "solve", help="solve boresight, lever arm and clock offset from GCPs marked in exported frames")
    solve.add_argument("--rig", required=True, metavar="RIG.json", help="the rig used for the export")
    solve.add_argument("--trajectory", required=True, metavar="FILE", help="the GNSS trajectory of the export")
    solve.add_argument("--frames", required=True, metavar="FRAMES.csv", help="frames.csv of the export")
    solve.add_argument("--gcps", required=True, metavar="GCPS.csv",
                       help="control points: id,easting,northing,height or id,lat,lon,height (WGS84)")
    add_points_datum(solve, "--gcp-datum", "control points")
    solve.add_argument("--marks", required=True, metavar="MARKS.csv", help="marks: image,id,u,v (distorted px)")
    solve.add_argument("--camera", metavar="NAME", help="solve only this rig camera (default: every marked one)")
    solve.add_argument("--fix-lever", action="store_true", help="keep the rig's (measured) lever arm")
    solve.add_argument("--crs", metavar="EPSG:xxxx",
                       help="projected CRS (default: the export's, from frames.csv, else the trajectory's UTM zone)")
    solve.add_argument("--gnss-time", choices=("gpst", "utc"),
                       help="time scale of a trajectory file that does not state one")
    solve.add_argument("-o", "--output", required=True, metavar="RIG_SOLVED.json")
    solve.set_defaults(run=run_solve, outputs={"output": "file"})


def run_solve(args) -> int:
    from cli.terminal import report, terminal_progress
    from core.workflows.rig import RigSolveOptions, run_rig_solve

    options = RigSolveOptions(rig=args.rig, trajectory=args.trajectory, frames=args.frames, gcps=args.gcps,
                              marks=args.marks, output=args.output, gnss_time=args.gnss_time, crs=args.crs,
                              camera=args.camera, fix_lever=args.fix_lever, gcp_datum=args.gcp_datum)
    with terminal_progress() as progress:
        result = run_rig_solve(options, progress)
    report(result)
    return 0
