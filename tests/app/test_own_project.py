"""A surveyor's whole day in the app, on files on disk: a new project, the survey's clip and trajectory, a rig
typed into the rig editor, a calibration from the board video linked to its camera, an export, GCPs with their
CRS picked by code, a check point, frames chosen from the export, marks, the measured points and the accuracy
report, the rig solve accepted, a second export (the measured points go stale, then current again), Save /
Discard / Cancel on quit, and File > New clearing every panel.

Everything goes through the app's own widgets (menus, buttons, dialogs); only the file choosers are stubbed.
The data are the quick demo's files (`small_demo`: board video, drive clip, RTKLIB .pos, GCP CSV, the marks a
careful surveyor clicked, the truth) used as a user's own files: the demo project builder is not used. The
exported JPEGs are read back with exifread and compared with the truth the demo rendered them from (camera
centres); the accuracy report's numbers are recomputed here from POINTS.csv and the GCP file.

Screenshots of each step at 1366x768 go to the test's folder, or to docs/screenshots/own_project/ with
GEORIG_DOC_SCREENSHOTS=1.
"""
from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import QTimer, Qt
from PySide6.QtWidgets import QFileDialog, QMessageBox, QWizard

from app_waits import wait_for_jobs

REPO_ROOT = Path(__file__).resolve().parents[2]
SCREEN = (1366, 768)
TAPE_LEVER_ARM_M = ("1.88", "-0.17", "-0.375")   # what the surveyor measured with a tape (the demo's rig.json)
CHECK_POINTS = ("GCP15", "GCP16")   # the best-observed targets (4 frames each) are kept for checking


class Shots:
    def __init__(self, window, folder: Path):
        self.window, self.folder, self.count = window, folder, 0
        folder.mkdir(parents=True, exist_ok=True)

    def __call__(self, name: str, widget=None) -> Path:
        from app.shell.screenshots import png_bytes
        from PySide6.QtWidgets import QApplication

        for _ in range(5):
            QApplication.processEvents()
        if widget is None:
            assert (self.window.width(), self.window.height()) == SCREEN, f"{name}: a panel grew the window"
        self.count += 1
        path = self.folder / f"{self.count:02d}_{name}.png"
        path.write_bytes(png_bytes((widget or self.window).grab().toImage()))
        return path


def _stub(monkeypatch, method: str, value) -> None:
    """Make `QFileDialog.<method>` return `value` (a path, or a list for getOpenFileNames) without a dialog."""
    if method == "getExistingDirectory":
        monkeypatch.setattr(QFileDialog, method, staticmethod(lambda *a, **k: str(value)))
    elif method == "getOpenFileNames":
        monkeypatch.setattr(QFileDialog, method, staticmethod(lambda *a, **k: ([str(v) for v in value], "")))
    else:
        monkeypatch.setattr(QFileDialog, method, staticmethod(lambda *a, **k: (str(value), "")))


def _menu_action(window, menu_title: str, text: str):
    for menu_action in window.menuBar().actions():
        if menu_action.text().replace("&", "") == menu_title:
            for action in menu_action.menu().actions():
                if action.text().replace("&", "") == text:
                    return action
    raise AssertionError(f"no {menu_title} > {text}")


def _answer_unsaved(qtbot, window, button) -> None:
    """Press `button` in the Save / Discard / Cancel question as soon as it shows."""
    def press() -> None:
        box = getattr(window, "unsaved_dialog", None)
        if box is None or not box.isVisible():
            QTimer.singleShot(20, press)
            return
        box.button(button).click()
    QTimer.singleShot(20, press)


def _next_until(qtbot, wizard, page) -> None:
    for _ in range(12):
        if wizard.currentPage() is page:
            return
        qtbot.mouseClick(wizard.button(QWizard.WizardButton.NextButton), Qt.MouseButton.LeftButton)
    raise AssertionError(f"the wizard stopped at {wizard.currentPage().title()!r}")


def _export(qtbot, window, folder: Path, shots, name: str):
    """Run the export wizard into `folder` through its pages; returns the outcome."""
    window.show_panel("export")
    wizard = window.panel("export").wizard
    wizard.restart()
    _next_until(qtbot, wizard, wizard.output_page)
    wizard.output_page.folder.setText(str(folder))
    wizard.output_page.folder.editingFinished.emit()
    _next_until(qtbot, wizard, wizard.review_page)
    review = wizard.review_page.text.toPlainText()
    assert "Ready." in review and str(folder) in review
    shots(f"{name}_review")
    qtbot.mouseClick(wizard.button(QWizard.WizardButton.NextButton), Qt.MouseButton.LeftButton)
    wait_for_jobs(qtbot, window, timeout_ms=180000)
    assert wizard.run_page.state == "done", wizard.run_page.log.toPlainText()
    _next_until(qtbot, wizard, wizard.summary_page)
    shots(f"{name}_summary")
    outcome = wizard.run_page.outcome
    qtbot.mouseClick(wizard.button(QWizard.WizardButton.FinishButton), Qt.MouseButton.LeftButton)
    assert wizard.isVisible() and wizard.currentPage() is wizard.videos_page   # ready for the next export
    return outcome


def _utm(lat, lon):
    from pyproj import Transformer

    return Transformer.from_crs("EPSG:4326", "EPSG:32617", always_xy=True).transform(lon, lat)


def _exif_centres(folder: Path) -> dict[int, np.ndarray]:
    """Camera centres read back from the JPEGs, by frame index: E, N from the EXIF GPS (exifread), and the
    ellipsoidal height from frames.csv (EXIF GPSAltitude is above the geoid, per the export's vertical datum;
    the test checks it is the same height less one constant geoid separation)."""
    import exifread

    def degrees(tag, ref) -> float:
        d, m, s = (float(x.num) / float(x.den) for x in tag.values)
        return (d + m / 60 + s / 3600) * (-1 if str(ref) in ("S", "W") else 1)

    with open(folder / "frames.csv", newline="") as handle:
        height = {r["image"]: float(r["height_m"]) for r in csv.DictReader(handle)}
    centres, separation = {}, []
    for jpeg in sorted(folder.glob("*.jpg")):
        with open(jpeg, "rb") as handle:
            tags = exifread.process_file(handle, details=False)
        lat = degrees(tags["GPS GPSLatitude"], tags["GPS GPSLatitudeRef"])
        lon = degrees(tags["GPS GPSLongitude"], tags["GPS GPSLongitudeRef"])
        alt = tags["GPS GPSAltitude"].values[0]
        e, n = _utm(lat, lon)
        centres[int(jpeg.stem.split("_")[-1])] = np.array([e, n, height[jpeg.name]])
        separation.append(float(alt.num) / float(alt.den) - height[jpeg.name])
    assert np.ptp(separation) < 0.02   # one geoid separation over a few hundred metres (EXIF rounds to 1 cm)
    return centres


def _truth_centres(truth_csv: Path) -> dict[int, np.ndarray]:
    with open(truth_csv, newline="") as handle:
        return {int(r["frame_index"]): np.array([float(r["easting"]), float(r["northing"]), float(r["height_m"])])
                for r in csv.DictReader(handle)}


def _position_errors(folder: Path, truth: dict[int, np.ndarray]) -> np.ndarray:
    centres = _exif_centres(folder)
    assert len(centres) >= 10
    return np.array([centres[i] - truth[i] for i in sorted(centres)])


def _rmse_3d_from_points(points_csv: Path, gcps_csv: Path, ids: set[str]) -> tuple[float, int]:
    """The check points' 3D RMSE recomputed from POINTS.csv and the GCP file (not with core.accuracy)."""
    with open(gcps_csv, newline="") as handle:
        truth = {r["id"]: np.array([float(r["easting"]), float(r["northing"]), float(r["height"])])
                 for r in csv.DictReader(handle)}
    with open(points_csv, newline="") as handle:
        rows = [r for r in csv.DictReader(handle) if r["id"] in ids]
    measured = {r["id"]: np.array([float(r["easting"]), float(r["northing"]), float(r["height_m"])]) for r in rows
                if r["easting"]}
    d = np.array([measured[i] - truth[i] for i in measured]).reshape(-1, 3)
    return float(np.sqrt(np.mean(np.sum(d ** 2, axis=1)))), len(d)


@pytest.mark.slow
def test_a_surveyors_day_on_their_own_files(qtbot, small_demo, tmp_path, monkeypatch):
    from app.main import _application
    from app.shell.qt_main_window import QtMainWindow

    _application()
    folder = tmp_path / "survey"
    folder.mkdir()
    window = QtMainWindow()
    try:
        _day(qtbot, window, small_demo, folder, tmp_path, monkeypatch)
    finally:   # a failed step must not leave the Save / Discard / Cancel question waiting for an answer
        window.confirm_unsaved = lambda action: True
        window.context.jobs.cancel()
        window.context.jobs.wait(30000)
        window.close()
        window.context.jobs.shutdown()


def _day(qtbot, window, small_demo, folder, tmp_path, monkeypatch):
    """The scenario (the test's docstring), step by step."""
    from app.widgets.qt_image_view import scene_from_pixel
    from core.project import load_project
    from core.rig import Rig

    available = window.screen().availableGeometry()
    assert window.width() <= max(available.width(), window.minimumSizeHint().width())  # fresh settings fit
    assert window.height() <= available.height()
    window.resize(*SCREEN)
    window.show()

    shots = Shots(window, REPO_ROOT / "docs" / "screenshots" / "own_project"
                  if os.environ.get("GEORIG_DOC_SCREENSHOTS") else tmp_path / "shots")
    context = window.context

    # --- a new project, saved; the survey's clip and trajectory -------------------------------------------
    _menu_action(window, "File", "New project").trigger()
    _stub(monkeypatch, "getSaveFileName", folder / "my_survey.georig.json")
    _menu_action(window, "File", "Save as...").trigger()
    assert context.project.path == folder / "my_survey.georig.json"
    survey = window.panel("survey")
    window.show_panel("survey")
    _stub(monkeypatch, "getOpenFileNames", [small_demo.drive_video])
    qtbot.mouseClick(next(b for b in survey.findChildren(type(survey.rig_button)) if b.text() == "Add videos..."),
                     Qt.MouseButton.LeftButton)
    _stub(monkeypatch, "getOpenFileName", small_demo.trajectory_pos)
    qtbot.mouseClick(next(b for b in survey.findChildren(type(survey.rig_button)) if b.text() == "Trajectory..."),
                     Qt.MouseButton.LeftButton)
    wait_for_jobs(qtbot, window)
    rows = survey.overview.rows
    assert [(r.clip.camera, r.clip.path.name, r.covered) for r in rows] == [("front", "front.mp4", True)]
    assert survey.overview.proposed_source == "mtime" and "in use" in survey.proposal.text()
    assert "every clip is inside the GNSS span" in survey.sync.text()
    shots("survey")

    # --- the rig, typed in the editor (no calibration yet: saved with a note) -----------------------------
    qtbot.mouseClick(survey.rig_button, Qt.MouseButton.LeftButton)
    editor = survey.rig_editor
    assert editor.rig.names == ["front"]
    editor.set_value(0, "lever x fwd (m)", "188")           # cm typed as m: refused, with the reason
    assert any("longer than 10 m" in p for p in editor.problem_list())
    assert not editor.buttons.button(editor.buttons.StandardButton.Save).isEnabled()
    for header, text in zip(("lever x fwd (m)", "lever y left (m)", "lever z up (m)"), TAPE_LEVER_ARM_M):
        editor.set_value(0, header, text)
    assert editor.problem_list() == [] and "no calibration yet" in editor.problems.text()
    shots("rig_editor", editor)
    qtbot.mouseClick(editor.buttons.button(editor.buttons.StandardButton.Save), Qt.MouseButton.LeftButton)
    assert context.project.rig == folder / "rig.json"
    assert np.allclose(Rig.load(folder / "rig.json").camera("front").lever_arm_m, [1.88, -0.17, -0.375])

    # --- calibration of camera "front" from the board video, linked into the rig --------------------------
    calibration = window.panel("calibration")
    window.show_panel("calibration")
    assert calibration.camera_box.currentData() == "front"
    _stub(monkeypatch, "getOpenFileNames", [small_demo.calibration_video])
    qtbot.mouseClick(next(b for b in calibration.findChildren(type(calibration.run_button))
                          if b.text() == "Board images or video..."), Qt.MouseButton.LeftButton)
    calibration.cols.setValue(small_demo.board_size[0])
    calibration.cols.editingFinished.emit()
    calibration.rows.setValue(small_demo.board_size[1])
    calibration.rows.editingFinished.emit()
    calibration.square_mm.setValue(1000 * small_demo.square_m)
    calibration.square_mm.editingFinished.emit()
    qtbot.mouseClick(calibration.run_button, Qt.MouseButton.LeftButton)
    wait_for_jobs(qtbot, window, timeout_ms=180000)
    result = calibration.result
    from core.camera import CameraModel

    truth_camera = CameraModel.load(small_demo.calibration_json)   # Georig's calibration of the same clip
    assert result.rmse_px < 0.5 and abs(result.camera.fx - truth_camera.fx) / truth_camera.fx < 0.01
    _stub(monkeypatch, "getSaveFileName", folder / "front.calib.json")
    qtbot.mouseClick(calibration.save_button, Qt.MouseButton.LeftButton)
    assert Rig.load(context.project.rig).camera("front").calibration == folder / "front.calib.json"
    assert context.project.control_points.calibration == folder / "front.calib.json"
    calibration.centre_tabs.setCurrentIndex(1)
    calibration.preview_source.setCurrentIndex(calibration.preview_source.findData(str(small_demo.drive_video)))
    calibration.preview_source.activated.emit(calibration.preview_source.currentIndex())
    wait_for_jobs(qtbot, window)
    assert calibration.undistorted_view.image_size() == (640, 480)    # the survey's own frame, undistorted
    shots("calibration_preview_on_survey_frame")

    # --- trajectory, then the first export (nominal, tape-measured rig) ------------------------------------
    window.show_panel("trajectory")
    wait_for_jobs(qtbot, window)
    assert window.panel("trajectory").data is not None
    shots("trajectory")
    truth = _truth_centres(small_demo.truth_csv)
    first = _export(qtbot, window, folder / "export1", shots, "export1")
    errors = _position_errors(folder / "export1", truth)
    assert first.frames_written == len(errors)
    # the tape's lever arm is a few cm off and the boresight is 3 deg out: centres within 10 cm of the truth
    assert float(np.max(np.linalg.norm(errors[:, :2], axis=1))) < 0.10

    # --- control points: GCPs and their CRS, a check point, frames from the export, marks ------------------
    cp = window.panel("control_points")
    window.show_panel("control_points")
    _stub(monkeypatch, "getOpenFileName", small_demo.gcps_csv)
    qtbot.mouseClick(next(b for b in cp.findChildren(type(cp.rig_button)) if b.text() == "GCPs..."),
                     Qt.MouseButton.LeftButton)
    picker = cp.crs_picker
    picker.filter.setText("32617")
    assert picker.proxy.rowCount() >= 1
    assert picker.list.currentIndex().data() == "WGS 84 / UTM zone 17N \u2014 EPSG:32617"
    shots("crs_picker", picker)
    picker.accept()
    assert context.project.control_points.crs == "EPSG:32617"
    qtbot.mouseClick(next(b for b in cp.findChildren(type(cp.rig_button)) if b.text() == "Frames..."),
                     Qt.MouseButton.LeftButton)
    chooser = cp.frame_chooser
    assert chooser.folder() == folder / "export1"
    chooser.every.setChecked(True)
    chooser.step.setValue(4)
    chooser.accept()
    wait_for_jobs(qtbot, window)
    images = context.project.control_points.images
    assert [p.name for p in images] == sorted(p.name for p in (folder / "export1").glob("*.jpg"))[::4]
    _stub(monkeypatch, "getOpenFileName", small_demo.marks_csv)
    qtbot.mouseClick(next(b for b in cp.findChildren(type(cp.rig_button)) if b.text() == "Import marks..."),
                     Qt.MouseButton.LeftButton)
    wait_for_jobs(qtbot, window)
    assert all(m.image in {p.name for p in images} for m in context.project.control_points.marks)
    # two GCPs become check points: they leave the poses and the rig solve, their residual is independent
    for gcp_id in CHECK_POINTS:
        cp.set_active_gcp(gcp_id)
        qtbot.mouseClick(cp.role_button, Qt.MouseButton.LeftButton)
    assert context.project.control_points.check_ids == list(CHECK_POINTS)
    marked_check = [m for m in context.project.control_points.marks if m.point_id == CHECK_POINTS[0]]
    assert len(marked_check) == 4
    cp.select_image(marked_check[0].image)
    row = next(r for r in cp._gcp_rows() if r["id"] == CHECK_POINTS[0])
    assert row["role"] == "check" and row["status"] == "CHECK" and row["residual"] < 3.0
    assert row["residual_m"] < 0.05
    pose = cp.book.images[marked_check[0].image].pose
    assert not set(CHECK_POINTS) & {p.id for p in pose.points}
    # one more mark clicked in the image: delete a control mark, click it again where the pose predicts it
    from core.project import DeleteMark

    image = marked_check[0].image
    clicked = next(m for m in context.project.marks_in(image) if m.point_id not in CHECK_POINTS)
    context.push(DeleteMark(image, clicked.point_id))
    cp.set_active_gcp(clicked.point_id)
    cp.view.zoom_to(clicked.u, clicked.v, 4.0)
    qtbot.mouseClick(cp.view.viewport(), Qt.MouseButton.LeftButton,
                     pos=cp.view.mapFromScene(scene_from_pixel(clicked.u, clicked.v)))
    again = context.project.find_mark(image, clicked.point_id)
    assert again is not None and abs(again.u - clicked.u) < 0.5 and abs(again.v - clicked.v) < 0.5
    # the strip: frames that should see the selected GCP, with its predicted position
    cp.show_strip(clicked.point_id)
    wait_for_jobs(qtbot, window)
    assert cp.strip.count() >= 2 and image in [cp.strip.item(i).data(Qt.ItemDataRole.UserRole)
                                               for i in range(cp.strip.count())]
    cp.view.fit()
    cp._refresh()
    # every column of the GCP table that matters is on screen at 1366 px, beside the id
    header = cp.gcp_table.horizontalHeader()
    right_edge = header.sectionViewportPosition(3) + header.sectionSize(3)
    assert right_edge <= cp.gcp_table.viewport().width()
    shots("control_points")

    # --- measure: the accuracy report's numbers, recomputed here -------------------------------------------
    cp.tabs.setCurrentIndex(cp.tabs.count() - 1)
    qtbot.mouseClick(cp.measure_button, Qt.MouseButton.LeftButton)
    wait_for_jobs(qtbot, window)
    report = json.loads((folder / "accuracy" / "accuracy.json").read_text())
    assert sorted(p["id"] for p in report["points"]) == list(CHECK_POINTS)   # only check points are assessed
    rmse, n = _rmse_3d_from_points(folder / "accuracy" / "points.csv", small_demo.gcps_csv, set(CHECK_POINTS))
    assert n == 2 and abs(np.sqrt(np.mean([p["d3D"] ** 2 for p in report["points"]])) - rmse) < 1e-4
    nominal_error = rmse
    assert "current" in cp.stale_label.text()
    shots("measured_points")

    # --- the rig solve, accepted: the measured points are stale until a new export ------------------------
    qtbot.mouseClick(cp.rig_button, Qt.MouseButton.LeftButton)
    wait_for_jobs(qtbot, window, timeout_ms=180000)
    review = context.last_info_dialog
    assert review.objectName() == "georig_rig_review"
    shots("rig_solve_review", review)
    qtbot.mouseClick(review.accept_button, Qt.MouseButton.LeftButton)
    solved = Rig.load(context.project.rig).camera("front")
    assert context.project.rig.name == "rig_solved.json"
    assert abs(solved.boresight_deg["pitch"] - (-3.0)) < 0.3     # the true camera is pitched 3 deg down
    assert "STALE" in cp.stale_label.text() and "rig" in cp.stale_label.text()

    second = _export(qtbot, window, folder / "export2", shots, "export2")
    assert second.frames_written == first.frames_written
    errors2 = _position_errors(folder / "export2", truth)
    assert float(np.sqrt(np.mean(np.sum(errors2 ** 2, axis=1)))) < 0.05
    window.show_panel("control_points")
    qtbot.mouseClick(next(b for b in cp.findChildren(type(cp.rig_button)) if b.text() == "Frames..."),
                     Qt.MouseButton.LeftButton)
    cp.frame_chooser.folder_edit.setText(str(folder / "export2"))
    cp.frame_chooser.every.setChecked(True)
    cp.frame_chooser.step.setValue(4)
    cp.frame_chooser.accept()
    wait_for_jobs(qtbot, window)
    assert {p.parent for p in context.project.control_points.images} == {folder / "export2"}
    qtbot.mouseClick(cp.measure_button, Qt.MouseButton.LeftButton)
    wait_for_jobs(qtbot, window)
    assert "current" in cp.stale_label.text()
    rmse2, _ = _rmse_3d_from_points(folder / "accuracy" / "points.csv", small_demo.gcps_csv, set(CHECK_POINTS))
    report2 = json.loads((folder / "accuracy" / "accuracy.json").read_text())
    assert abs(np.sqrt(np.mean([p["d3D"] ** 2 for p in report2["points"]])) - rmse2) < 1e-4
    # the nominal rig's 3 deg pitch error puts the check points 1.5 m too high (1.8 m 3D); with the solved
    # rig they come within 0.2 m, the NEES back near its expectation
    assert nominal_error > 1.0 and rmse2 < 0.25
    assert all(p["status"] == "OK" and p["nees"] < 11.3 for p in report2["points"])   # chi2(3) 99 %
    shots("measured_points_after_rig_solve")

    # --- quitting with unsaved changes asks Save / Discard / Cancel; Cancel keeps the window ------------------
    assert not context.undo_stack.isClean()
    marks = len(context.project.control_points.marks)
    rig = context.project.rig
    _answer_unsaved(qtbot, window, QMessageBox.StandardButton.Cancel)
    window.close()
    assert window.isVisible()

    # --- File > New asks too: Save, then every panel is cleared (no leftovers of the survey) ---------------
    _answer_unsaved(qtbot, window, QMessageBox.StandardButton.Save)
    _menu_action(window, "File", "New project").trigger()
    wait_for_jobs(qtbot, window)
    saved = load_project(folder / "my_survey.georig.json")
    assert saved.rig == rig and saved.control_points.check_ids == list(CHECK_POINTS)
    assert saved.calibration.camera == "front" and len(saved.control_points.marks) == marks
    assert context.project.path is None and context.project.export.videos == []
    assert calibration.result is None and calibration.frame_view.image_size() == (0, 0)
    assert cp.view.image_size() == (0, 0) and cp.image_list.count() == 0 and cp.accuracy_panel.points == []
    assert cp.strip.count() == 0 and cp.stale_label.text() == ""
    assert window.panel("trajectory").data is None and survey.overview is None
    assert window.panel("export").last_result is None
    window.show_panel("survey")
    shots("new_project_is_empty")

    # --- Ctrl+Q with nothing unsaved quits without a question -----------------------------------------------
    _menu_action(window, "File", "Quit").trigger()
    assert not window.isVisible()
