"""`Solve rig...` from the control-point panel: boresight, lever arm and clock offset of the rig camera from the
marks in exported frames (`core.pose.rig_solve.solve_rig`, as `georig rig solve`), off the GUI thread.

The solved rig is written beside the nominal one (`<name>_solved.json`) and made the project's rig through the
undo stack, so the next export uses it and Edit > Undo goes back to the nominal rig.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from PySide6.QtWidgets import QMessageBox

from app.measure_job import frames_csv_for
from core.errors import GeorigInputError
from core.progress import Progress
from core.project import Project, SetRig


@dataclass(frozen=True)
class RigSolveRequest:
    rig: Path
    trajectory: Path
    gnss_time: str | None
    frames_csv: Path
    gcps: Path
    marks: tuple  # (image, id, u, v)
    camera: str | None


def request_from(project: Project) -> RigSolveRequest:
    cp = project.control_points
    if project.rig is None or project.trajectory.path is None or cp.gcps is None:
        raise GeorigInputError("the rig solve needs the rig file, the trajectory and the GCP file in the project")
    if not cp.marks:
        raise GeorigInputError("no marks: click control points in frames of an export first")
    return RigSolveRequest(project.rig, project.trajectory.path, project.trajectory.gnss_time,
                           frames_csv_for(cp.images), cp.gcps,
                           tuple((m.image, m.point_id, m.u, m.v) for m in cp.marks), project.export.camera or None)


def solve(request: RigSolveRequest, progress: Progress | None = None):
    """Run the rig solve and write the solved rig; returns (result, path of the solved rig)."""
    from core.geo.crs import ProjectedCRS
    from core.pose.gcps import read_gcps
    from core.pose.rig_solve import FRAMES_NEEDED, solve_rig
    from core.records.frames_csv import index_by_image, read_frames_csv
    from core.records.marks import Mark, group_by_image
    from core.rig import Rig
    from core.trajectory.reader import read_trajectory

    rig = Rig.load(request.rig)
    frames = index_by_image(read_frames_csv(request.frames_csv, required=FRAMES_NEEDED))
    marks = group_by_image(Mark(*m) for m in request.marks)
    trajectory = read_trajectory(request.trajectory, gnss_time=request.gnss_time, progress=progress)
    export_crs = sorted({f.crs for f in frames.values() if f.crs})
    crs = ProjectedCRS(export_crs[0]) if len(export_crs) == 1 else ProjectedCRS.for_points(trajectory.lat,
                                                                                           trajectory.lon)
    gcps = read_gcps(request.gcps, crs=crs.name)
    result = solve_rig(rig, trajectory, frames, gcps, marks, crs=crs, camera=request.camera, progress=progress)
    target = request.rig.with_name(request.rig.stem.removesuffix("_solved") + "_solved.json")
    result.rig.save(target)
    return result, target


def result_text(result) -> str:
    lines = []
    for name, s in result.cameras.items():
        b, std = s.boresight_deg, s.std
        lines.append(f"{name}: boresight yaw {b['yaw']:+.3f} pitch {b['pitch']:+.3f} roll {b['roll']:+.3f} deg "
                     f"(1-sigma {std['yaw_deg']:.3f}/{std['pitch_deg']:.3f}/{std['roll_deg']:.3f}); lever arm "
                     f"[{', '.join(f'{v:+.3f}' for v in s.lever_arm_m)}] m; clock offset {s.time_offset_s:+.4f} s "
                     f"(1-sigma {1000 * std['time_offset_s']:.1f} ms); {s.residuals['used']}/{s.residuals['marks']} "
                     f"marks, RMS {s.residuals['rms_px']:.2f} px. {s.verdict}")
    return "\n\n".join(lines)


def start_rig_solve(context) -> None:
    try:
        request = request_from(context.project)
    except GeorigInputError as exc:
        context.show_error("Cannot solve the rig", exc)
        return

    def done(outcome) -> None:
        result, path = outcome
        context.push(SetRig(path))
        box = QMessageBox(QMessageBox.Icon.Information, "Rig solved",
                          f"{result_text(result)}\n\nSaved as {path}; the export now uses it (Edit > Undo goes back "
                          "to the nominal rig).", QMessageBox.StandardButton.Ok, context.dialog_parent)
        box.setObjectName("georig_rig_result")
        box.open()
        context.last_info_dialog = box

    context.jobs.start("Solving the rig", solve, request, key="rig solve", on_done=done)
