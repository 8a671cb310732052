"""Calibration panel: candidate frames with their status, the selected frame with colour-coded corner rows
(Fig. 2a), 3x3 coverage and heat map (Fig. 2b), a per-view error chart where a click excludes or restores a view
and re-solves, the results (K, distortion, 1-sigma, RMSE, coverage, health, verdict), the undistortion preview
beside the original with straight lines to judge it (Fig. 2c), and save.
"""
from __future__ import annotations

import html
from pathlib import Path

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QSize, Qt
from PySide6.QtWidgets import (
    QComboBox, QDoubleSpinBox, QFileDialog, QHBoxLayout, QLabel, QListView, QPushButton, QSpinBox, QSplitter,
    QTabWidget, QTextBrowser, QVBoxLayout, QWidget)

from app.calibration_data import (
    draw_straight_grid, frame_with_corners, make_thumbnails, resolve, run_calibration, save_calibration,
    undistortion_preview)
from app.qt_calibration_quality import QtCalibrationQuality
from app.qt_calibration_widgets import QtCoverageGrid, QtHeatMap, QtViewListModel
from app.qt_image_view import QtImageView
from app.qt_panel import QtPanel
from core.calibration.pipeline import reopen_calibration
from core.errors import GeorigInputError
from core.project import SetSetting, SetViewExcluded

SOLVE_KEY = "calibration solve"
SEVERITY_COLOURS = {"error": "#c00000", "warning": "#b36b00", "info": "#555555"}
VERDICT_COLOURS = {"good": "#0a8a0a", "fair": "#b36b00", "poor": "#c00000"}


class QtCalibrationPanel(QtPanel):
    name = "calibration"
    title = "Calibration"

    def __init__(self, context, parent=None):
        super().__init__(context, parent)
        self.result = None
        self.selected_label: str | None = None
        self.last_rmse: dict[str, float] = {}
        self._chart_labels: list[str] = []
        self._thumbnail_labels: set[str] = set()

        # --- top bar ---
        self.sources_label = QLabel("")
        add = QPushButton("Board images or video...")
        add.clicked.connect(self._choose_sources)
        add_folder = QPushButton("Image folder...")
        add_folder.clicked.connect(self._choose_folder)
        self.cols = QSpinBox(minimum=2, maximum=50)
        self.rows = QSpinBox(minimum=2, maximum=50)
        self.square_mm = QDoubleSpinBox(minimum=0.1, maximum=1000.0, decimals=2, suffix=" mm")
        self.model_box = QComboBox()
        self.model_box.addItems(["pinhole", "fisheye", "auto"])
        self.run_button = QPushButton("Detect and calibrate")
        self.run_button.clicked.connect(self.run_detection)
        self.save_button = QPushButton("Save calibration...")
        self.save_button.clicked.connect(self._choose_save)
        self.cols.editingFinished.connect(lambda: self._set("board_cols", self.cols.value()))
        self.rows.editingFinished.connect(lambda: self._set("board_rows", self.rows.value()))
        self.square_mm.editingFinished.connect(lambda: self._set("square_m", self.square_mm.value() / 1000.0))
        self.model_box.activated.connect(lambda _: self._set("model", self.model_box.currentText()))
        self.sources_label.setMinimumWidth(40)
        sources_row = QHBoxLayout()
        sources_row.addWidget(add)
        sources_row.addWidget(add_folder)
        sources_row.addWidget(self.sources_label, 1)
        top = QVBoxLayout()
        top.addLayout(sources_row)
        settings_row = QHBoxLayout()
        for text, widget in (("board", self.cols), ("x", self.rows), ("square", self.square_mm),
                             ("model", self.model_box)):
            settings_row.addWidget(QLabel(text))
            settings_row.addWidget(widget)
        settings_row.addWidget(self.run_button)
        settings_row.addWidget(self.save_button)
        settings_row.addStretch(1)
        top.addLayout(settings_row)

        # --- thumbnails ---
        self.view_model = QtViewListModel(self)
        self.view_list = QListView()
        self.view_list.setObjectName("calibration_views")
        self.view_list.setModel(self.view_model)
        self.view_list.setViewMode(QListView.ViewMode.ListMode)
        self.view_list.setIconSize(QSize(112, 84))
        self.view_list.setSpacing(2)
        self.view_list.setUniformItemSizes(True)
        self.view_list.selectionModel().currentChanged.connect(
            lambda current, previous: self.select_view(self.view_model.label(current.row()))
            if current.isValid() else None)

        # --- frame and preview ---
        self.frame_view = QtImageView()
        self.original_view = QtImageView()
        self.undistorted_view = QtImageView()
        preview = QWidget()
        preview_layout = QHBoxLayout(preview)
        preview_layout.setContentsMargins(0, 0, 0, 0)
        for title, view in (("original", self.original_view), ("undistorted", self.undistorted_view)):
            column = QVBoxLayout()
            column.addWidget(QLabel(title))
            column.addWidget(view, 1)
            preview_layout.addLayout(column)
        self.centre_tabs = QTabWidget()
        self.centre_tabs.addTab(self.frame_view, "Detected corners")
        self.centre_tabs.addTab(preview, "Undistortion preview")
        self.centre_tabs.currentChanged.connect(lambda _: self._update_preview())
        self.frame_caption = QLabel("")

        # --- results, coverage, errors ---
        self.results = QTextBrowser()
        self.results.setObjectName("calibration_results")
        self.coverage = QtCoverageGrid()
        self.heat = QtHeatMap()
        self.chart = pg.PlotWidget(title="Per-view RMSE (click a bar to exclude or restore that view)")
        self.chart.setLabel("left", "RMSE", units="px")
        self.chart.setLabel("bottom", "view")
        self.chart.setMouseEnabled(x=False, y=False)
        self.chart.scene().sigMouseClicked.connect(self._on_chart_click)
        self.chart.setMinimumHeight(180)

        left = QWidget()
        left_layout = QVBoxLayout(left)
        left_layout.setContentsMargins(0, 0, 0, 0)
        left_layout.addWidget(QLabel("Candidate frames"))
        left_layout.addWidget(self.view_list)
        centre = QWidget()
        centre_layout = QVBoxLayout(centre)
        centre_layout.setContentsMargins(0, 0, 0, 0)
        centre_layout.addWidget(self.centre_tabs, 3)
        centre_layout.addWidget(self.frame_caption)
        centre_layout.addWidget(self.chart, 2)
        coverage_row = QHBoxLayout()
        coverage_row.addWidget(self.coverage)
        coverage_row.addWidget(self.heat)
        right = QWidget()
        right_layout = QVBoxLayout(right)
        right_layout.setContentsMargins(0, 0, 0, 0)
        right_layout.addWidget(self.results, 3)
        right_layout.addLayout(coverage_row, 2)
        self.quality = QtCalibrationQuality()  # uncertainty map and next-views hint (issue 15)
        right_layout.addWidget(self.quality, 2)
        splitter = QSplitter(Qt.Orientation.Horizontal)
        splitter.addWidget(left)
        splitter.addWidget(centre)
        splitter.addWidget(right)
        splitter.setSizes([250, 700, 440])
        layout = QVBoxLayout(self)
        layout.addLayout(top)
        layout.addWidget(splitter, 1)
        self._show_setup()
        self._show_result()

    # --- settings (undoable) ------------------------------------------------------------------------------
    def _set(self, name: str, value) -> None:
        if self.project.get_setting("calibration", name) != value:
            self.context.push(SetSetting("calibration", name, value))

    def _show_setup(self) -> None:
        cal = self.project.calibration
        self.cols.setValue(cal.board_cols)
        self.rows.setValue(cal.board_rows)
        self.square_mm.setValue(cal.square_m * 1000.0)
        self.model_box.setCurrentText(cal.model)
        names = ", ".join(p.name for p in cal.sources) or "no board images or video yet"
        self.sources_label.setText(names)

    def _choose_sources(self) -> None:
        files, _ = QFileDialog.getOpenFileNames(
            self, "Board images or videos", "",
            "Images and videos (*.jpg *.jpeg *.png *.tif *.tiff *.bmp *.mp4 *.mov *.mkv *.avi);;All (*)")
        if files:
            self.context.push(SetSetting("calibration", "sources", [Path(f) for f in files]))

    def _choose_folder(self) -> None:
        folder = QFileDialog.getExistingDirectory(self, "Folder of board images")
        if folder:
            self.context.push(SetSetting("calibration", "sources", [Path(folder)]))

    # --- project ------------------------------------------------------------------------------------------
    def on_project_replaced(self) -> None:
        self.result = None
        self.last_rmse = {}
        self.selected_label = None
        self._thumbnail_labels = set()
        self.view_model.set_thumbnails([])
        self._show_setup()
        self._show_result()
        if self.project.calibration.result is not None and self.project.calibration.result.exists():
            self.reopen()

    def on_project_changed(self, topic: str) -> None:
        if topic == "calibration.excluded_views":
            self.resolve_now()
        elif topic.startswith("calibration."):
            self._show_setup()

    def reopen(self) -> None:
        cal = self.project.calibration
        self.context.jobs.start("Re-solving the saved calibration", reopen_calibration, cal.result,
                                set(cal.excluded_views), None, key=SOLVE_KEY, on_done=self._on_result)

    def run_detection(self) -> None:
        cal = self.project.calibration
        if not cal.sources:
            self.context.show_error("Cannot calibrate", GeorigInputError(
                "choose board images or a board video first"))
            return
        self.context.jobs.start("Detecting the board and calibrating", run_calibration, list(cal.sources),
                                (cal.board_cols, cal.board_rows), cal.square_m, cal.model, set(cal.excluded_views),
                                key=SOLVE_KEY, on_done=self._on_result)

    def resolve_now(self) -> None:
        if self.result is None:
            return
        self.context.jobs.start("Re-solving the calibration", resolve, self.result,
                                set(self.project.calibration.excluded_views), key=SOLVE_KEY, on_done=self._on_result)

    def _on_result(self, result) -> None:
        self.result = result
        for view in result.views:
            if view.rmse_px is not None:
                self.last_rmse[view.label] = view.rmse_px
        self.view_model.refresh()
        self._show_result()
        labels = {d.label for d in result.detections}
        if labels != self._thumbnail_labels:
            self._thumbnail_labels = labels
            self.context.jobs.start("Thumbnails", make_thumbnails, list(result.detections), key="thumbnails",
                                    on_done=self.view_model.set_thumbnails)
        if self.selected_label is None or self.selected_label not in labels:
            used = [v.label for v in result.views if v.status == "used"]
            self.select_view(used[0] if used else result.views[0].label)
        else:
            self.select_view(self.selected_label, force=True)

    # --- exclusion ----------------------------------------------------------------------------------------
    def toggle_view(self, label: str) -> None:
        """Exclude a used view or restore an excluded one (undoable); the solve re-runs."""
        excluded = label in self.project.calibration.excluded_views
        self.context.push(SetViewExcluded(label, not excluded))

    def _on_chart_click(self, event) -> None:
        if not self._chart_labels:
            return
        point = self.chart.plotItem.vb.mapSceneToView(event.scenePos())
        index = int(round(point.x()))
        if 0 <= index < len(self._chart_labels) and abs(point.x() - index) <= 0.45:
            self.toggle_view(self._chart_labels[index])

    # --- selection ----------------------------------------------------------------------------------------
    def select_view(self, label: str, force: bool = False) -> None:
        if self.result is None or (label == self.selected_label and not force):
            return
        self.selected_label = label
        labels = [v.label for v in self.result.views]
        if label in labels:
            row = labels.index(label)
            index = self.view_model.index(row)
            if self.view_list.currentIndex() != index:
                self.view_list.setCurrentIndex(index)
        detection = next(d for d in self.result.detections if d.label == label)
        view = self.result.views[labels.index(label)]
        image = frame_with_corners(detection, self.result.board_size)
        self.frame_view.set_image(image)
        self._frame_image = image
        text = f"<b>{html.escape(label)}</b>: {view.status}"
        if view.rmse_px is not None:
            text += f", RMSE {view.rmse_px:.3f} px, roll {view.roll_deg:.0f} deg, tilt {view.tilt_deg:.0f} deg"
        if view.reason:
            text += f" ({html.escape(view.reason)})"
        self.frame_caption.setText(text)
        self._draw_chart()
        self._update_preview()

    def _update_preview(self) -> None:
        if self.result is None or self.centre_tabs.currentIndex() != 1 or self.selected_label is None:
            return
        detection = next(d for d in self.result.detections if d.label == self.selected_label)
        from core.calibration.sources import read_frame_gray
        import cv2

        gray = read_frame_gray(detection.source, detection.frame_index)
        if gray is None:
            return
        image = cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
        self.original_view.set_image(draw_straight_grid(image))
        self.undistorted_view.set_image(draw_straight_grid(undistortion_preview(self.result.camera, image)))

    # --- results ------------------------------------------------------------------------------------------
    def _draw_chart(self) -> None:
        self.chart.clear()
        result = self.result
        if result is None:
            self._chart_labels = []
            return
        rows = [v for v in result.views if v.status in ("used", "excluded") and v.label in self.last_rmse]
        self._chart_labels = [v.label for v in rows]
        heights = [self.last_rmse[v.label] for v in rows]
        brushes = []
        for v in rows:
            if v.label == self.selected_label:
                brushes.append(pg.mkBrush(45, 108, 223))
            elif v.status == "excluded":
                brushes.append(pg.mkBrush(190, 190, 190))
            elif self.last_rmse[v.label] > 2.0 * result.rmse_px:
                brushes.append(pg.mkBrush(230, 80, 60))
            else:
                brushes.append(pg.mkBrush(90, 170, 90))
        if rows:
            self.chart.addItem(pg.BarGraphItem(x=np.arange(len(rows)), height=heights, width=0.8, brushes=brushes,
                                               pen=pg.mkPen(None)))
        self.chart.addItem(pg.InfiniteLine(result.rmse_px, angle=0, pen=pg.mkPen((0, 0, 0), width=1.5,
                                                                                 style=Qt.PenStyle.DashLine),
                                           label=f"overall {result.rmse_px:.3f} px",
                                           labelOpts={"position": 0.95, "color": (0, 0, 0)}))
        self.chart.setXRange(-0.7, max(len(rows), 1) - 0.3, padding=0)

    def _show_result(self) -> None:
        result = self.result
        self.coverage.set_counts(None if result is None else result.coverage_3x3,
                                 None if result is None else result.image_size)
        self.heat.set_counts(None if result is None else result.heat, None if result is None else result.image_size)
        self.quality.set_result(result)
        self.save_button.setEnabled(result is not None)
        if result is None:
            self.results.setHtml("<p>No calibration yet. Choose board images or a board video, set the board "
                                 "(inner corners) and square size, and run <b>Detect and calibrate</b>.</p>")
            self._draw_chart()
            return
        self.results.setHtml(results_html(result))
        self._draw_chart()

    def _choose_save(self) -> None:
        default = str(self.project.calibration.result or "calibration.json")
        path, _ = QFileDialog.getSaveFileName(self, "Save calibration", default, "Calibration (*.json)")
        if path:
            self.save_to(Path(path))

    def save_to(self, path: Path) -> None:
        if self.result is None:
            return
        try:
            saved = save_calibration(self.result, path)
        except OSError as exc:
            self.context.show_error("Cannot save the calibration", exc)
            return
        if self.project.calibration.result != saved:
            self.context.push(SetSetting("calibration", "result", saved))
        self.context.status.emit(f"saved the calibration to {saved}")

    def prepare_screenshot(self) -> None:
        """Show the used view whose board covers the most of the image (the clearest corner rows)."""
        if self.result is None:
            return
        self.centre_tabs.setCurrentIndex(0)
        used = {v.label for v in self.result.views if v.status == "used"}
        areas = {d.label: float(np.prod(np.ptp(d.corners, axis=0))) for d in self.result.detections
                 if d.label in used}
        if areas:
            self.select_view(max(areas, key=areas.get), force=True)


def results_html(result) -> str:
    """K, distortion, 1-sigma, RMSE, coverage, cross-validation, health flags and verdict, as HTML."""
    camera, std = result.camera, result.std

    def value(name: str, number: float, digits: int = 3) -> str:
        sigma = std.get(name)
        fixed = name in result.fixed
        suffix = " (fixed)" if fixed else (f" &plusmn; {sigma:.{digits}f}" if sigma is not None and
                                           np.isfinite(sigma) else "")
        return f"<tr><td>{name}</td><td align='right'>{number:.{digits}f}</td><td>{suffix}</td></tr>"

    names = ["k1", "k2", "p1", "p2", "k3"] if camera.model == "pinhole" else ["k1", "k2", "k3", "k4"]
    rows = [value("fx", camera.fx, 2), value("fy", camera.fy, 2), value("cx", camera.cx, 2),
            value("cy", camera.cy, 2)]
    rows += [value(n, float(d), 5) for n, d in zip(names, camera.dist)]
    verdict_colour = VERDICT_COLOURS.get(result.verdict.split()[0].lower() if result.verdict else "", "#333")
    health = "".join(
        f"<li style='color:{SEVERITY_COLOURS.get(h.get('severity', 'info'), '#333')}'>"
        f"<b>{html.escape(h.get('severity', ''))}</b> {html.escape(h.get('message', ''))}</li>"
        for h in result.health) or "<li>no issues</li>"
    rejections = ", ".join(f"{k}: {v}" for k, v in result.rejection_counts().items()) or "none"
    cv = "not computed" if result.cross_validation_px is None else f"{result.cross_validation_px:.3f} px"
    return (
        f"<h3 style='margin:0'>Verdict: <span style='color:{verdict_colour}'>{html.escape(result.verdict)}</span></h3>"
        f"<p><b>{camera.model}</b> {result.image_size[0]}x{result.image_size[1]}, board "
        f"{result.board_size[0]}x{result.board_size[1]} at {1000 * result.square_m:.1f} mm"
        f"{' (' + html.escape(result.model_reason) + ')' if result.model_reason else ''}<br>"
        f"RMSE <b>{result.rmse_px:.3f} px</b> over {result.n_used} views ({result.n_found} with a board of "
        f"{len(result.detections)} candidates); coverage <b>{result.coverage_percent:.0f} %</b>; "
        f"cross-validation {cv}<br>rejected/excluded: {html.escape(rejections)}</p>"
        f"<table cellspacing='4'>{''.join(rows)}</table><p><b>Health</b></p><ul>{health}</ul>")
