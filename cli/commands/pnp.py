"""`georig pnp --calib CALIB.json --gcps GCPS.csv --marks MARKS.csv [--crs EPSG:xxxx] -o POSES.json`."""
from __future__ import annotations

from cli.arguments import add_points_datum


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "pnp", help="exterior orientation of marked images from surveyed control points (robust PnP)")
    parser.add_argument("--calib", required=True, metavar="CALIB.json", help="camera calibration")
    parser.add_argument("--gcps", required=True, metavar="GCPS.csv",
                        help="control points: id,easting,northing,height or id,lat,lon,height (WGS84)")
    add_points_datum(parser, "--gcp-datum", "control points")
    parser.add_argument("--marks", required=True, metavar="MARKS.csv", help="marks: image,id,u,v (distorted px)")
    parser.add_argument("--crs", metavar="EPSG:xxxx",
                        help="projected CRS of the GCPs (default for lat/lon GCPs: their UTM zone)")
    parser.add_argument("--skip-bad", action="store_true",
                        help="skip images that cannot be solved (too few points, degenerate) instead of failing")
    parser.add_argument("-o", "--output", required=True, metavar="POSES.json")
    parser.set_defaults(run=run, outputs={"output": "file"})


def run(args) -> int:
    from cli.terminal import report, terminal_progress
    from core.workflows.pnp import PnpOptions, run_pnp

    options = PnpOptions(calib=args.calib, gcps=args.gcps, marks=args.marks, output=args.output, crs=args.crs,
                         skip_bad=args.skip_bad, gcp_datum=args.gcp_datum)
    with terminal_progress() as progress:
        result = run_pnp(options, progress)
    report(result)
    return 0
