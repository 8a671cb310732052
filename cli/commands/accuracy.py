"""`georig accuracy --measured POINTS.csv --truth CHECKPOINTS.csv [-o REPORT_DIR]`: check-point assessment.

`georig accuracy --gcps GCPS.csv --marks MARKS.csv --calib CALIB.json [--crs EPSG:xxxx] [-o REPORT_DIR]`: the same
for the GCPs of a PnP, each measured from poses solved without it (leave-one-out).

`georig accuracy --rig RIG.json --trajectory FILE --frames FRAMES.csv --gcps GCPS.csv --marks MARKS.csv [--crs]
[--camera NAME] [--fix-lever] [-o REPORT_DIR]`: the same for the rig solve (each GCP through a rig solved
without it)."""
from __future__ import annotations

from cli.arguments import add_points_datum


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "accuracy", help="compare measured points with check points: RMSE, NSSDA 95 %%, NEES, plot and report")
    parser.add_argument("--measured", metavar="POINTS.csv", help="points.csv from georig measure")
    parser.add_argument("--truth", metavar="CHECKPOINTS.csv",
                        help="id,easting,northing,height (CRS of the points) or id,lat,lon,height; optional "
                             "sigma_h, sigma_v columns (m)")
    add_points_datum(parser, "--truth-datum", "check points")
    parser.add_argument("--gcps", metavar="GCPS.csv", help="leave-one-out mode: the PnP's control points")
    add_points_datum(parser, "--gcp-datum", "control points")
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
    parser.set_defaults(run=run, outputs={"output": ("folder", "core.accuracy.report:REPORT_FILES")},
                        ranges={"mark_sigma_px": "positive"})


def run(args) -> int:
    from cli.terminal import report, terminal_progress
    from core.workflows.accuracy import AccuracyOptions, run_accuracy

    options = AccuracyOptions(
        measured=args.measured, truth=args.truth, gcps=args.gcps, marks=args.marks, calib=args.calib, rig=args.rig,
        trajectory=args.trajectory, frames=args.frames, camera=args.camera, fix_lever=args.fix_lever,
        gnss_time=args.gnss_time, mark_sigma_px=args.mark_sigma_px, crs=args.crs, output=args.output,
        truth_datum=args.truth_datum, gcp_datum=args.gcp_datum)
    with terminal_progress() as progress:
        result = run_accuracy(options, progress)
    report(result)
    return 0
