"""`export`: clips, a trajectory and a rig -> geotagged JPEGs, frames.csv and the SfM sidecars.

The work is `core.export.engine.export_frames`: it plans every clip first (probe, times, poses: no decoding),
then runs one unit per clip x camera, `core.export.worker.export_clip(job, progress)`. That unit is a pure
function of its `ClipJob` (plain picklable data: the video path, the camera, the output folder, the planned
`FrameRecord`s, JPEG quality, EXIF make/model/lens, the undistortion model): it decodes the clip once, writes the
planned JPEGs (each atomically) and returns a `ClipOutcome` (written records, skipped frames, warnings); it reads
no trajectory and no global state, so it can run in another process or on a cluster node. The sidecars are
written from the outcomes once every unit is done. With `scheduler`, the same units run as Dask tasks
(`core.export.distributed`), byte for byte the same output; `resume` keeps the clips the output folder's
manifest lists as complete.
"""
from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from core.numbers import signed
from core.progress import CancelToken, Progress
from core.workflows.base import WorkflowResult, progress_for


@dataclass(frozen=True)
class ExportOptions:
    sources: tuple                  # video files or folders (TeslaCam names are matched to rig cameras), or
                                    # folders of JPEG stills
    trajectory: Path
    rig: Path
    output: Path
    gnss_time: str | None = None
    min_quality: str | None = None  # drop trajectory epochs worse than this (fix, float, ...)
    camera: str | None = None       # export only this rig camera
    fps: float = 5.0
    crs: str | None = None          # projected CRS (None: the trajectory's UTM zone)
    time_source: str = "auto"       # clip clock (`core.timing.frame_times.ClipClock`): auto = the clip's own
                                    # telemetry GPS clock (GPMF, CAMM) where it has one, else mtime
    tz: str | None = None
    start: str | None = None
    end: str | None = None
    time_offset_s: float | str = 0.0  # seconds, or "auto" (estimated per clip)
    interp: str = "spline"
    max_gap_s: float = 1.0
    quality: int = 95
    undistort: bool = False
    overwrite: bool = False
    vertical_datum: str = "egm96"   # heights in EXIF and the sidecars (core.geo.geoid: egm96, egm2008, ellipsoid)
    xmp_angles: bool = False        # also yaw/pitch/roll in the XMP and geo.txt (OpenSfM / ODM misread them)
    boresight_from_telemetry: bool = False  # camera angles from each clip's own orientation (no known boresight)
    resume: bool = False            # keep the clips the output's manifest lists as complete (hashes checked)
    scheduler: str | None = None    # None: in this process; "local" or "tcp://HOST:PORT": on Dask
    workers: int | None = None      # worker processes of scheduler "local" (None: one per core)
    still_interval_s: float | None = None  # folders of stills timed by hand (manual): seconds between images


@dataclass
class ExportWorkflowResult(WorkflowResult):
    export: object = None           # `core.export.engine.ExportResult`


def parse_time_offset(text) -> float | str:
    """`--time-offset`: seconds, or 'auto'."""
    from core.checks import check_finite
    from core.errors import GeorigInputError

    if isinstance(text, (int, float)):
        return check_finite(float(text), "--time-offset")
    if str(text).strip().lower() == "auto":
        return "auto"
    try:
        value = float(text)
    except ValueError:
        raise GeorigInputError(f"--time-offset must be seconds or 'auto', not {text!r}") from None
    return check_finite(value, "--time-offset")


def clip_line(clip, run=None) -> str | None:
    """One exported clip: frames, clock, sync budget and expected accuracy, and where and how long its task
    ran on a cluster (`run`: a `core.export.distributed.ClipRun`); None without a budget or a run."""
    budget = clip.sync_budget
    if not budget and run is None:
        return None
    line = f"{clip.video} ({clip.camera}): {clip.frames_written} frames"
    if budget:
        line += (f", start {clip.time_source} offset {signed(clip.time_offset_s, 3)} s ({clip.offset_method}); sync "
                 f"budget: {budget['time_sigma_s'] * 1000:.0f} ms at {budget['speed_mps']:.1f} m/s -> "
                 f"{budget['position_sigma_m'] * 100:.1f} cm; expected horizontal 1-sigma "
                 f"{clip.expected_sigma_h_m * 100:.1f} cm")
    if run is not None:
        line += f"; {run.seconds:.1f} s on {run.worker}"
    return line


@contextmanager
def _runner(options: ExportOptions, on_cluster):
    """None (in this process), or a Dask runner for `options.scheduler`, closed after; `on_cluster(text)` hears
    the scheduler, its workers and the dashboard's address once connected."""
    if options.scheduler is None:
        yield None
        return
    from core.export.distributed import open_runner

    with open_runner(options.scheduler, options.workers) as runner:
        if on_cluster is not None:
            on_cluster(runner.describe())
        yield runner


def run_export(options: ExportOptions, progress: Progress | None = None, cancel: CancelToken | None = None,
               on_cluster: Callable[[str], None] | None = None) -> ExportWorkflowResult:
    """Refuse a non-empty output early, read the rig and the trajectory, export (in this process, or on the
    Dask scheduler of `options.scheduler`: `core.export.distributed`). Clips that failed alone on a cluster
    are in `result.export.failed`."""
    from core.errors import GeorigInputError
    from core.export.engine import export_frames
    from core.fileio import prepare_output_dir
    from core.geo.geoid import vertical_datum
    from core.rig import Rig
    from core.trajectory_input import read_trajectory

    progress = progress_for(progress, cancel)
    vertical_datum(options.vertical_datum)  # an unknown or uninstalled datum is refused before any reading
    if options.workers is not None and (options.scheduler != "local" or options.workers < 1):
        raise GeorigInputError(f"--workers {options.workers}: give a positive number, with --scheduler local "
                               "(a tcp:// scheduler has the workers its machines started)")
    if Path(options.output).exists() and not options.resume:
        prepare_output_dir(options.output, options.overwrite)  # refuse early, before reading anything
    rig = Rig.load(options.rig)
    trajectory = read_trajectory(options.trajectory, gnss_time=options.gnss_time, min_quality=options.min_quality,
                                 progress=progress)
    with _runner(options, on_cluster) as runner:
        result = export_frames([str(s) for s in options.sources], trajectory, rig, options.output,
                               fps=options.fps, crs=options.crs, camera=options.camera,
                               time_source=options.time_source, tz=options.tz, time_offset_s=options.time_offset_s,
                               start=options.start, end=options.end, quality=options.quality,
                               undistort=options.undistort, overwrite=options.overwrite, interp=options.interp,
                               max_gap_s=options.max_gap_s, vertical=options.vertical_datum,
                               xmp_angles=options.xmp_angles,
                               boresight_from_telemetry=options.boresight_from_telemetry, resume=options.resume,
                               runner=runner, progress=progress, still_interval_s=options.still_interval_s)
    runs = runner.runs if runner is not None else {}
    lines = [line for clip in result.clips if (line := clip_line(clip, runs.get((clip.path, clip.camera))))]
    lines.append(f"import guide: {result.import_guide}")
    return ExportWorkflowResult(lines=lines, summary=result.summary(), warnings=list(result.warnings),
                                export=result)
