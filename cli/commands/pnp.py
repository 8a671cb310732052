"""`georig pnp --calib CALIB.json --gcps GCPS.csv --marks MARKS.csv [--crs EPSG:xxxx] -o POSES.json`."""
from __future__ import annotations


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "pnp", help="exterior orientation of marked images from surveyed control points (robust PnP)")
    parser.add_argument("--calib", required=True, metavar="CALIB.json", help="camera calibration")
    parser.add_argument("--gcps", required=True, metavar="GCPS.csv",
                        help="control points: id,easting,northing,height or id,lat,lon,height (WGS84)")
    parser.add_argument("--marks", required=True, metavar="MARKS.csv", help="marks: image,id,u,v (distorted px)")
    parser.add_argument("--crs", metavar="EPSG:xxxx",
                        help="projected CRS of the GCPs (default for lat/lon GCPs: their UTM zone)")
    parser.add_argument("--skip-bad", action="store_true",
                        help="skip images that cannot be solved (too few points, degenerate) instead of failing")
    parser.add_argument("-o", "--output", required=True, metavar="POSES.json")
    parser.set_defaults(run=run)


def run(args) -> int:
    import numpy as np

    from cli.terminal import summary, terminal_progress
    from core.camera import CameraModel
    from core.errors import GeorigInputError
    from core.pose.batch import solve_poses
    from core.pose.gcps import read_gcps
    from core.records.marks import group_by_image, read_marks
    from core.pose.poses_io import write_poses

    camera = CameraModel.load(args.calib)
    gcps = read_gcps(args.gcps, crs=args.crs)
    marks = group_by_image(read_marks(args.marks))
    with terminal_progress() as progress:
        if gcps.crs is None:
            progress.warn("no --crs given: the poses are in the coordinates of the GCP file, CRS unknown")
        solution = solve_poses(camera, gcps, marks, progress=progress, skip_bad=args.skip_bad,
                               marks_source=args.marks)
    if not solution.images:
        reasons = "; ".join(f"{r['image']}: {r['reason']}" for r in solution.rejected[:3])
        raise GeorigInputError(f"no image could be solved ({reasons})", args.marks)
    write_poses(args.output, solution, gcps.crs, calibration=str(args.calib))
    n_blunders = sum(len(pose.outliers) for pose in solution.images)
    rmse = float(np.median([pose.rmse_px for pose in solution.images]))
    summary(f"pnp: {len(solution.images)} image(s) solved, {len(solution.rejected)} rejected, "
            f"{n_blunders} blunder(s) flagged, median RMSE {rmse:.2f} px -> {args.output}")
    return 0
