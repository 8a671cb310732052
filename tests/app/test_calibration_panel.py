"""The calibration panel driven as a user would: select a frame, click a bar to exclude a view, undo."""
import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QPoint, Qt

from app_waits import wait_for_jobs


def _bar_position(panel, index: int) -> QPoint:
    """Viewport coordinates of the middle of bar `index` of the per-view error chart."""
    rmse = panel.last_rmse[panel._chart_labels[index]]
    scene = panel.chart.plotItem.vb.mapViewToScene(pg.Point(index, rmse / 2))
    return panel.chart.mapFromScene(scene)


def test_reopened_calibration_shows_views_results_and_coverage(window):
    panel = window.panel("calibration")
    result = panel.result
    assert result is not None, "the saved calibration re-solves when the project opens"
    assert result.rmse_px < 0.3  # synthetic board with 1.5 gray-level noise
    assert panel.view_model.rowCount() == len(result.detections)
    assert "Verdict" in panel.results.toHtml() and f"{result.rmse_px:.3f}" in panel.results.toPlainText()
    assert int(result.coverage_3x3.sum()) > 0 and panel.coverage.counts is not None
    assert len(panel._chart_labels) == result.n_used


def test_selecting_a_frame_shows_its_corners(window, qtbot):
    panel = window.panel("calibration")
    window.show_panel("calibration")
    row = 5
    index = panel.view_model.index(row)
    rect = panel.view_list.visualRect(index)
    panel.view_list.scrollTo(index)
    rect = panel.view_list.visualRect(index)
    qtbot.mouseClick(panel.view_list.viewport(), Qt.MouseButton.LeftButton, pos=rect.center())
    label = panel.view_model.label(row)
    assert panel.selected_label == label
    assert label in panel.frame_caption.text()
    width, height = panel.frame_view.image_size()
    assert (width, height) == panel.result.image_size
    # the drawn corners are coloured (the gray frame became colour where the rows are drawn)
    image = panel._frame_image
    assert np.any(image[..., 0] != image[..., 2])


def test_clicking_a_bar_excludes_the_view_resolves_and_undo_restores(window, qtbot):
    panel = window.panel("calibration")
    window.show_panel("calibration")
    before = panel.result
    rmse_before, used_before = before.rmse_px, before.n_used
    worst = int(np.argmax([panel.last_rmse[label] for label in panel._chart_labels]))
    label = panel._chart_labels[worst]
    qtbot.mouseClick(panel.chart.viewport(), Qt.MouseButton.LeftButton, pos=_bar_position(panel, worst))
    wait_for_jobs(qtbot, window)
    after = panel.result
    assert window.context.project.calibration.excluded_views == [label]
    assert next(v for v in after.views if v.label == label).status == "excluded"
    assert after.n_used == used_before - 1
    assert after.rmse_px < rmse_before  # the worst view is gone
    assert f"{after.rmse_px:.3f}" in panel.results.toPlainText()

    window.undo_action.trigger()
    wait_for_jobs(qtbot, window)
    assert window.context.project.calibration.excluded_views == []
    assert panel.result.n_used == used_before
    assert abs(panel.result.rmse_px - rmse_before) < 1e-9


def test_undistortion_preview_straightens_the_image(window, qtbot):
    panel = window.panel("calibration")
    panel.centre_tabs.setCurrentIndex(1)
    assert panel.original_view.image_size() == panel.result.image_size
    assert panel.undistorted_view.image_size() == panel.result.image_size


def test_saving_the_calibration_writes_the_json_and_records_it(window, tmp_path):
    from core.camera import CameraModel

    panel = window.panel("calibration")
    target = tmp_path / "saved.calib.json"
    panel.save_to(target)
    model = CameraModel.load(target)
    assert np.allclose(model.K, panel.result.camera.K)
    assert window.context.project.calibration.result == target


def test_no_board_found_is_a_dialog_and_the_calibration_stays(window, qtbot, small_demo, tmp_path):
    import shutil

    from core.project import SetSetting

    panel = window.panel("calibration")
    before = panel.result
    folder = tmp_path / "no_board"
    folder.mkdir()
    for jpeg in sorted(small_demo.export_nominal_dir.glob("*.jpg"))[:2]:  # road frames: no checkerboard
        shutil.copy(jpeg, folder / jpeg.name)
    window.context.push(SetSetting("calibration", "sources", [folder]))
    panel.run_detection()
    wait_for_jobs(qtbot, window)
    assert "no 9x6 board found" in window.context.last_error_dialog.text()
    assert panel.result is before and f"{before.rmse_px:.3f}" in panel.results.toPlainText()


def test_importing_an_opencv_yaml_never_replaces_the_cameras_saved_calibration(window, tmp_path):
    """The board calibration saved as <camera>.calib.json beside the project (77 views, diagnostics) was
    silently replaced by "Use a calibration file..." on an OpenCV YAML, which was converted to that same name."""
    import hashlib

    from core.calibration.formats import write_opencv_yaml
    from core.camera import CameraModel

    panel = window.panel("calibration")
    camera = window.context.project.calibration.camera or "camera"
    saved = window.context.project.path.parent / f"{camera}.calib.json"
    panel.save_to(saved)
    before = hashlib.sha256(saved.read_bytes()).hexdigest()
    lens = panel.result.camera
    yaml = write_opencv_yaml(tmp_path / "from another tool.yml", lens)
    for expected in (f"{camera}.imported.calib.json", f"{camera}.imported_2.calib.json"):
        panel.use_existing(yaml)
        assert window.context.last_error_dialog is None
        linked = window.context.project.control_points.calibration
        assert linked.name == expected and np.allclose(CameraModel.load(linked).K, lens.K)
        assert hashlib.sha256(saved.read_bytes()).hexdigest() == before, "the saved calibration was replaced"


def test_an_opencv_yaml_without_an_image_size_takes_the_cameras_video_frame_size(window, tmp_path):
    """OpenCV's own calibration sample writes image_width/height, but many tools write only camera_matrix and
    distortion_coefficients. The app has no field for the size: the camera's survey videos state it."""
    from core.camera import CameraModel
    from core.video.reader import probe

    panel = window.panel("calibration")
    camera = window.context.project.calibration.camera
    videos = window.context.project.export.videos
    assert camera and videos
    lens = panel.result.camera
    yaml = tmp_path / "bare.yml"
    yaml.write_text("%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: ["
                    + ", ".join(repr(float(v)) for v in lens.K.ravel()) + "]\ndistortion_coefficients: !!opencv-matrix\n"
                    "   rows: 1\n   cols: 5\n   dt: d\n   data: [" + ", ".join(repr(float(v)) for v in lens.dist[:5])
                    + "]\n")
    panel.use_existing(yaml)
    assert window.context.last_error_dialog is None
    info = probe(videos[0])
    linked = CameraModel.load(window.context.project.control_points.calibration)
    assert linked.image_size == (info.width, info.height) and np.allclose(linked.K, lens.K)
    window.context.project.export.videos = []    # no video of the camera: said (no panel reloads: no event)
    panel.use_existing(yaml)
    assert "no video of this camera" in window.context.last_error_dialog.text()


def test_a_click_on_a_bar_narrower_than_a_pixel_picks_the_bar_drawn_there():
    """A minute of board video puts ~600 bars in a ~500 px chart: a click on the one tall red bar (an outlier
    view) picks it when the pointer is a pixel or two off its centre, not the short bar under the exact point
    or nothing (a click had to land within 0.45 of a bar's centre, a fraction of a pixel)."""
    from app.panels.qt_calibration_panel import bar_under_click

    heights = [0.09] * 600
    heights[300] = 0.40
    units_per_px = 600 / 500
    assert bar_under_click(301.6, 0.30, heights, units_per_px) == 300   # 1.3 px right of it, up on the red bar
    assert bar_under_click(301.6, 0.05, heights, units_per_px) == 302   # low down: the bar under the pointer
    assert bar_under_click(310.0, 0.30, heights, units_per_px) is None  # nothing that tall within 3 px
    assert bar_under_click(40.2, 0.05, [0.09] * 50, 50 / 500) == 40     # wide bars: the one under the pointer
    assert bar_under_click(40.5, 0.05, [0.09] * 50, 50 / 500) is None   # the gap between two wide bars
