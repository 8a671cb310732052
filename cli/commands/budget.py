"""`georig budget --rig RIG.json --trajectory FILE --video VIDEO... [--calib ...] [--readout-ms] [-o DIR]`:
the error budget (the paper's Table 2) from the project's own data."""
from __future__ import annotations


def register(subparsers) -> None:
    parser = subparsers.add_parser("budget", help="error budget per clip and along the route (the paper's Table 2)")
    parser.add_argument("--rig", required=True, metavar="RIG.json", help="the rig (a solved one carries 1-sigma)")
    parser.add_argument("--trajectory", required=True, metavar="FILE", help="GNSS trajectory (.pos, NMEA, GPX, CSV)")
    parser.add_argument("--video", required=True, nargs="+", metavar="VIDEO", help="the clips")
    parser.add_argument("--camera", metavar="NAME", help="rig camera of the clips (default: the rig's only/first)")
    parser.add_argument("--calib", metavar="CALIB.json", help="calibration (default: the rig camera's)")
    parser.add_argument("--readout-ms", type=float, metavar="MS", help="rolling-shutter readout time")
    parser.add_argument("--poses", metavar="POSES.json", help="PnP poses (georig pnp) for the PnP term")
    parser.add_argument("--accuracy", metavar="accuracy.json", help="a georig accuracy report to compare with")
    parser.add_argument("--gnss-time", choices=("gpst", "utc"), help="time scale of a trajectory that does not say")
    parser.add_argument("--time-source", default="mtime", choices=("mtime", "filename", "container"),
                        help="where each clip's start comes from (default mtime, the paper's Eq. 5)")
    parser.add_argument("--tz", help="time zone of TeslaCam file names (with --time-source filename)")
    parser.add_argument("--clock-sigma-s", type=float, help="1-sigma of a clip's clock offset where the rig has none")
    parser.add_argument("--lever-sigma-m", type=float, help="lever-arm 1-sigma per axis where the rig has none")
    parser.add_argument("--boresight-sigma-deg", type=float, help="boresight 1-sigma per angle where the rig has none")
    parser.add_argument("--range-m", type=float, nargs=2, default=(5.0, 20.0), metavar=("NEAR", "FAR"),
                        help="object ranges for the angular terms (default 5 20)")
    parser.add_argument("-o", "--output", metavar="DIR", help="write budget.json/.md/.html and budget_route.csv")
    parser.set_defaults(run=run, outputs={"output": ("folder", "core.accuracy.budget_report:BUDGET_FILES")}, ranges={
        "readout_ms": "not_negative", "clock_sigma_s": "not_negative", "lever_sigma_m": "not_negative",
        "boresight_sigma_deg": "not_negative", "range_m": "positive"})


def run(args) -> int:
    from cli.terminal import report, terminal_progress
    from core.workflows.budget import BudgetOptions, run_budget

    options = BudgetOptions(
        rig=args.rig, trajectory=args.trajectory, video=tuple(args.video), camera=args.camera, calib=args.calib,
        readout_ms=args.readout_ms, poses=args.poses, accuracy=args.accuracy, gnss_time=args.gnss_time,
        time_source=args.time_source, tz=args.tz, clock_sigma_s=args.clock_sigma_s, lever_sigma_m=args.lever_sigma_m,
        boresight_sigma_deg=args.boresight_sigma_deg, range_m=tuple(args.range_m), output=args.output)
    with terminal_progress() as progress:
        result = run_budget(options, progress)
    report(result)
    return 0
