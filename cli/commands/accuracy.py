"""`georig accuracy --measured POINTS.csv --truth CHECKPOINTS.csv [-o REPORT_DIR]`: check-point assessment.

`georig accuracy --gcps GCPS.csv --marks MARKS.csv --calib CALIB.json [--crs EPSG:xxxx] [-o REPORT_DIR]`: the same
for the GCPs of a PnP, each measured from poses solved without it (leave-one-out).

`georig accuracy --rig RIG.json --trajectory FILE --frames FRAMES.csv --gcps GCPS.csv --marks MARKS.csv [--crs]
[--camera NAME] [--fix-lever] [-o REPORT_DIR]`: the same for the rig solve (each GCP through a rig solved
without it)."""
from __future__ import annotations


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "accuracy", help="compare measured points with check points: RMSE, NSSDA 95 %%, NEES, plot and report")
    parser.add_argument("--measured", metavar="POINTS.csv", help="points.csv from georig measure")
    parser.add_argument("--truth", metavar="CHECKPOINTS.csv",
                        help="id,easting,northing,height (CRS of the points) or id,lat,lon,height; optional "
                             "sigma_h, sigma_v columns (m)")
    parser.add_argument("--gcps", metavar="GCPS.csv", help="leave-one-out mode: the PnP's control points")
    parser.add_argument("--marks", metavar="MARKS.csv", help="leave-one-out mode: the marks of the control points")
    parser.add_argument("--calib", metavar="CALIB.json", help="PnP leave-one-out: the camera calibration")
    parser.add_argument("--rig", metavar="RIG.json", help="rig leave-one-out: the rig to solve")
    parser.add_argument("--trajectory", metavar="FILE", help="rig leave-one-out: the GNSS trajectory")
    parser.add_argument("--frames", metavar="FRAMES.csv", help="rig leave-one-out: the export's frames.csv")
    parser.add_argument("--camera", metavar="NAME", help="rig leave-one-out: solve only this camera")
    parser.add_argument("--fix-lever", action="store_true", help="rig leave-one-out: keep the rig's lever arm")
    parser.add_argument("--gnss-time", choices=("gpst", "utc"), help="time scale of a trajectory that does not say")
    parser.add_argument("--mark-sigma-px", type=float,
                        help="leave-one-out mode: mark noise (default: the PnP's a-posteriori noise)")
    parser.add_argument("--crs", metavar="EPSG:xxxx", help="CRS of the points if POINTS.csv does not say")
    parser.add_argument("-o", "--output", metavar="REPORT_DIR",
                        help="write accuracy.json, report.md, report.html and residuals.png here")
    parser.set_defaults(run=run)


def run(args) -> int:
    from cli.terminal import summary
    from core.accuracy import assess, read_checkpoints_csv, write_report
    from core.errors import GeorigInputError
    from core.measure import read_points_csv

    if args.gcps and args.rig:
        if not (args.marks and args.trajectory and args.frames):
            raise GeorigInputError("the rig leave-one-out needs --rig, --trajectory, --frames, --gcps and --marks")
        from cli.terminal import terminal_progress
        from core.accuracy.leave_one_out import rig_leave_one_out
        from core.pose.gcps import read_gcps
        from core.records.marks import group_by_image, read_marks
        from core.rig import Rig
        from core.trajectory import read_trajectory

        gcps = read_gcps(args.gcps, crs=args.crs)
        with terminal_progress() as progress:
            trajectory = read_trajectory(args.trajectory, gnss_time=args.gnss_time, progress=progress)
            points, truth = rig_leave_one_out(Rig.load(args.rig), trajectory, args.frames, gcps,
                                              group_by_image(read_marks(args.marks)), args.crs, args.camera, args.fix_lever,
                                              args.mark_sigma_px, progress)
        result, mode = assess(points, truth), " (rig leave-one-out)"
    elif args.gcps:
        if not (args.marks and args.calib):
            raise GeorigInputError("leave-one-out needs --gcps, --marks and --calib")
        from cli.terminal import terminal_progress
        from core.accuracy.leave_one_out import pnp_leave_one_out
        from core.camera import CameraModel
        from core.pose.gcps import read_gcps
        from core.records.marks import group_by_image, read_marks

        gcps = read_gcps(args.gcps, crs=args.crs)
        with terminal_progress() as progress:
            points, truth = pnp_leave_one_out(CameraModel.load(args.calib), gcps.points, group_by_image(read_marks(args.marks)),
                                              gcps.crs, args.mark_sigma_px, progress)
        result, mode = assess(points, truth), " (PnP leave-one-out)"
    else:
        if not (args.measured and args.truth):
            raise GeorigInputError("give --measured POINTS.csv and --truth CHECKPOINTS.csv (or --gcps, --marks and "
                                   "--calib for the PnP leave-one-out)")
        points = read_points_csv(args.measured)
        names = {p.crs for p in points if p.crs}
        if len(names) > 1:
            raise GeorigInputError(f"points in several CRSs ({', '.join(sorted(names))})", args.measured)
        crs = args.crs or (names.pop() if names else None)
        if crs is None:
            raise GeorigInputError("POINTS.csv names no CRS: give --crs", args.measured)
        result, mode = assess(points, read_checkpoints_csv(args.truth, crs)), ""
    for line in result.statements():
        print(line)
    s = result.stats
    print(f"RMSE E {s['E'].rmse:.3f}  N {s['N'].rmse:.3f}  U {s['U'].rmse:.3f}  2D {s['2D'].rmse:.3f}  "
          f"3D {s['3D'].rmse:.3f} m; 3D range {result.range_3d[0]:.3f} - {result.range_3d[1]:.3f} m")
    if result.nees.n:
        print(f"NEES mean {result.nees.mean:.2f} over {result.nees.n} points (95 % interval "
              f"{result.nees.interval[0]:.2f}-{result.nees.interval[1]:.2f}): {result.nees.verdict}")
    where = ""
    if args.output:
        paths = write_report(result, args.output, title=f"GCP accuracy{mode}" if mode else "Check-point accuracy")
        where = f" -> {paths['html']}"
    summary(f"accuracy{mode}: {result.n} check point(s), horizontal 95 % {result.horizontal_95:.3f} m, vertical 95 % "
            f"{result.vertical_95:.3f} m, NEES {result.nees.verdict}{where}")
    return 0
