"""`georig rig solve --rig RIG.json --trajectory FILE --frames FRAMES.csv --gcps GCPS.csv --marks MARKS.csv
[--camera NAME] [--fix-lever] [--crs EPSG:xxxx] -o RIG_SOLVED.json`: boresight, lever arm and clock offset of
each rig camera from control points marked in exported frames."""
from __future__ import annotations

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
    solve.add_argument("--marks", required=True, metavar="MARKS.csv", help="marks: image,id,u,v (distorted px)")
    solve.add_argument("--camera", metavar="NAME", help="solve only this rig camera (default: every marked one)")
    solve.add_argument("--fix-lever", action="store_true", help="keep the rig's (measured) lever arm")
    solve.add_argument("--crs", metavar="EPSG:xxxx",
                       help="projected CRS (default: the export's, from frames.csv, else the trajectory's UTM zone)")
    solve.add_argument("--gnss-time", choices=("gpst", "utc"),
                       help="time scale of a trajectory file that does not state one")
    solve.add_argument("-o", "--output", required=True, metavar="RIG_SOLVED.json")
    solve.set_defaults(run=run_solve)


def run_solve(args) -> int:
    from cli.terminal import summary, terminal_progress
    from core.geo.crs import ProjectedCRS
    from core.pose.gcps import read_gcps
    from core.pose.rig_solve import FRAMES_NEEDED, solve_rig
    from core.records.frames_csv import index_by_image, read_frames_csv
    from core.records.marks import group_by_image, read_marks
    from core.rig import Rig
    from core.trajectory.reader import read_trajectory

    rig = Rig.load(args.rig)
    if args.camera:
        rig.camera(args.camera)  # an unknown name is an error before any work
    frames = index_by_image(read_frames_csv(args.frames, required=FRAMES_NEEDED))
    marks = group_by_image(read_marks(args.marks))
    with terminal_progress() as progress:
        trajectory = read_trajectory(args.trajectory, gnss_time=args.gnss_time, progress=progress)
        export_crs = sorted({f.crs for f in frames.values() if f.crs})
        if args.crs:
            crs = ProjectedCRS(args.crs)
        elif len(export_crs) == 1:
            crs = ProjectedCRS(export_crs[0])
        else:
            crs = ProjectedCRS.for_points(trajectory.lat, trajectory.lon)
        gcps = read_gcps(args.gcps, crs=crs.name)
        result = solve_rig(rig, trajectory, frames, gcps, marks, crs=crs, camera=args.camera,
                           fix_lever=args.fix_lever, progress=progress)
    lines = []
    for name, solution in result.cameras.items():
        b, s = solution.boresight_deg, solution.std
        print(f"{name}: boresight yaw {b['yaw']:+.3f} pitch {b['pitch']:+.3f} roll {b['roll']:+.3f} deg "
              f"(1-sigma {s['yaw_deg']:.3f}/{s['pitch_deg']:.3f}/{s['roll_deg']:.3f}), lever "
              f"[{', '.join(f'{v:+.3f}' for v in solution.lever_arm_m)}] m{' (fixed)' if args.fix_lever else ''}, "
              f"clock offset {solution.time_offset_s:+.4f} s (change {solution.time_offset_change_s * 1000:+.1f} ms, "
              f"1-sigma {s['time_offset_s'] * 1000:.1f} ms); {solution.residuals['used']}/"
              f"{solution.residuals['marks']} marks, RMS {solution.residuals['rms_px']:.2f} px; {solution.verdict}")
        lines.append(f"{name} {'ok' if solution.separable else 'NOT SEPARABLE'}")
    result.rig.save(args.output)
    summary(f"rig solve: {len(lines)} camera(s) solved ({', '.join(lines)}) -> {args.output}")
    return 0
