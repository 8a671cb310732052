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


def _std(camera, key):
    std = camera.extra.get("std")
    if isinstance(std, dict) and std.get(key) is not None:
        return float(std[key])
    return float("nan")


def run(args) -> int:
    import math

    import numpy as np

    from cli.terminal import summary, terminal_progress
    from core.accuracy.budget import BudgetInputs, ClipSpan, compute_budget
    from core.accuracy.budget_report import write_budget
    from core.accuracy.report import ACCURACY_SCHEMA
    from core.camera.model import CALIBRATION_FORMAT, CALIBRATION_SCHEMA, CALIBRATION_VERSION, CameraModel
    from core.errors import GeorigInputError
    from core.fileio import read_json
    from core.rig import Rig
    from core.timing.frame_times import clip_start_utc
    from core.trajectory import read_trajectory
    from core.video.reader import probe

    near, far = args.range_m
    if not 0 < near <= far:
        raise GeorigInputError(f"--range-m needs 0 < NEAR <= FAR, not {near} {far}")
    if args.readout_ms is not None and args.readout_ms < 0:
        raise GeorigInputError("--readout-ms must not be negative")
    rig = Rig.load(args.rig)
    camera = rig.camera(args.camera) if args.camera else rig.cameras[0]
    inputs = BudgetInputs(camera=camera.name, range_m=(near, far),
                          readout_s=args.readout_ms / 1000.0 if args.readout_ms is not None else math.nan)
    lever = np.array([_std(camera, k) for k in ("lever_x_m", "lever_y_m", "lever_z_m")])
    if not np.all(np.isfinite(lever)) and args.lever_sigma_m is not None:
        lever, inputs.lever_source = np.full(3, args.lever_sigma_m), "given"
    inputs.lever_sigma_m = lever
    bore = np.array([_std(camera, k) for k in ("yaw_deg", "pitch_deg", "roll_deg")])
    if not np.all(np.isfinite(bore)) and args.boresight_sigma_deg is not None:
        bore, inputs.boresight_source = np.full(3, args.boresight_sigma_deg), "given"
    inputs.boresight_sigma_deg = bore
    clock = _std(camera, "time_offset_s")
    if math.isfinite(clock):
        inputs.clock_sigma_s, inputs.clock_source = clock, "rig solve"
    elif args.clock_sigma_s is not None:
        inputs.clock_sigma_s, inputs.clock_source = args.clock_sigma_s, "given"
    else:
        inputs.clock_source = "frame interval only (clock offset 1-sigma unknown)"
    calib_path = args.calib or camera.calibration
    model = None
    if calib_path:
        model = CameraModel.load(calib_path)
        rmse = read_json(calib_path, CALIBRATION_FORMAT, CALIBRATION_VERSION, CALIBRATION_SCHEMA).get("rmse_px")
        inputs.calibration_rmse_px = math.nan if rmse is None else float(rmse)
    if args.poses:
        from core.pose.poses_io import read_poses

        images = read_poses(args.poses)["images"]
        std = [img.get("std") or {} for img in images]
        inputs.pnp_centre_sigma_m = np.array([math.sqrt(sum(float(s.get(k, math.nan)) ** 2 for k in
                                                            ("E_m", "N_m", "H_m"))) for s in std])
        inputs.pnp_angle_sigma_deg = np.array([math.sqrt(sum(float(s.get(k, math.nan)) ** 2 for k in
                                                             ("omega_deg", "phi_deg", "kappa_deg"))) for s in std])
        keep = np.isfinite(inputs.pnp_centre_sigma_m) & np.isfinite(inputs.pnp_angle_sigma_deg)
        inputs.pnp_centre_sigma_m = inputs.pnp_centre_sigma_m[keep]
        inputs.pnp_angle_sigma_deg = inputs.pnp_angle_sigma_deg[keep]
    with terminal_progress() as progress:
        trajectory = read_trajectory(args.trajectory, gnss_time=args.gnss_time, progress=progress)
        clips = []
        progress.start(len(args.video), "probing clips")
        for path in args.video:
            info = probe(path)
            if model is not None:  # the same check as the export's: another aspect ratio is refused
                scaled = model.for_image_size(info.width, info.height, path)
                inputs.focal_px = float(np.sqrt(scaled.fx * scaled.fy))
            timing = clip_start_utc(info, source=args.time_source, tz=args.tz)
            for warning in timing.warnings:
                progress.warn(f"{path}: {warning}")
            start = timing.start_utc + camera.time_offset_s
            intervals = np.diff(np.asarray(info.frame_times_s, dtype=np.float64))
            interval = float(np.median(intervals)) if intervals.size else info.duration_s  # one frame: its own
            clips.append(ClipSpan(str(path), start + float(info.frame_times_s[0]) if info.frame_count else start,
                                  start + info.duration_s, interval))
            progress.advance()
        budget = compute_budget(trajectory, clips, inputs)
        for warning in budget.warnings:
            progress.warn(warning)
    if args.accuracy:
        report = read_json(args.accuracy, "georig-accuracy", 1, ACCURACY_SCHEMA)
        try:
            budget.observed = {"rmse_3d": float(report["stats"]["3D"]["rmse"]),
                               "range_3d": [float(v) for v in report["range_3d"]], "n": int(report["n"])}
        except (KeyError, TypeError, ValueError) as exc:
            raise GeorigInputError(f"not a georig accuracy report ({exc})", args.accuracy) from None
    if not budget.clips:
        raise GeorigInputError("no clip overlaps the trajectory in time: check the time source and the clock",
                               args.video[0])
    for clip in budget.clips:
        low, high = clip.combined
        print(f"{clip.clip.name}: combined {100 * low:.1f}-{100 * high:.1f} cm (" + ", ".join(
            f"{t.name.lower()} {100 * t.low_m:.1f}-{100 * t.high_m:.1f}" for t in clip.terms if t.available) + ")")
    where = ""
    if args.output:
        where = f" -> {write_budget(budget, args.output)['html']}"
    lows = [c.combined[0] for c in budget.clips]
    highs = [c.combined[1] for c in budget.clips]
    observed = (f"; check points 3D RMSE {100 * budget.observed['rmse_3d']:.1f} cm" if budget.observed else "")
    summary(f"budget: {len(budget.clips)} clip(s), combined 1-sigma {100 * min(lows):.1f}-{100 * max(highs):.1f} cm"
            f"{observed}{where}")
    return 0
