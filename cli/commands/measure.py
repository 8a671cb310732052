"""`georig measure --frames FRAMES.csv --calib CALIB.json --marks MARKS.csv [--plane-height H | --ground-points CSV]
-o POINTS.csv`: world points from marks in georeferenced frames, with their covariance."""
from __future__ import annotations


def register(subparsers) -> None:
    from core.measure.errors import (DEFAULT_GNSS_CORRELATION_S, DEFAULT_SIGMA_ATTITUDE_DEG, DEFAULT_SIGMA_MARK_PX,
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
    parser.set_defaults(run=run)


def _cameras(specs: list[str]):
    from core.camera import CameraModel
    from core.errors import GeorigInputError

    if len(specs) == 1 and "=" not in specs[0]:
        return CameraModel.load(specs[0])
    cameras = {}
    for spec in specs:
        name, sep, path = spec.partition("=")
        if not sep or not name or not path:
            raise GeorigInputError(f"--calib {spec!r}: with several calibrations write CAMERA=CALIB.json")
        cameras[name] = CameraModel.load(path)
    return cameras


def run(args) -> int:
    import numpy as np

    from cli.terminal import summary, terminal_progress
    from core.accuracy.checkpoints import read_checkpoints_csv
    from core.errors import GeorigInputError
    from core.measure import ErrorModel, measure_points, read_frame_table, read_marks_csv, write_points_csv
    from core.measure.errors import DEFAULT_SIGMA_MARK_PX, CameraCommonErrors, camera_errors_from_rig
    from core.measure.measure import DEFAULT_MIN_ANGLE_DEG
    from core.rig import Rig

    for name in ("attitude_sigma_deg", "time_sigma_s", "gnss_correlation_s", "lever_sigma_m",
                 "boresight_sigma_deg", "plane_sigma"):
        if getattr(args, name) < 0:
            raise GeorigInputError(f"--{name.replace('_', '-')} must not be negative")
    frames = read_frame_table(args.frames)
    marks = read_marks_csv(args.marks)
    cameras = _cameras(args.calib)
    if args.rig:
        common = camera_errors_from_rig(Rig.load(args.rig), args.lever_sigma_m, args.boresight_sigma_deg)
    else:
        common = {name: CameraCommonErrors(np.full(3, args.lever_sigma_m), np.full(3, args.boresight_sigma_deg))
                  for name in {f.camera for f in frames.frames}}
    if args.mark_sigma_px is not None and not args.mark_sigma_px > 0:
        raise GeorigInputError("--mark-sigma-px must be positive")
    model = ErrorModel(sigma_mark_px=args.mark_sigma_px if args.mark_sigma_px is not None else DEFAULT_SIGMA_MARK_PX,
                       sigma_attitude_deg=args.attitude_sigma_deg, sigma_time_s=args.time_sigma_s,
                       gnss_correlation_s=args.gnss_correlation_s, common_clock=args.common_clock, cameras=common)
    ground = None
    if args.ground_points:
        ground = np.array([p.X for p in read_checkpoints_csv(args.ground_points, frames.crs).values()])
    with terminal_progress() as progress:
        points = measure_points(marks, frames, cameras, model, plane_height_m=args.plane_height,
                                plane_sigma_m=args.plane_sigma, ground_points=ground, ground_sigma_m=args.plane_sigma,
                                min_angle_deg=DEFAULT_MIN_ANGLE_DEG if args.min_angle_deg is None else args.min_angle_deg,
                                marks_path=args.marks, progress=progress,
                                estimate_mark_noise=args.mark_sigma_px is None)
    write_points_csv(args.output, points)
    counts = {}
    for p in points:
        counts[p.status] = counts.get(p.status, 0) + 1
    rejected = sum(len(p.rejected_images) for p in points)
    done = [p for p in points if p.has_position]
    median_sigma = float(np.median([np.sqrt(np.trace(p.cov)) for p in done])) if done else float("nan")
    states = ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
    dof = sum(p.dof for p in done if p.method == "rays")
    if dof > 0:
        # A-posteriori variance factor of the ray fits: near 1 when the mark and per-frame sigmas fit the data
        # (errors common to all rays of a point, like a clock offset, do not show here).
        factor = sum(p.chi2 for p in done if p.method == "rays") / dof
        print(f"ray consistency: chi2/dof = {factor:.2f} over {dof} degrees of freedom (1 = the stated mark and "
              f"pose sigmas fit the marks)")
    from_file = [name for name, values in (("sigma_attitude_deg", [f.sigma_attitude_deg for f in frames.frames]),
                                           ("sigma_time_s", [f.sigma_time_s for f in frames.frames]))
                 if np.all(np.isfinite(values))]
    given = f"; from frames.csv: {', '.join(from_file)}" if from_file else ""
    assumed = points[0].assumptions if points else model.describe()
    summary(f"measure: {len(points)} point(s) ({states}), {rejected} mark(s) rejected, median 3D 1-sigma "
            f"{100 * median_sigma:.1f} cm; model {assumed}{given} -> {args.output}")
    return 0
