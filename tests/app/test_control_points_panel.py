"""The control-point panel driven as a user would: the blunder is flagged, a click places a mark and the
residual table updates, a drag moves a mark, Delete removes it, undo brings it back."""
import numpy as np
from PySide6.QtCore import QEvent, QPointF, Qt
from PySide6.QtGui import QMouseEvent
from PySide6.QtWidgets import QApplication, QLabel

from app.panels.qt_control_points_panel import QtMarkItem
from app.widgets.qt_image_view import scene_from_pixel


def _row(panel, gcp_id):
    return next(r for r in panel._gcp_rows() if r["id"] == gcp_id)


def _view_point(panel, u, v):
    return panel.view.mapFromScene(scene_from_pixel(u, v))


def _mark_item(panel, gcp_id):
    return next(i for i in panel.view.scene().items() if isinstance(i, QtMarkItem) and i.mark.point_id == gcp_id)


BLUNDER_PX = (12.0, -9.0)


def _misclick(window, panel):
    """Move one mark of the frame on screen 15 px off (a mis-click), through the undo stack; return its GCP id."""
    from core.project import Mark, SetMark

    mark = window.context.project.marks_in(panel.current_image)[2]
    window.context.push(SetMark(Mark(mark.image, mark.point_id, mark.u + BLUNDER_PX[0], mark.v + BLUNDER_PX[1])))
    return mark.point_id


def test_poses_solve_and_a_misclicked_mark_is_flagged(window):
    panel = window.panel("control_points")
    states = list(panel.book.images.values())
    assert len(states) >= 4 and all(s.pose is not None for s in states)
    first = panel.book.images[panel.current_image]
    assert first.pose.outliers == [] and first.pose.rmse_px < 1.0  # 0.3 px click noise
    assert "outliers: none" in panel._pose_text()   # not in the red of a real outlier
    gcp_id = _misclick(window, panel)
    pose = panel.book.images[panel.current_image].pose
    assert [p.id for p in pose.outliers] == [gcp_id], "the mis-click, and no good point"
    assert f"outliers: <span style='color:#c00'>{gcp_id}</span>" in panel._pose_text()
    assert pose.rmse_px < 1.0
    row = _row(panel, gcp_id)
    assert row["status"] == "OUTLIER" and row["residual"] > 10.0
    assert panel.gcp_model.data(panel.gcp_model.index(
        [r["id"] for r in panel._gcp_rows()].index(gcp_id), 0), Qt.ItemDataRole.BackgroundRole) is not None
    health = {r["id"]: r for r in panel._health}
    assert health[gcp_id]["outliers"] == 1
    assert panel.health_model.rowCount() == len(health)
    window.undo_action.trigger()
    assert panel.book.images[panel.current_image].pose.outliers == []


def test_clicking_a_mark_updates_the_residual_table(window, qtbot):
    panel = window.panel("control_points")
    window.show_panel("control_points")
    image = panel.current_image
    state = panel.book.images[image]
    marks = window.context.project.marks_in(image)
    assert len(marks) >= 5
    gcp_id = marks[-1].point_id  # remove a mark, then click the point again where the pose says it is
    from core.project import DeleteMark

    window.context.push(DeleteMark(image, gcp_id))
    predicted = panel.book.predicted_pixels(image)
    assert gcp_id in predicted
    panel.set_active_gcp(gcp_id)
    assert _row(panel, gcp_id)["residual"] is None
    n_used = state.pose.n_used
    u, v = predicted[gcp_id]
    panel.view.zoom_to(u, v, 4.0)
    qtbot.mouseClick(panel.view.viewport(), Qt.MouseButton.LeftButton, pos=_view_point(panel, u + 0.3, v - 0.2))
    mark = window.context.project.find_mark(image, gcp_id)
    assert mark is not None and abs(mark.u - (u + 0.3)) < 0.3 and abs(mark.v - (v - 0.2)) < 0.3
    row = _row(panel, gcp_id)
    assert row["status"] == "OK" and row["residual"] < 1.5
    assert panel.book.images[image].pose.n_used == n_used + 1
    assert panel.active_gcp != gcp_id  # moved on to the next unmarked GCP

    window.undo_action.trigger()
    assert window.context.project.find_mark(image, gcp_id) is None
    assert _row(panel, gcp_id)["residual"] is None
    window.undo_action.trigger()  # and the deletion
    assert window.context.project.find_mark(image, gcp_id) == marks[-1]


def test_dragging_a_mark_moves_it_and_delete_removes_it(window, qtbot):
    panel = window.panel("control_points")
    window.show_panel("control_points")
    image = panel.current_image
    outlier = _misclick(window, panel)
    item = _mark_item(panel, outlier)
    mark = item.mark
    predicted = panel.book.predicted_pixels(image)[outlier]
    panel.view.zoom_to(mark.u, mark.v, 4.0)  # neighbouring marks are a few pixels apart at 1:1
    start = panel.view.mapFromScene(item.pos())
    end = _view_point(panel, *predicted)
    viewport = panel.view.viewport()
    for kind, pos, buttons in ((QEvent.Type.MouseButtonPress, start, Qt.MouseButton.LeftButton),
                               (QEvent.Type.MouseMove, (start + end) / 2, Qt.MouseButton.LeftButton),
                               (QEvent.Type.MouseMove, end, Qt.MouseButton.LeftButton),
                               (QEvent.Type.MouseButtonRelease, end, Qt.MouseButton.NoButton)):
        QApplication.sendEvent(viewport, QMouseEvent(kind, QPointF(pos), QPointF(viewport.mapToGlobal(pos)),
                                                     Qt.MouseButton.LeftButton, buttons,
                                                     Qt.KeyboardModifier.NoModifier))
    moved = window.context.project.find_mark(image, outlier)
    assert abs(moved.u - predicted[0]) < 1.5 and abs(moved.v - predicted[1]) < 1.5
    assert _row(panel, outlier)["status"] == "OK", "dragged onto its true place, the blunder is gone"
    assert panel.book.images[image].pose.outliers == []

    item = _mark_item(panel, outlier)
    panel.view.scene().clearSelection()
    item.setSelected(True)
    panel.view.setFocus()
    panel.delete_selected_mark()
    assert window.context.project.find_mark(image, outlier) is None
    window.undo_action.trigger()
    assert window.context.project.find_mark(image, outlier) == moved


def test_importing_a_bad_marks_file_shows_the_line_and_changes_nothing(window, tmp_path):
    panel = window.panel("control_points")
    before = list(window.context.project.control_points.marks)
    bad = tmp_path / "marks.csv"
    bad.write_text("image,id,u,v\nfront_000000.jpg,GCP01,12.5,abc\n")
    panel.import_marks(bad)
    dialog = window.context.last_error_dialog
    assert dialog is not None and f"{bad}:2" in dialog.text()
    assert window.context.project.control_points.marks == before


def test_measuring_the_marked_points_fills_the_accuracy_tab(window, qtbot):
    from app_waits import wait_for_jobs

    panel = window.panel("control_points")
    panel.measure_points()
    wait_for_jobs(qtbot, window)
    assert window.context.last_error_dialog is None
    accuracy = panel.accuracy_panel
    multi_ray = [p for p in accuracy.points if p.n_rays >= 2]
    assert multi_ray, "GCPs marked in two or more frames are intersected"
    assert accuracy.assessment is not None
    # the marked frames were exported with the demo's nominal rig (boresight 0/0/0 while the camera is pitched
    # 3 deg down): intersected from those poses, the points miss the survey by decimetres, beyond their own
    # stated uncertainty, and the tab says so (the rig solve is what fixes it)
    residuals = accuracy.assessment.residuals
    assert len(residuals) >= 5
    inconsistent = [r for r in residuals if r.status == "INCONSISTENT"]
    assert len(inconsistent) >= 0.8 * len(residuals)
    assert float(np.median([abs(r.d[2]) for r in residuals])) > 0.3
    assert accuracy.ellipse_count >= len(multi_ray) - 1


def test_rig_solve_from_the_panel_finds_the_rig_and_makes_it_the_projects(window, qtbot, small_demo):
    """The demo's nominal rig has a tape-measured lever arm and boresight 0/0/0; the true camera is pitched 3 deg
    down with lever arm (1.85, -0.15, -0.40) m (core.synthetic.drive TESLA_LIKE_RIG)."""
    from app_waits import wait_for_jobs
    from core.rig import Rig

    panel = window.panel("control_points")
    qtbot.mouseClick(panel.rig_button, Qt.MouseButton.LeftButton)
    wait_for_jobs(qtbot, window, timeout_ms=120000)
    assert window.context.last_error_dialog is None
    review = window.context.last_info_dialog
    assert review.objectName() == "georig_rig_review" and window.context.project.rig == small_demo.rig_json
    qtbot.mouseClick(review.accept_button, Qt.MouseButton.LeftButton)   # accept the solved values
    solved_path = window.context.project.rig
    assert solved_path.name == "rig_solved.json"
    solved = Rig.load(solved_path).cameras[0]
    assert abs(solved.boresight_deg["pitch"] - (-3.0)) < 0.2
    assert abs(solved.boresight_deg["yaw"]) < 0.2 and abs(solved.boresight_deg["roll"]) < 0.2
    assert np.linalg.norm(solved.lever_arm_m - np.array([1.85, -0.15, -0.40])) < 0.10
    pitch_row = [r for r in range(review.table.rowCount()) if review.table.item(r, 1).text() == "pitch (deg)"][0]
    assert abs(float(review.table.item(pitch_row, 3).text()) - solved.boresight_deg["pitch"]) < 1e-3
    sigma = {review.table.item(r, 1).text(): review.table.item(r, 4).text() for r in range(review.table.rowCount())}
    assert all(sigma.values()), f"every solved value has its 1-sigma (the lever arm's were blank): {sigma}"
    assert all(0.0 < float(sigma[f"lever {axis}"]) < 0.10 for axis in ("x fwd (m)", "y left (m)", "z up (m)"))
    window.undo_action.trigger()
    assert window.context.project.rig == small_demo.rig_json


def test_the_rig_solve_can_keep_the_measured_lever_arm(window, qtbot, small_demo):
    """The review told the surveyor to "fix a measured lever arm with --fix-lever", an option of the CLI that
    the app did not have. 'fix lever arm' keeps the rig's lever arm and solves the boresight and clock."""
    from app_waits import wait_for_jobs
    from core.rig import Rig

    panel = window.panel("control_points")
    nominal = Rig.load(small_demo.rig_json).cameras[0]
    panel.fix_lever.setChecked(True)
    qtbot.mouseClick(panel.rig_button, Qt.MouseButton.LeftButton)
    wait_for_jobs(qtbot, window, timeout_ms=120000)
    review = window.context.last_info_dialog
    assert review.objectName() == "georig_rig_review" and window.context.last_error_dialog is None
    qtbot.mouseClick(review.accept_button, Qt.MouseButton.LeftButton)
    solved = Rig.load(window.context.project.rig).cameras[0]
    assert np.allclose(solved.lever_arm_m, nominal.lever_arm_m)
    assert abs(solved.boresight_deg["pitch"] - (-3.0)) < 0.3     # the true camera is pitched 3 deg down
    text = review.findChild(QLabel, "rig_review_summary").text()
    assert "(fixed)" in text and "--fix-lever" not in text


def test_the_rig_solve_verdict_names_the_apps_checkbox_not_the_clis_option():
    from app.jobs.rig_solve_job import result_text
    from core.workflows.rig import RigSolveResult

    verdict = ("front: ...; the data cannot separate lever_x_m and time_offset_s: mark frames in a turn or at "
               "another speed, or fix a measured lever arm with --fix-lever")   # core.pose.rig_solve's words
    text = result_text(RigSolveResult(lines=[], summary="", camera_lines=[verdict]))
    assert "--fix-lever" not in text and "with 'fix lever arm' beside Solve rig..." in text


def test_the_frame_list_colours_solved_frames(window):
    panel = window.panel("control_points")
    item = panel.image_list.item(0)
    assert item.foreground().color().getRgb()[:3] == (0, 130, 0) and "RMSE" in item.toolTip()
    # with three marks left the frame cannot be solved: grey, and says why
    from core.project import DeleteMark

    name = item.text()
    for mark in window.context.project.marks_in(name)[3:]:
        window.context.push(DeleteMark(name, mark.point_id))
    assert item.foreground().color().getRgb()[:3] == (120, 120, 120) and "3 of at least 4 marks" in item.toolTip()


def test_a_mark_edit_re_solves_only_the_frame_it_touched(window):
    """Moving one mark re-solves that frame's pose; every other frame keeps its pose object (not solved again)."""
    from core.project import Mark, SetMark

    panel = window.panel("control_points")
    solved = {name: s.pose for name, s in panel.book.images.items() if s.pose is not None}
    assert len(solved) >= 2
    image = next(iter(solved))
    mark = window.context.project.marks_in(image)[0]
    window.context.push(SetMark(Mark(image, mark.point_id, mark.u + 0.4, mark.v)))
    assert panel.book.images[image].pose is not solved[image]
    assert all(panel.book.images[name].pose is pose for name, pose in solved.items() if name != image)
    window.undo_action.trigger()   # the undo touches the same frame only
    assert all(panel.book.images[name].pose is pose for name, pose in solved.items() if name != image)


def test_a_gcp_file_read_in_the_wrong_crs_is_said_at_once(window, qtbot):
    """The demo's GCPs are UTM 17N eastings/northings. Picked as UTM 16N (the neighbouring zone) they lie 512 km
    from the trajectory, and as WGS 84 (geographic) they cannot be eastings at all: both loaded silently, and
    only the rig solve, much later, said so. Now the panel says it when the file is loaded."""
    from app_waits import wait_for_jobs
    from core.project import SetSetting

    panel = window.panel("control_points")
    assert window.context.project.control_points.crs == "EPSG:32617" and panel.messages.text() == ""
    gcps = window.context.project.control_points.gcps
    for crs, expected in (("EPSG:32616", "km from the trajectory in EPSG:32616"),
                          ("EPSG:4326", "is not a projected CRS")):
        window.context.push(SetSetting("control_points", "crs", crs))
        wait_for_jobs(qtbot, window)
        assert expected in panel.messages.text() and str(gcps) in panel.messages.text()
        distance_km = panel.messages.text().split(" km ")[0].split()[-1] if "km" in expected else None
        if distance_km is not None:
            assert 500 < float(distance_km) < 525   # one UTM zone: 6 degrees of longitude at 40 N, less the offset
    window.context.undo_stack.undo()
    window.context.undo_stack.undo()
    wait_for_jobs(qtbot, window)
    assert panel.messages.text() == "" and panel.book.gcps is not None
