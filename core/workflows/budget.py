"""`budget`: the error budget per clip and along the route (the paper's Table 2) from the project's own data."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from core.progress import CancelToken, Progress
from core.workflows.base import WorkflowResult, progress_for


@dataclass(frozen=True)
class BudgetOptions:
    rig: Path
    trajectory: Path
    video: tuple                          # the clips
    camera: str | None = None             # rig camera of the clips (default: the rig's first)
    calib: Path | None = None             # default: the rig camera's
    readout_ms: float | None = None       # rolling-shutter readout time
    poses: Path | None = None             # PnP poses for the PnP term
    accuracy: Path | None = None          # a georig accuracy report to compare with
    gnss_time: str | None = None
    time_source: str = "mtime"
    tz: str | None = None
    clock_sigma_s: float | None = None
    lever_sigma_m: float | None = None
    boresight_sigma_deg: float | None = None
    range_m: tuple = (5.0, 20.0)
    output: Path | None = None            # report folder


@dataclass
class BudgetResult(WorkflowResult):
    budget: object = None                 # `core.accuracy.budget.Budget`


def _std(camera, key):
    """The rig camera's solved 1-sigma `key` (`extra.std`), NaN when it has none."""
    std = camera.extra.get("std")
    if isinstance(std, dict) and std.get(key) is not None:
        return float(std[key])
    return float("nan")


def run_budget(options: BudgetOptions, progress: Progress | None = None,
               cancel: CancelToken | None = None) -> BudgetResult:
    import math

    import numpy as np

    from core.accuracy.budget import BudgetInputs, ClipSpan, compute_budget
    from core.accuracy.budget_report import write_budget
    from core.accuracy.report import ACCURACY_SCHEMA
    from core.camera.model import CALIBRATION_FORMAT, CALIBRATION_SCHEMA, CALIBRATION_VERSION, CameraModel
    from core.errors import GeorigInputError
    from core.fileio import read_json
    from core.rig import Rig
    from core.timing.frame_times import ClipClock
    from core.trajectory_input import read_trajectory
    from core.video.reader import probe

    progress = progress_for(progress, cancel)
    near, far = options.range_m
    if not 0 < near <= far:
        raise GeorigInputError(f"--range-m needs 0 < NEAR <= FAR, not {near} {far}")
    if options.readout_ms is not None and options.readout_ms < 0:
        raise GeorigInputError("--readout-ms must not be negative")
    rig = Rig.load(options.rig)
    camera = rig.camera(options.camera) if options.camera else rig.cameras[0]
    inputs = BudgetInputs(camera=camera.name, range_m=(near, far),
                          readout_s=options.readout_ms / 1000.0 if options.readout_ms is not None else math.nan)
    lever = np.array([_std(camera, k) for k in ("lever_x_m", "lever_y_m", "lever_z_m")])
    if not np.all(np.isfinite(lever)) and options.lever_sigma_m is not None:
        lever, inputs.lever_source = np.full(3, options.lever_sigma_m), "given"
    inputs.lever_sigma_m = lever
    bore = np.array([_std(camera, k) for k in ("yaw_deg", "pitch_deg", "roll_deg")])
    if not np.all(np.isfinite(bore)) and options.boresight_sigma_deg is not None:
        bore, inputs.boresight_source = np.full(3, options.boresight_sigma_deg), "given"
    inputs.boresight_sigma_deg = bore
    clock = _std(camera, "time_offset_s")
    if math.isfinite(clock):
        inputs.clock_sigma_s, inputs.clock_source = clock, "rig solve"
    elif options.clock_sigma_s is not None:
        inputs.clock_sigma_s, inputs.clock_source = options.clock_sigma_s, "given"
    else:
        inputs.clock_source = "frame interval only (clock offset 1-sigma unknown)"
    calib_path = options.calib or camera.calibration
    model = None
    if calib_path:
        model = CameraModel.load(calib_path)
        rmse = read_json(calib_path, CALIBRATION_FORMAT, CALIBRATION_VERSION, CALIBRATION_SCHEMA).get("rmse_px")
        inputs.calibration_rmse_px = math.nan if rmse is None else float(rmse)
    if options.poses:
        from core.pose.poses_io import read_poses

        images = read_poses(options.poses)["images"]
        std = [img.get("std") or {} for img in images]
        inputs.pnp_centre_sigma_m = np.array([math.sqrt(sum(float(s.get(k, math.nan)) ** 2 for k in
                                                            ("E_m", "N_m", "H_m"))) for s in std])
        inputs.pnp_angle_sigma_deg = np.array([math.sqrt(sum(float(s.get(k, math.nan)) ** 2 for k in
                                                             ("omega_deg", "phi_deg", "kappa_deg"))) for s in std])
        keep = np.isfinite(inputs.pnp_centre_sigma_m) & np.isfinite(inputs.pnp_angle_sigma_deg)
        inputs.pnp_centre_sigma_m = inputs.pnp_centre_sigma_m[keep]
        inputs.pnp_angle_sigma_deg = inputs.pnp_angle_sigma_deg[keep]
    trajectory = read_trajectory(options.trajectory, gnss_time=options.gnss_time, progress=progress)
    clips = []
    progress.start(len(options.video), "probing clips")
    for path in options.video:
        info = probe(path)
        if model is not None:  # the same check as the export's: another aspect ratio is refused
            scaled = model.for_image_size(info.width, info.height, path)
            inputs.focal_px = float(np.sqrt(scaled.fx * scaled.fy))
        timing = ClipClock(options.time_source, options.tz).timing(info)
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
    if options.accuracy:
        report = read_json(options.accuracy, "georig-accuracy", 1, ACCURACY_SCHEMA)
        try:
            budget.observed = {"rmse_3d": float(report["stats"]["3D"]["rmse"]),
                               "range_3d": [float(v) for v in report["range_3d"]], "n": int(report["n"])}
        except (KeyError, TypeError, ValueError) as exc:
            raise GeorigInputError(f"not a georig accuracy report ({exc})", options.accuracy) from None
    if not budget.clips:
        raise GeorigInputError("no clip overlaps the trajectory in time: check the time source and the clock",
                               options.video[0])
    lines = []
    for clip in budget.clips:
        low, high = clip.combined
        lines.append(f"{clip.clip.name}: combined {100 * low:.1f}-{100 * high:.1f} cm (" + ", ".join(
            f"{t.name.lower()} {100 * t.low_m:.1f}-{100 * t.high_m:.1f}" for t in clip.terms if t.available) + ")")
    where = ""
    if options.output:
        where = f" -> {write_budget(budget, options.output)['html']}"
    lows = [c.combined[0] for c in budget.clips]
    highs = [c.combined[1] for c in budget.clips]
    observed = (f"; check points 3D RMSE {100 * budget.observed['rmse_3d']:.1f} cm" if budget.observed else "")
    line = (f"budget: {len(budget.clips)} clip(s), combined 1-sigma {100 * min(lows):.1f}-{100 * max(highs):.1f} cm"
            f"{observed}{where}")
    return BudgetResult(lines=lines, summary=line, warnings=list(progress.warnings), budget=budget)
