"""`Solve rig...` from the control-point panel: boresight, lever arm and clock offset of the rig camera from the
marks in exported frames (`core.workflows.rig.run_rig_solve`, as `georig rig solve`), off the GUI thread.

The solved rig is written beside the nominal one (`<name>_solved.json`) and made the project's rig through the
undo stack, so the next export uses it and Edit > Undo goes back to the nominal rig.
"""
from __future__ import annotations

from PySide6.QtWidgets import QMessageBox

from app.measure_job import frames_csv_for
from core.errors import GeorigInputError
from core.project import Project, SetRig
from core.workflows.rig import RigSolveOptions, RigSolveResult, run_rig_solve


def request_from(project: Project) -> RigSolveOptions:
    """The rig solve's options from the project (the solved rig goes beside the nominal one)."""
    cp = project.control_points
    if project.rig is None or project.trajectory.path is None or cp.gcps is None:
        raise GeorigInputError("the rig solve needs the rig file, the trajectory and the GCP file in the project")
    if not cp.marks:
        raise GeorigInputError("no marks: click control points in frames of an export first")
    target = project.rig.with_name(project.rig.stem.removesuffix("_solved") + "_solved.json")
    return RigSolveOptions(rig=project.rig, trajectory=project.trajectory.path, frames=frames_csv_for(cp.images),
                           gcps=cp.gcps, marks=tuple(cp.marks), output=target,
                           gnss_time=project.trajectory.gnss_time, camera=project.export.camera or None)


def result_text(result: RigSolveResult) -> str:
    return "\n\n".join(result.camera_lines)


def start_rig_solve(context) -> None:
    try:
        request = request_from(context.project)
    except GeorigInputError as exc:
        context.show_error("Cannot solve the rig", exc)
        return

    def done(result: RigSolveResult) -> None:
        path = result.output
        context.push(SetRig(path))
        box = QMessageBox(QMessageBox.Icon.Information, "Rig solved",
                          f"{result_text(result)}\n\nSaved as {path}; the export now uses it (Edit > Undo goes back "
                          "to the nominal rig).", QMessageBox.StandardButton.Ok, context.dialog_parent)
        box.setObjectName("georig_rig_result")
        box.open()
        context.last_info_dialog = box

    context.jobs.start("Solving the rig", run_rig_solve, request, key="rig solve", on_done=done)
