"""`export_frames`: from clips, a trajectory and a rig to geotagged JPEGs and their sidecars.

Order of work, so that bad input costs nothing: refuse a non-empty output folder (unless `overwrite`), find the
clips and their cameras, probe each clip (no decoding) and plan its frames (time, pose, validity:
`core.export.planning.plan_one_clip`); a trajectory that covers none of the frames is an error before any JPEG.
Then each clip is decoded once by `core.export.worker.export_clip` (the unit of work) into the staging folder
and recorded in its manifest, and `frames.csv`, `geo.txt`, the Pix4D and Metashape CSVs and `export.json` are
written from the frames actually written, in clip order. Both per-clip steps are pure functions of their
arguments; a `ClipRunner` runs them, in this process or on a cluster (`core.export.runner`,
`core.export.distributed`). An interrupted export keeps its staging folder when some clips are complete, so
that `resume` continues it (`core.export.manifest`); the output folder is untouched until the end.
"""
from __future__ import annotations

import dataclasses
import errno
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.errors import GeorigInputError, GeorigOutputError, describe_os_error
from core.export.clips import Clip, discover_clips
from core.export.import_guide import IMPORT_GUIDE, GuideFacts, write_import_guide
from core.export.manifest import (MANIFEST_DIR, ExportManifest, clip_key, has_complete_clips,
                                  remove_clip_temporaries)
from core.export.plan import ClipPlan, SkippedFrame
from core.export.planning import ClipRequest, PlannedClip, PlanOptions
from core.export.runner import ClipFailure, ClipRunner, InProcessRunner
from core.export.sfm_handoff import ExportedCamera, sfm_camera_id, write_sfm_handoff
from core.records.frames_csv import FrameRecord
from core.export.sidecars import write_sidecars
from core.export.worker import ClipOutcome
from core.fileio import atomic_write_json, prepare_output_dir, remove_temporaries
from core.fileio.guards import FOLDER, Output, check_outputs
from core.fileio.staging import StagedFolder, find_staging
from core.geo.crs import ProjectedCRS
from core.geo.geoid import DEFAULT_VERTICAL_DATUM, vertical_datum
from core.georef.interpolate import DEFAULT_METHOD, TrajectoryInterpolator
from core.progress import Progress, ensure_progress
from core.rig import Rig
from core.timing.utc import iso_utc_ms
from core.timing.frame_times import ClipClock
from core.trajectory.model import Trajectory

EXPORT_FORMAT = "georig-export"
EXPORT_VERSION = 1


@dataclass
class ClipReport:
    video: str
    camera: str
    time_source: str
    start_utc: float
    time_offset_s: float
    offset_method: str
    frames_planned: int
    frames_written: int
    frames_skipped: int
    expected_sigma_h_m: float
    sync_budget: dict
    warnings: list[str]
    offset_sigma_s: float = float("nan")   # 1-sigma of the clip clock (time source granularity, or the estimate's)
    offset_verdict: str = "given"          # "given", or core.sync's verdict for --time-offset auto
    other_starts_utc: dict[str, float] = field(default_factory=dict)  # the start by other time sources (telemetry)
    path: str = ""                         # the video's full path (export.json keeps its name only)

    def as_dict(self) -> dict:
        out = dict(self.__dict__)
        del out["path"]
        out["start_utc_iso"] = iso_utc_ms(self.start_utc)
        out["other_starts_utc_iso"] = {name: iso_utc_ms(t) for name, t in self.other_starts_utc.items()}
        return out


@dataclass
class ExportResult:
    outdir: Path
    crs: str
    written: list[FrameRecord]
    skipped: list[SkippedFrame]
    clips: list[ClipReport]
    files: list[Path]
    warnings: list[str] = field(default_factory=list)
    vertical_datum: str = ""             # the exported heights' datum, as the sidecars state it
    import_guide: Path | None = None     # IMPORT.md of this export
    failed: list[ClipFailure] = field(default_factory=list)   # clips that failed alone (cluster runs)

    @property
    def frames_written(self) -> int:
        return len(self.written)

    def summary(self) -> str:
        sigma = [c.expected_sigma_h_m for c in self.clips if np.isfinite(c.expected_sigma_h_m)]
        budget = f", expected horizontal 1-sigma {max(sigma) * 100:.1f} cm" if sigma else ""
        failed = f"; {len(self.failed)} clip(s) FAILED" if self.failed else ""
        return (f"exported {len(self.written)} frames from {len(self.clips)} clip(s) to {self.outdir} "
                f"({len(self.skipped)} skipped{budget}){failed}")


def _offset_for(clip: Clip, time_offset_s) -> float | str:
    """The offset for a clip: a number, 'auto', or from a dict keyed by path, file name or camera name."""
    if isinstance(time_offset_s, dict):
        for key in (str(clip.path), clip.path.name, clip.camera.name):
            if key in time_offset_s:
                return time_offset_s[key]
        return 0.0
    return time_offset_s


def _out_of_space(outdir: Path, stage: StagedFolder, planned: int, done: int) -> GeorigOutputError:
    """The full-disk error: what the run wrote before it stopped, and the space the whole export needs."""
    wrote = stage.bytes_written()
    needed = wrote * planned / done if done else wrote
    try:
        free = shutil.disk_usage(stage.path).free
    except OSError:
        free = 0
    return GeorigOutputError(
        f"no space left on the device after {done} of {planned} frames: the export needs about "
        f"{_megabytes(needed)} ({_megabytes(free)} free); nothing was written, the folder is as it was",
        outdir, errno=errno.ENOSPC)


def _megabytes(n_bytes: float) -> str:
    if n_bytes < 1e6:
        return f"{n_bytes / 1e3:.0f} kB"
    return f"{n_bytes / 1e6:.1f} MB" if n_bytes < 1e9 else f"{n_bytes / 1e9:.2f} GB"


def _exported_cameras(plans: list[ClipPlan]) -> dict[str, ExportedCamera]:
    """The calibrated cameras of an export, by rig camera name, as their JPEGs describe them."""
    cameras = {}
    for plan in plans:
        job = plan.job
        if job.lens is not None and job.image_model is not None and job.records:
            cameras.setdefault(job.camera, ExportedCamera(job.make, job.model, job.image_size, job.lens,
                                                          job.image_model))
    return cameras


def _wkt(crs: str) -> str:
    """The CRS as WKT1 (what Metashape's CoordinateSystem reads), e.g. 'EPSG:32617+5773' as a COMPD_CS."""
    import pyproj

    return pyproj.CRS.from_user_input(crs).to_wkt("WKT1_GDAL")


def _make_names_unique(plans: list[ClipPlan]) -> None:
    """Clips with the same file name in different folders: prefix the later ones' images with their clip number."""
    seen: set[str] = set()
    for number, plan in enumerate(plans):
        names = {r.image for r in plan.job.records}
        if names & seen:
            plan.job.records = [dataclasses.replace(r, image=f"clip{number + 1:03d}_{r.image}")
                                for r in plan.job.records]
            names = {r.image for r in plan.job.records}
        seen |= names


def _check_overlap(plans: list[ClipPlan], trajectory: Trajectory) -> None:
    if any(plan.job.records for plan in plans):
        return
    t0, t1 = trajectory.span
    first = plans[0]
    reasons = sorted({s.reason for p in plans for s in p.skipped}) or ["no frame in the requested window"]
    raise GeorigInputError(
        f"no frame can be georeferenced ({'; '.join(reasons)}): the trajectory covers {iso_utc_ms(t0)} to "
        f"{iso_utc_ms(t1)}, {first.job.video.name} runs {iso_utc_ms(first.span_utc[0])} to "
        f"{iso_utc_ms(first.span_utc[1])} (time source {first.timing.source}); check --time-source, --tz and "
        "--time-offset", trajectory.source)


def _camera_models(clips: list[Clip], undistort: bool, rig: Rig, progress: Progress) -> dict:
    """Each camera's calibration (None without one: warned once), by camera name."""
    models: dict[str, object] = {}
    for clip in clips:
        if clip.camera.name in models:
            continue
        models[clip.camera.name] = clip.camera.camera_model() if clip.camera.calibration else None
        if models[clip.camera.name] is None:
            progress.warn(f"rig camera {clip.camera.name!r} has no calibration: no focal length in EXIF")
            if undistort:
                raise GeorigInputError(f"--undistort needs a calibration for rig camera {clip.camera.name!r}",
                                       rig.path)
    return models


def _clip_report(planned: PlannedClip, outcome: ClipOutcome) -> ClipReport:
    plan = planned.plan
    clip_skipped = plan.skipped + outcome.skipped
    return ClipReport(
        path=str(plan.job.video), video=plan.job.video.name, camera=plan.job.camera,
        time_source=plan.timing.source, start_utc=plan.timing.start_utc, time_offset_s=plan.time_offset_s,
        offset_method=planned.offset_method, frames_planned=len(plan.job.records) + len(plan.skipped),
        frames_written=len(outcome.written), frames_skipped=len(clip_skipped),
        expected_sigma_h_m=plan.expected_sigma_h_m, sync_budget=plan.budget.as_dict() if plan.budget else {},
        warnings=plan.warnings + outcome.warnings, offset_sigma_s=planned.offset_sigma_s,
        offset_verdict=planned.offset_verdict, other_starts_utc=dict(plan.timing.others))


def _prepare_output(outdir: Path, overwrite: bool, resume: bool, create: bool = True) -> None:
    """Refuse a non-empty folder unless --overwrite, or --resume of an export (its manifest, or an interrupted
    run's staging folder beside it)."""
    if (resume and outdir.is_dir() and any(outdir.iterdir()) and not ExportManifest(outdir).exists()
            and not find_staging(outdir)):
        raise GeorigInputError(f"nothing to resume: no {MANIFEST_DIR}/ of an earlier export in this folder "
                               "(use --overwrite to write into it)", outdir)
    prepare_output_dir(outdir, overwrite or resume, create=create)


def export_frames(sources, trajectory: Trajectory, rig: Rig, outdir, fps: float = 5.0, crs: str | None = None,
                  camera: str | None = None, time_source: str = "auto", tz=None, time_offset_s=0.0,
                  start=None, end=None, quality: int = 95, undistort: bool = False, overwrite: bool = False,
                  interp: str = DEFAULT_METHOD, max_gap_s: float = 1.0, boresight_from_telemetry: bool = False,
                  progress: Progress | None = None, vertical: str = DEFAULT_VERTICAL_DATUM,
                  xmp_angles: bool = False, resume: bool = False, runner: ClipRunner | None = None,
                  still_interval_s: float | None = None) -> ExportResult:
    """Export the frames of `sources` (videos, folders of them, or folders of JPEG stills) at `fps` as
    geotagged JPEGs into `outdir`. Stills are timed by their EXIF, or by `start`/`end` and `still_interval_s`
    with `time_source` manual, and copied without re-encoding (`core.export.stills`).

    `time_source` auto (a clip's telemetry GPS clock, else mtime), mtime (paper Eq. 5), filename (TeslaCam, needs
    `tz`), container, telemetry or manual; with manual,
    `start` or `end` (ISO 8601) is the clip's start or end, otherwise `start`/`end` limit the exported span.
    `time_offset_s`: seconds added to the frame times: a number, a dict per clip path/file name/camera, or
    'auto' (estimated per clip by `core.sync.offset`). Frames outside the trajectory or in its gaps are skipped
    and reported. `vertical`: the datum of the exported heights (core.geo.geoid: egm96, egm2008, ellipsoid).
    `xmp_angles`: also write yaw/pitch/roll into the XMP and geo.txt, where OpenSfM and ODM misread them.
    `boresight_from_telemetry`: each clip's camera angles from its own orientation against the
    trajectory (`core.telemetry.attitude.boresight_from_telemetry`), for a rig without a known boresight.

    `runner` plans and exports the clips: in this process, in order, stopping at the first error (the default,
    `InProcessRunner`), or on a Dask cluster (`core.export.distributed.DaskRunner`: a clip that fails is
    reported in `ExportResult.failed` and the others complete). The JPEGs and sidecars are the same bytes
    either way. `resume`: continue an interrupted export (its staging folder) or redo an export in place;
    clips that the manifest lists as complete, with matching hashes, are not redone (`core.export.manifest`).
    """
    progress = ensure_progress(progress)
    runner = runner if runner is not None else InProcessRunner()
    outdir = Path(outdir)
    inputs = [*(Path(s) for s in ([sources] if isinstance(sources, (str, Path)) else sources)), rig.path,
              trajectory.source, *(c.calibration for c in rig.cameras)]
    check_outputs([p for p in inputs if p is not None], [Output(outdir, FOLDER, "the output folder")])
    if outdir.exists():
        _prepare_output(outdir, overwrite, resume)  # refuses a non-empty folder before anything else happens
    if not 1 <= int(quality) <= 100:
        raise GeorigInputError(f"JPEG quality must be 1..100, not {quality}")
    if fps <= 0:
        raise GeorigInputError(f"--fps must be positive, not {fps}")
    datum = vertical_datum(vertical)
    discovery_warnings: list[str] = []
    clips = discover_clips(sources, rig, camera, discovery_warnings)
    for text in discovery_warnings:
        progress.warn(text)
    projected = ProjectedCRS.for_points(trajectory.lat, trajectory.lon, crs)
    interpolator = TrajectoryInterpolator(trajectory, projected, method=interp, max_gap_s=max_gap_s)
    clock = ClipClock(time_source, tz, start, end)
    if clock.manual and len(clips) > 1:
        raise GeorigInputError(f"--time-source manual times one clip; {len(clips)} were given (export them one by "
                               "one, or use mtime / filename)")
    options = PlanOptions(outdir=outdir, fps=fps, clock=clock, window_utc=clock.window_utc(),
                          quality=int(quality), undistort=undistort, datum=datum, include_angles=xmp_angles,
                          boresight_from_telemetry=boresight_from_telemetry, still_interval_s=still_interval_s)
    models = _camera_models(clips, undistort, rig, progress)
    requests = [ClipRequest(clip, _offset_for(clip, time_offset_s), models[clip.camera.name]) for clip in clips]
    progress.start(len(clips), "planning")
    failed: list[ClipFailure] = []
    planned: list[PlannedClip] = []
    for result in runner.plan(requests, options, interpolator, progress):
        (failed if isinstance(result, ClipFailure) else planned).append(result)
    if not planned:
        raise GeorigInputError(failed[0].message)
    plans = [p.plan for p in planned]
    _check_overlap(plans, trajectory)
    _make_names_unique(plans)
    _prepare_output(outdir, overwrite, resume, create=False)
    earlier_jpegs = ({p.name for p in outdir.iterdir() if p.suffix.lower() in (".jpg", ".jpeg")}
                     if outdir.is_dir() else set())
    for plan in plans:
        if not plan.job.records and plan.skipped:
            progress.warn(f"{plan.job.video.name}: no frame inside the trajectory; clip skipped")
        elif plan.skipped:
            progress.warn(f"{plan.job.video.name}: {len(plan.skipped)} of "
                          f"{len(plan.skipped) + len(plan.job.records)} frames skipped "
                          f"({'; '.join(sorted({s.reason for s in plan.skipped}))})")
    written: list[FrameRecord] = []
    skipped: list[SkippedFrame] = []
    reports: list[ClipReport] = []
    done_before = ExportManifest(outdir)  # --resume of an export in place: its complete clips stay where they are
    # Everything is written into a staging folder beside `outdir` and moved into place at the end: a failure, a
    # full disk, a cancel or a signal leaves `outdir` exactly as it was. An interrupted run keeps the staging
    # folder when it holds complete clips (its manifest), for `resume`; any other run removes it.
    with StagedFolder(outdir, resume=resume, keep_when_interrupted=has_complete_clips) as stage:
        jobs = [dataclasses.replace(plan.job, outdir=stage.path) for plan in plans]
        manifest = ExportManifest(stage.path)
        keys = [clip_key(job) for job in jobs]
        outcomes: dict[int, ClipOutcome] = {}
        if resume:
            remove_clip_temporaries(stage.path, {r.image for job in jobs for r in job.records})
            for index, (plan, job, key) in enumerate(zip(plans, jobs, keys)):
                earlier = manifest.completed(key, job) or done_before.completed(key, plan.job)
                if earlier is not None:
                    outcomes[index] = earlier
            if outcomes:
                progress.warn(f"{outdir}: {len(outcomes)} of {len(plans)} clips are complete (manifest and hashes "
                              "match); exporting the others")

        def on_clip_done(index: int, outcome: ClipOutcome | ClipFailure) -> None:
            if isinstance(outcome, ClipFailure):
                failed.append(outcome)
                return
            if outcome.skipped:
                progress.warn(f"{jobs[index].video.name}: {len(outcome.skipped)} planned frames not decoded "
                              f"({outcome.skipped[0].reason}); the frames before them were exported")
            outcomes[index] = outcome
            manifest.record(keys[index], jobs[index], outcome)

        todo = [index for index in range(len(plans)) if index not in outcomes]
        planned_frames = sum(len(plans[i].job.records) for i in todo)
        progress.start(planned_frames, "exporting")
        try:
            runner.export([(index, jobs[index]) for index in todo], progress, on_clip_done)
            for index, item in enumerate(planned):
                if index in outcomes:
                    written.extend(outcomes[index].written)
                    skipped.extend(item.plan.skipped + outcomes[index].skipped)
                    reports.append(_clip_report(item, outcomes[index]))
            compound = projected.name if datum.is_ellipsoidal else f"{projected.name}+{datum.epsg.split(':')[1]}"
            cameras = _exported_cameras(plans)
            staged = write_sidecars(stage.path, written, projected.name, datum, _wkt(compound), xmp_angles)
            staged += write_sfm_handoff(stage.path, written, list(cameras.values()))
            staged.append(write_import_guide(stage.path, GuideFacts(
                crs=projected.name, crs_compound=compound, datum=datum, records=written,
                camera_ids={name: sfm_camera_id(camera) for name, camera in cameras.items()},
                include_angles=xmp_angles)))
            document = {
                "format": EXPORT_FORMAT, "version": EXPORT_VERSION, "crs": projected.name, "fps": fps,
                "vertical_datum": {"name": datum.name, "label": datum.label, "epsg": datum.epsg,
                                   "crs_compound": compound},
                "xmp_angles": bool(xmp_angles), "interpolation": interp, "frames_written": len(written),
                "clips": [r.as_dict() for r in reports],
                "skipped": [s.__dict__ for s in skipped]}
            if failed:
                document["failed"] = [f.as_dict() for f in failed]
            staged.append(atomic_write_json(stage.path / "export.json", document))
        except (GeorigOutputError, OSError) as exc:  # named after the output folder, not the staging one
            if exc.errno == errno.ENOSPC:
                raise _out_of_space(outdir, stage, planned_frames, progress.done) from None
            message = exc.message if isinstance(exc, GeorigOutputError) else f"cannot write: {describe_os_error(exc)}"
            raise GeorigOutputError(message, outdir, errno=exc.errno) from None
        stale = earlier_jpegs - {r.image for r in written}
        # `.name.xxxx.part` files of runs killed before this staging existed (a folder holding only those was
        # accepted without --overwrite): removed with the commit
        remove_temporaries(outdir)
        stage.commit()
    if not failed:
        ExportManifest(outdir).keep_only(set(keys))  # entries of an earlier export into this folder go
    files = [outdir / Path(path).relative_to(stage.path) for path in staged]
    if stale:
        progress.warn(f"{outdir}: {len(stale)} JPEGs from an earlier export are not part of this one (not in "
                      "frames.csv); remove them before importing the folder into SfM software")
    if xmp_angles:
        progress.warn("--xmp-angles: OpenSfM and OpenDroneMap turn the XMP / geo.txt yaw-pitch-roll into a rotation "
                      "40-61 degrees wrong for forward-looking cameras (see IMPORT.md)")
    return ExportResult(outdir=outdir, crs=projected.name, written=written, skipped=skipped, clips=reports,
                        files=files, warnings=list(progress.warnings), vertical_datum=datum.label,
                        import_guide=outdir / IMPORT_GUIDE, failed=failed)
