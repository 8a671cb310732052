"""Planning one clip of an export (the first unit of work): probe it, time it, pose its frames.

A clip of stills (a folder of JPEGs) is read by `core.export.stills.read_stills` instead of probed, and then
planned as any clip.

`plan_one_clip` is a pure function of its arguments (the clip, its options, the trajectory interpolator), with
warnings sent to the `Progress` it is given: `core.export.engine` runs it in process, a cluster worker runs it
with the interpolator scattered once per worker (`core.export.distributed`).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.camera import CameraModel
from core.errors import GeorigInputError
from core.export.clips import Clip
from core.export.plan import ClipPlan, plan_clip
from core.export.stills import read_stills
from core.geo.geoid import EGM96, VerticalDatum
from core.georef.interpolate import TrajectoryInterpolator
from core.numbers import signed
from core.progress import Progress
from core.timing.frame_times import ClipClock, frame_times_utc
from core.trajectory.model import Trajectory
from core.video.reader import probe

AUTO = "auto"


def _estimate_offset(info, frame_times: np.ndarray, trajectory: Trajectory, progress: Progress):
    """`--time-offset auto`: from the clip's own GNSS (GPMF, CAMM) or a Tesla clip's SEI
    (`core.telemetry.sync.estimate_video_offset`), imported only when asked for."""
    try:
        from core.telemetry.sync import estimate_video_offset
    except ImportError as exc:
        raise GeorigInputError(f"--time-offset auto is not available in this build ({exc}); "
                               "give the offset in seconds") from None
    return estimate_video_offset(info, frame_times, trajectory, progress)


def _camera_with_telemetry_boresight(clip: Clip, start_utc: float, trajectory: Trajectory, progress: Progress):
    """The clip's rig camera with the boresight its own orientation gives (`--boresight-from-telemetry`)."""
    from core.telemetry.attitude import boresight_from_telemetry

    boresight, report = boresight_from_telemetry(clip.path, start_utc, trajectory)
    progress.warn(f"{clip.path.name}: boresight from the camera's own orientation: " + ", ".join(
        f"{k} {signed(v, 2)} deg (+-{report.boresight_scatter_deg[k]:.2f})" for k, v in boresight.items())
        + f" (the rig's {clip.camera.name!r} boresight is not used)")
    return dataclasses.replace(clip.camera, boresight_deg=boresight)


@dataclass(frozen=True)
class PlanOptions:
    """The options that every clip of an export is planned with (picklable: sent to cluster workers)."""

    outdir: Path
    fps: float
    clock: ClipClock             # how the clips are timed (source, zone, a manual start or end)
    window_utc: tuple            # (start, end) UTC seconds or None: the exported span
    quality: int
    undistort: bool
    datum: VerticalDatum = EGM96  # the exported heights' datum (core.geo.geoid)
    include_angles: bool = False  # yaw/pitch/roll in the XMP too (--xmp-angles)
    boresight_from_telemetry: bool = False  # each clip's camera angles from its own orientation
    still_interval_s: float | None = None   # seconds between stills timed by hand (`core.export.stills`)


@dataclass(frozen=True)
class ClipRequest:
    """One clip to plan: the clip, its clock offset (seconds or 'auto') and its camera's calibration (or None)."""

    clip: Clip
    time_offset_s: float | str
    camera_model: CameraModel | None


@dataclass
class PlannedClip:
    plan: ClipPlan
    offset_method: str
    offset_sigma_s: float
    offset_verdict: str


def clip_frames(path: Path, clock: ClipClock, still_interval_s: float | None = None, warn=None, probe=probe):
    """(VideoInfo, ClipTiming, StillsSequence or None) of one clip: a video probed (no decoding; `probe`, the
    app passes its cached one) and timed by `clock`, or a folder of stills read (`core.export.stills.read_stills`;
    `warn(text)` hears what it left out). What the export plans from, and what the app shows of a clip."""
    if Path(path).is_dir():
        stills = read_stills(Path(path), clock, still_interval_s, warn)
        return stills.info, stills.timing, stills
    info = probe(path)
    return info, clock.timing(info), None


def plan_one_clip(request: ClipRequest, options: PlanOptions, interpolator: TrajectoryInterpolator,
                  progress: Progress) -> PlannedClip:
    """Probe one clip (no decoding), time it, estimate its offset if asked, plan its frames: a pure function of
    its arguments (warnings go to `progress`), so a cluster worker can run it."""
    clip, offset = request.clip, request.time_offset_s
    info, timing, stills = clip_frames(clip.path, options.clock, options.still_interval_s, progress.warn)
    if stills is not None:
        for option, given in (("--time-offset auto", offset == AUTO), ("--undistort", options.undistort),
                              ("--boresight-from-telemetry", options.boresight_from_telemetry)):
            if given:
                raise GeorigInputError(f"{option} is for videos; still images are copied as they are and carry "
                                       "no telemetry", clip.path)
    method, offset_sigma, verdict = "given", timing.clock_sigma_s, "given"
    if offset == AUTO:
        estimate = _estimate_offset(info, frame_times_utc(info, timing, clip.camera.time_offset_s),
                                    interpolator.trajectory, progress)
        offset, offset_sigma, method = float(estimate.time_offset_s), float(estimate.sigma_s), estimate.method
        verdict = estimate.verdict
        if estimate.verdict != "constrained":
            progress.warn(f"{clip.path.name}: --time-offset auto is {estimate.verdict} here "
                          f"({signed(offset, 3)} s +/- {offset_sigma:.3f} s, {method}); check the frame times")
    model = request.camera_model
    if model is not None and tuple(model.image_size) != (info.width, info.height):
        model = model.for_image_size(info.width, info.height, clip.path)
        progress.warn(f"{clip.path.name}: calibration of {clip.camera.name!r} scaled to {info.width}x"
                      f"{info.height}")
    rig_camera = clip.camera
    if options.boresight_from_telemetry:
        clip_start = timing.start_utc + clip.camera.time_offset_s + float(offset)
        rig_camera = _camera_with_telemetry_boresight(clip, clip_start, interpolator.trajectory, progress)
    plan = plan_clip(info, rig_camera, timing, float(offset), interpolator, options.outdir, options.fps,
                     options.window_utc, options.quality, options.undistort, model, offset_sigma,
                     datum=options.datum, include_angles=options.include_angles, every_frame=stills is not None)
    if stills is not None:
        plan = stills.finish_plan(plan, rig_camera.name)
    for warning in plan.warnings:
        progress.warn(warning)
    return PlannedClip(plan, method, float(offset_sigma), verdict)


