"""`georig measure --frames FRAMES.csv --calib CALIB.json --marks MARKS.csv [--plane-height H | --ground-points CSV]
-o POINTS.csv`: world points from marks in georeferenced frames, with their covariance."""
from __future__ import annotations


def register(subparsers) -> None:
    from core.measure.defaults import (DEFAULT_GNSS_CORRELATION_S, DEFAULT_SIGMA_ATTITUDE_DEG, DEFAULT_SIGMA_MARK_PX,
                                     DEFAULT_SIGMA_TIME_S)

    parser = subparsers.add_parser(
        "measure", help="measure points marked in exported frames (ray intersection, or one ray to a plane)")
    parser.add_argument("--frames", required=True, metavar="FRAMES.csv", help="frames.csv written by export")
    parser.add_argument("--calib", required=True, action="append", metavar="[CAMERA=]CALIB.json",
                        help="camera calibration; repeat as NAME=FILE for frames of several rig cameras")
    parser.add_argument("--marks", required=True, metavar="MARKS.csv", help="marks: image,id,u,v (distorted px)")
    plane = parser.add_mutually_exclusive_group()
    plane.add_argument("--plane-height", type=float, metavar="H",
                       help="points marked once: intersect their ray with the horizontal plane h = H (m, ellipsoidal)")
    plane.add_argument("--ground-points", metavar="CSV",
                       help="points marked once: intersect with a plane fitted to the nearest of these known points "
                            "(id,easting,northing,height or id,lat,lon,height)")
    parser.add_argument("--plane-sigma", type=float, default=0.0, metavar="M",
                        help="1-sigma of the plane height or of the ground points (m, default 0)")
    parser.add_argument("--rig", metavar="RIG.json",
                        help="a solved rig: its cameras' lever-arm, boresight and clock 1-sigma (extra.std)")
    parser.add_argument("--mark-sigma-px", type=float,
                        help="1-sigma of a mark, pixels (default: estimated from the consistency of the rays, or "
                             f"{DEFAULT_SIGMA_MARK_PX:g} with too few of them)")
    parser.add_argument("--attitude-sigma-deg", type=float, default=DEFAULT_SIGMA_ATTITUDE_DEG,
                        help="1-sigma of each camera axis where frames.csv has no sigma_attitude_deg "
                             f"(default {DEFAULT_SIGMA_ATTITUDE_DEG:g})")
    parser.add_argument("--time-sigma-s", type=float, default=DEFAULT_SIGMA_TIME_S,
                        help="1-sigma of a frame's time (of a video's clock offset with --common-clock) where "
                             f"frames.csv has no sigma_time_s (default {DEFAULT_SIGMA_TIME_S:g})")
    parser.add_argument("--gnss-correlation-s", type=float, default=DEFAULT_GNSS_CORRELATION_S,
                        help="correlation time of the frames' GNSS errors (s; default "
                             f"{DEFAULT_GNSS_CORRELATION_S:g}: independent; about 30 for PPK/RTK drift)")
    parser.add_argument("--common-clock", action="store_true",
                        help="sigma_time_s is one clock offset per video (a file-time sync), not per frame")
    parser.add_argument("--lever-sigma-m", type=float, default=0.0,
                        help="lever-arm 1-sigma per axis where the rig gives none (m, default 0)")
    parser.add_argument("--boresight-sigma-deg", type=float, default=0.0,
                        help="boresight 1-sigma per angle where the rig gives none (deg, default 0)")
    parser.add_argument("--min-angle-deg", type=float, default=None,
                        help="flag points whose rays span less than this (default 5)")
    parser.add_argument("-o", "--output", required=True, metavar="POINTS.csv")
    parser.set_defaults(run=run, outputs={"output": "file"}, ranges={
        "plane_sigma": "not_negative", "attitude_sigma_deg": "not_negative", "time_sigma_s": "not_negative",
        "gnss_correlation_s": "not_negative", "lever_sigma_m": "not_negative", "boresight_sigma_deg": "not_negative",
        "mark_sigma_px": "positive", "min_angle_deg": (0, 90)})


def run(args) -> int:
    from cli.terminal import report, terminal_progress
    from core.workflows.measure import MeasureOptions, run_measure

    options = MeasureOptions(
        frames=args.frames, calib=tuple(args.calib), marks=args.marks, output=args.output,
        plane_height=args.plane_height, ground_points=args.ground_points, plane_sigma=args.plane_sigma, rig=args.rig,
        mark_sigma_px=args.mark_sigma_px, attitude_sigma_deg=args.attitude_sigma_deg,
        time_sigma_s=args.time_sigma_s, gnss_correlation_s=args.gnss_correlation_s, common_clock=args.common_clock,
        lever_sigma_m=args.lever_sigma_m, boresight_sigma_deg=args.boresight_sigma_deg,
        min_angle_deg=args.min_angle_deg)
    with terminal_progress() as progress:
        result = run_measure(options, progress)
    report(result)
    return 0
