"""`Solve rig...` from the control-point panel: boresight, lever arm and clock offset of the rig camera from the
marks in exported frames (`core.workflows.rig.run_rig_solve`, as `georig rig solve`), off the GUI thread.

The solved rig is written beside the nominal one (`<name>_solved.json`); the review dialog shows it beside the rig
in use, and Accept makes it the project's rig through the undo stack (the next export uses it, Edit > Undo goes
back), Keep leaves the rig in use as it is.
"""
from __future__ import annotations

from pathlib import Path

from app.jobs.measure_job import frames_csv_for
from core.errors import GeorigInputError
from core.project import Project, SetRig
from core.workflows.rig import RigSolveOptions, RigSolveResult, run_rig_solve


def request_from(project: Project, fix_lever: bool = False) -> RigSolveOptions:
    """The rig solve's options from the project (the solved rig goes beside the nominal one); `fix_lever` keeps
    the rig's lever arm."""
    cp = project.control_points
    if project.rig is None or project.trajectory.path is None or cp.gcps is None:
        raise GeorigInputError("the rig solve needs the rig file, the trajectory and the GCP file in the project")
    if not any(m.point_id not in cp.check_ids for m in cp.marks):
        raise GeorigInputError("no marks of control points (check points are not used): click control points in "
                               "frames of an export first")
    target = _solved_rig_path(project.rig, [project.rig, project.trajectory.path, frames_csv_for(cp.images),
                                            cp.gcps])
    control_marks = tuple(m for m in cp.marks if m.point_id not in cp.check_ids)
    return RigSolveOptions(rig=project.rig, trajectory=project.trajectory.path, frames=frames_csv_for(cp.images),
                           gcps=cp.gcps, marks=control_marks, output=target,
                           gnss_time=project.trajectory.gnss_time, camera=project.export.camera or None,
                           gcp_datum=cp.gcp_datum or None, fix_lever=fix_lever)


def _solved_rig_path(rig: Path, inputs: list[Path]) -> Path:
    """`<rig>_solved.json` beside the rig (`_solved_2.json`, ... when that name is one of the inputs: re-solving a
    solved rig never replaces it), checked writable before the solve starts."""
    from core.fileio.guards import Output, check_outputs

    stem = rig.stem.removesuffix("_solved")
    for number in range(1, 100):
        target = rig.with_name(f"{stem}_solved{'' if number == 1 else f'_{number}'}.json")
        try:
            check_outputs(inputs, [Output(target, label="the solved rig")])
        except GeorigInputError:
            continue
        return target
    check_outputs(inputs, [Output(rig.with_name(f"{stem}_solved.json"), label="the solved rig")])  # says why
    raise GeorigInputError("no free name for the solved rig", rig)


def result_text(result: RigSolveResult) -> str:
    """The solve's lines, in the app's words (the core's verdict names the CLI's option)."""
    return "\n\n".join(result.camera_lines).replace("with --fix-lever", "with 'fix lever arm' beside Solve rig...")


def start_rig_solve(context, fix_lever: bool = False) -> None:
    try:
        request = request_from(context.project, fix_lever)
    except GeorigInputError as exc:
        context.show_error("Cannot solve the rig", exc)
        return

    def done(result: RigSolveResult) -> None:
        from app.panels.qt_rig_editor import QtRigSolveReview
        from core.rig import Rig

        path = result.output
        review = QtRigSolveReview(Rig.load(request.rig), Rig.load(path), result.solution, result_text(result),
                                  context.dialog_parent)
        review.accepted.connect(lambda: context.push(SetRig(path)))
        review.rejected.connect(lambda: context.status.emit(f"kept the rig in use; the solved one is in {path}"))
        context.last_info_dialog = review
        review.open()

    context.jobs.start("Solving the rig", run_rig_solve, request, key="rig solve", on_done=done)
