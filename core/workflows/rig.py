"""`rig solve`: boresight, lever arm and clock offset of each rig camera from marks in exported frames.

The one place for the rules the CLI and the app share: the projected CRS (the user's, else the export's from
frames.csv, else the trajectory's UTM zone), marks grouped by image, and the text of the result.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from core.numbers import signed
from core.progress import CancelToken, Progress
from core.workflows.base import WorkflowResult, progress_for


@dataclass(frozen=True)
class RigSolveOptions:
    rig: Path                       # the nominal rig.json
    trajectory: Path                # the GNSS trajectory the export used
    frames: Path                    # the export's frames.csv
    gcps: Path                      # control points (projected in `crs`, or lat/lon)
    marks: Path | tuple = ()        # a marks CSV, or the marks themselves (`core.records.marks.Mark`s)
    output: Path | None = None      # where the solved rig is written (None: not written)
    gnss_time: str | None = None    # time scale of a trajectory that does not state one
    crs: str | None = None          # projected CRS (None: the export's, else the trajectory's UTM zone)
    camera: str | None = None       # solve only this rig camera
    fix_lever: bool = False         # keep the nominal lever arm
    gcp_datum: str | None = None    # vertical datum of the GCP heights (None: ellipsoidal or the file's column)


@dataclass
class RigSolveResult(WorkflowResult):
    solution: object = None         # `core.pose.rig_solve.RigSolution`
    output: Path | None = None
    camera_lines: list[str] = field(default_factory=list)


def choose_crs(crs: str | None, frames: dict, trajectory):
    """The projected CRS of a rig solve: `crs`, else the export's (one CRS in frames.csv), else the trajectory's
    UTM zone."""
    from core.geo.crs import ProjectedCRS

    if crs:
        return ProjectedCRS(crs)
    export_crs = sorted({f.crs for f in frames.values() if f.crs})
    if len(export_crs) == 1:
        return ProjectedCRS(export_crs[0])
    return ProjectedCRS.for_points(trajectory.lat, trajectory.lon)


def camera_line(name: str, solution, fixed_lever: bool) -> str:
    """One solved camera: boresight, lever arm, clock offset with their 1-sigma, marks used, verdict."""
    b, s = solution.boresight_deg, solution.std
    return (f"{name}: boresight yaw {signed(b['yaw'], 3)} pitch {signed(b['pitch'], 3)} roll {signed(b['roll'], 3)} deg "
            f"(1-sigma {s['yaw_deg']:.3f}/{s['pitch_deg']:.3f}/{s['roll_deg']:.3f}), lever "
            f"[{', '.join(f'{signed(v, 3)}' for v in solution.lever_arm_m)}] m{' (fixed)' if fixed_lever else ''}, "
            f"clock offset {signed(solution.time_offset_s, 4)} s (change {signed(solution.time_offset_change_s * 1000, 1)} ms, "
            f"1-sigma {s['time_offset_s'] * 1000:.1f} ms); {solution.residuals['used']}/"
            f"{solution.residuals['marks']} marks, RMS {solution.residuals['rms_px']:.2f} px; {solution.verdict}")


def run_rig_solve(options: RigSolveOptions, progress: Progress | None = None,
                  cancel: CancelToken | None = None) -> RigSolveResult:
    """Read the inputs, solve (`core.pose.rig_solve.solve_rig`), write the solved rig to `options.output`."""
    from core.pose.gcps import read_gcps
    from core.pose.rig_solve import FRAMES_NEEDED, solve_rig
    from core.records.frames_csv import index_by_image, read_frames_csv
    from core.records.marks import group_by_image, read_marks
    from core.rig import Rig
    from core.trajectory_input import read_trajectory

    progress = progress_for(progress, cancel)
    rig = Rig.load(options.rig)
    if options.camera:
        rig.camera(options.camera)  # an unknown name is an error before any work
    frames = index_by_image(read_frames_csv(options.frames, required=FRAMES_NEEDED))
    marks = group_by_image(read_marks(options.marks) if isinstance(options.marks, (str, Path)) else options.marks)
    trajectory = read_trajectory(options.trajectory, gnss_time=options.gnss_time, progress=progress)
    crs = choose_crs(options.crs, frames, trajectory)
    gcps = read_gcps(options.gcps, crs=crs.name, height_datum=options.gcp_datum)
    solution = solve_rig(rig, trajectory, frames, gcps, marks, crs=crs, camera=options.camera,
                         fix_lever=options.fix_lever, progress=progress, frames_path=options.frames)
    lines = [camera_line(name, s, options.fix_lever) for name, s in solution.cameras.items()]
    states = [f"{name} {'ok' if s.separable else 'NOT SEPARABLE'}" for name, s in solution.cameras.items()]
    if options.output is not None:
        solution.rig.save(options.output)
    where = f" -> {options.output}" if options.output is not None else ""
    return RigSolveResult(lines=lines, summary=f"rig solve: {len(states)} camera(s) solved ({', '.join(states)})"
                          f"{where}", warnings=list(solution.warnings), solution=solution, output=options.output,
                          camera_lines=lines)
