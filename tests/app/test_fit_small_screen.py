"""At 1366x768 (a surveyor's laptop) every panel's content stays inside the window: nothing cut at a pane's edge."""
from __future__ import annotations

from PySide6.QtWidgets import QApplication

from app.shell.qt_main_window import PANELS

SCREEN = (1366, 768)
FITTED = (1326, 728)   # the window on a 1366x768 screen (QtMainWindow.fit_to_screen: a 40 px margin)


def _settle() -> None:
    for _ in range(10):
        QApplication.processEvents()


def test_every_plot_fits_its_pane_on_a_1366x768_screen(window):
    """A long plot title made the plot wider than its pane (survey sync, per-view RMSE chart): the right of the
    plot, its last time ticks and bars, was cut off. The title wraps instead; the words stay."""
    from app.widgets.qt_plot import QtPlotWidget
    import pyqtgraph as pg

    seen = []
    for size, (name, _, _, _) in ((size, panel) for size in (FITTED, SCREEN) for panel in PANELS):
        window.resize(*size)
        window.show_panel(name)
        _settle()
        for plot in window.panel(name).findChildren(pg.PlotWidget):
            if not plot.isVisible():
                continue
            assert isinstance(plot, QtPlotWidget), f"{name}: a plot without the fitted title"
            title = plot.plotItem.titleLabel
            seen.append(title.text)
            width = plot.centralWidget.size().width()
            assert width <= plot.viewport().width() + 1, (
                f"{name} at {size}: plot {title.text!r} is {width:.0f} px wide in a {plot.viewport().width()} px pane")
            if title.isVisible():
                assert title.item.boundingRect().height() <= plot.plotItem.layout.itemAt(0, 1).geometry().height() + 1
    assert "Sync: GNSS span (grey), clips (blue; red: not covered)" in seen
    assert any(t.startswith("Per-view RMSE") for t in seen)


def test_the_sync_plot_still_fits_when_its_clips_arrive_after_it_is_shown(qtbot, demo_project_file, monkeypatch):
    """The survey's overview arrives after the panel is on screen: its clip names widen the left axis, and the
    plot (laid out for the narrow axis of an empty plot) ran 55 px past the pane at the window's 1326x728."""
    from app.main import _application
    from app.shell.qt_main_window import QtMainWindow
    from app_waits import wait_for_jobs

    _application()
    window = QtMainWindow()
    monkeypatch.setattr(window, "confirm_unsaved", lambda action: True)
    qtbot.addWidget(window)
    window.resize(*FITTED)
    window.show()
    assert window.open_project(demo_project_file)
    survey = window.panel("survey")
    _settle()
    wait_for_jobs(qtbot, window)
    _settle()
    axis = survey.timeline.getAxis("left")
    assert axis.width() > 80   # "front: front.mp4" beside its bar
    assert survey.timeline.centralWidget.size().width() <= survey.timeline.viewport().width() + 1
    window.context.jobs.cancel()
    assert window.context.jobs.wait(30000)


def test_the_per_view_chart_says_px_and_shows_its_overall_line_label(window):
    """The per-view RMSE axis read "RMSE (mpx)" (pyqtgraph's SI prefix on 0.08 px: megapixels to a reader) and the
    "overall ... px" label of the dashed line ran off the chart's right edge."""
    import pyqtgraph as pg

    window.resize(*SCREEN)
    window.show_panel("calibration")
    panel = window.panel("calibration")
    assert panel.result is not None and panel.result.rmse_px < 0.5   # the demo's calibration, well under 1 px
    _settle()
    axis = panel.chart.getAxis("left")
    assert "(px)" in axis.labelString() and "mpx" not in axis.labelString()
    line = next(i for i in panel.chart.plotItem.items if isinstance(i, pg.InfiniteLine))
    assert line.label.toPlainText() == f"overall {panel.result.rmse_px:.3f} px"
    box = panel.chart.plotItem.vb.sceneBoundingRect()
    label = line.label.sceneBoundingRect()
    assert box.left() - 1 <= label.left() and label.right() <= box.right() + 1, (label, box)


def test_a_long_video_name_keeps_the_calibration_panel_on_a_1366_screen(window, qtbot, small_demo, tmp_path):
    """A user's board video named as cameras and surveyors name them: the selected view's caption (the file
    name, frame, RMSE, roll and tilt) held the window at 1410 px, past a 1366x768 laptop's screen."""
    import shutil

    from app_waits import wait_for_jobs
    from core.project import SetSetting

    video = tmp_path / "2026-12-14_front_main_camera_checkerboard_calibration_take_03.mp4"
    shutil.copy(small_demo.calibration_video, video)
    window.resize(*FITTED)
    window.show_panel("calibration")
    panel = window.panel("calibration")
    window.context.push(SetSetting("calibration", "sources", [video]))
    panel.run_detection()
    wait_for_jobs(qtbot, window)
    _settle()
    assert video.name in panel.frame_caption.text()
    assert window.minimumSizeHint().width() <= SCREEN[0]
    window.resize(*FITTED)
    _settle()
    assert window.width() <= SCREEN[0]
