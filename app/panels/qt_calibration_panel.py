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
    QComboBox, QDoubleSpinBox, QFileDialog, QHBoxLayout, QLabel, QListView, QPushButton, QScrollArea, QSizePolicy,
    QSpinBox, QSplitter, QTabWidget, QTextBrowser, QVBoxLayout, QWidget)

from app.widgets.qt_plot import QtPlotWidget
from app.models.calibration_data import (
    draw_straight_grid, frame_with_corners, make_thumbnails, resolve, run_calibration, save_calibration,
    undistortion_preview)
from app.panels.qt_panel import QtPanel
from app.widgets.qt_calibration_quality import QtCalibrationQuality
from app.widgets.qt_calibration_widgets import QtCoverageGrid, QtHeatMap, QtViewListModel
from app.widgets.qt_image_view import QtImageView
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
        self.file_camera = None   # a CameraModel from an existing calibration file (no board views to show)
        self._survey_frames: dict[tuple[str, float], object] = {}  # (video, mtime) -> its middle frame (BGR)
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
        self.camera_box = QComboBox()
        self.camera_box.setObjectName("calibration_camera")
        self.camera_box.setToolTip("The rig camera this calibration is for: saving links it to that camera")
        self.camera_box.activated.connect(lambda _: self._set("camera", self.camera_box.currentData() or ""))
        use_file = QPushButton("Use a calibration file...")
        use_file.setToolTip("An existing calibration: Georig JSON or OpenCV YAML (camera_matrix, "
                            "distortion_coefficients)")
        use_file.clicked.connect(self._choose_existing)
        self.link_label = QLabel("")
        self.link_label.setObjectName("calibration_link")
        self.link_label.setWordWrap(True)
        self.cols.editingFinished.connect(lambda: self._set("board_cols", self.cols.value()))
        self.rows.editingFinished.connect(lambda: self._set("board_rows", self.rows.value()))
        self.square_mm.editingFinished.connect(lambda: self._set("square_m", self.square_mm.value() / 1000.0))
        self.model_box.activated.connect(lambda _: self._set("model", self.model_box.currentText()))
        self.sources_label.setMinimumWidth(40)
        sources_row = QHBoxLayout()
        sources_row.addWidget(QLabel("camera"))
        sources_row.addWidget(self.camera_box)
        sources_row.addWidget(use_file)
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
        settings_row.addWidget(self.link_label, 1)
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
        preview_outer = QVBoxLayout(preview)
        preview_outer.setContentsMargins(0, 0, 0, 0)
        self.preview_source = QComboBox()
        self.preview_source.setObjectName("calibration_preview_source")
        self.preview_source.addItem("the selected board frame", None)
        self.preview_source.activated.connect(lambda _: self._update_preview())
        source_row = QHBoxLayout()
        source_row.addWidget(QLabel("preview on"))
        source_row.addWidget(self.preview_source, 1)
        preview_outer.addLayout(source_row)
        preview_layout = QHBoxLayout()
        preview_outer.addLayout(preview_layout, 1)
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
        self.frame_caption.setWordWrap(True)
        # The layout ignores its width: an unbroken file name held the window at 1410 px, past a 1366 px screen
        # (the name is cut at the pane's edge; the tooltip holds the whole caption).
        self.frame_caption.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)

        # --- results, coverage, errors ---
        self.results = QTextBrowser()
        self.results.setObjectName("calibration_results")
        self.coverage = QtCoverageGrid()
        self.heat = QtHeatMap()
        self.chart = QtPlotWidget(title="Per-view RMSE (click a bar to exclude or restore that view)")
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
        self.quality = QtCalibrationQuality()  # uncertainty map and next-views hint (issue 15)
        # The verdict and the numbers above, the coverage and uncertainty below on a pane of their own that scrolls
        # when the window is short: at 1366x768 the fixed column left the results three lines.
        diagnostics = QWidget()
        diagnostics_layout = QVBoxLayout(diagnostics)
        diagnostics_layout.setContentsMargins(0, 0, 0, 0)
        diagnostics_layout.addLayout(coverage_row)
        diagnostics_layout.addWidget(self.quality, 1)
        scroll = QScrollArea()
        scroll.setWidget(diagnostics)
        scroll.setWidgetResizable(True)
        scroll.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        scroll.setVerticalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOn)
        # as wide as the pane's content needs beside its scroll bar (the splitter would cut it at the right)
        scroll.setMinimumWidth(diagnostics.minimumSizeHint().width() + scroll.verticalScrollBar().sizeHint().width()
                               + 2 * scroll.frameWidth())
        right = QSplitter(Qt.Orientation.Vertical)
        right.addWidget(self.results)
        right.addWidget(scroll)
        right.setSizes([230, 470])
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
        self.camera_box.clear()
        cameras = self._rig_cameras()
        for name in cameras:
            self.camera_box.addItem(name, name)
        if not cameras:
            self.camera_box.addItem("(no rig yet)", "")
        self.camera_box.setCurrentIndex(max(self.camera_box.findData(cal.camera), 0))
        if cameras and cal.camera not in cameras:
            cal.camera = cameras[0]  # a display default, saved with the next edit
        self.preview_source.blockSignals(True)
        current = self.preview_source.currentData()
        self.preview_source.clear()
        self.preview_source.addItem("the selected board frame", None)
        for video in self.project.export.videos:
            self.preview_source.addItem(f"survey clip {video.name} (middle frame)", str(video))
        self.preview_source.setCurrentIndex(max(self.preview_source.findData(current), 0))
        self.preview_source.blockSignals(False)
        self._show_link()

    def _rig_cameras(self) -> list[str]:
        from core.rig import Rig

        if self.project.rig is None:
            return []
        try:
            return Rig.load(self.project.rig).names
        except GeorigInputError:
            return []

    def _show_link(self) -> None:
        cal = self.project.calibration
        linked = self.project.control_points.calibration
        if linked is None:
            self.link_label.setText("not linked to a camera yet (save it, or use a file)")
        else:
            self.link_label.setText(f"camera <b>{cal.camera or '?'}</b> uses {linked.name}")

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
        self.file_camera = None
        self.last_rmse = {}
        self.selected_label = None
        self._thumbnail_labels = set()
        self.view_model.set_thumbnails([])
        self.view_model.refresh()
        for view in (self.frame_view, self.original_view, self.undistorted_view):
            view.set_image(None)
        self.frame_caption.setText("")
        self._show_setup()
        self._show_result()
        result = self.project.calibration.result
        if result is not None and result.exists():
            self.reopen()
        elif self.project.control_points.calibration is not None and self.project.control_points.calibration.exists():
            self._load_file_camera(self.project.control_points.calibration)

    def on_project_changed(self, topic: str) -> None:
        if topic == "calibration.excluded_views":
            self.resolve_now()
        elif topic.startswith("calibration.") or topic in ("rig", "export.videos", "control_points.calibration"):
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
        vb = self.chart.plotItem.vb
        point = vb.mapSceneToView(event.scenePos())
        heights = [self.last_rmse[label] for label in self._chart_labels]
        index = bar_under_click(point.x(), point.y(), heights, vb.viewPixelSize()[0])
        if index is not None:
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
        self.frame_caption.setToolTip(text)
        self._draw_chart()
        self._update_preview()

    @property
    def camera_model(self):
        """The camera shown: the solved calibration, else the one of an existing file."""
        return self.result.camera if self.result is not None else self.file_camera

    def _update_preview(self) -> None:
        if self.centre_tabs.currentIndex() != 1 or self.camera_model is None:
            return
        video = self.preview_source.currentData()
        if video is not None:
            self._preview_survey_frame(Path(video))
            return
        if self.result is None or self.selected_label is None:
            return
        detection = next(d for d in self.result.detections if d.label == self.selected_label)
        from core.calibration.sources import read_frame_gray
        import cv2

        gray = read_frame_gray(detection.source, detection.frame_index)
        if gray is None:
            return
        self._show_preview(cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR))

    def _show_preview(self, image) -> None:
        self.original_view.set_image(draw_straight_grid(image))
        self.undistorted_view.set_image(draw_straight_grid(undistortion_preview(self.camera_model, image)))

    def _preview_survey_frame(self, video: Path) -> None:
        """The undistortion of a survey clip's middle frame: decoded by a job once per file version."""
        try:
            key = (str(video), video.stat().st_mtime)
        except OSError as exc:
            self.context.show_error("Cannot preview the clip", exc)
            return
        if key in self._survey_frames:
            self._show_preview(self._survey_frames[key])
            return

        def shown(image) -> None:
            self._survey_frames[key] = image
            if self.preview_source.currentData() == str(video):
                self._show_preview(image)

        self.context.jobs.start("Decoding a survey frame", middle_frame, video, key="calibration preview",
                                on_done=shown)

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
                                           labelOpts={"position": 0.98, "anchors": [(1, 1), (1, 1)],
                                                      "color": (0, 0, 0), "fill": (255, 255, 255, 200)}))
        self.chart.setXRange(-0.7, max(len(rows), 1) - 0.3, padding=0)

    def _show_result(self) -> None:
        result = self.result
        self.coverage.set_counts(None if result is None else result.coverage_3x3,
                                 None if result is None else result.image_size)
        self.heat.set_counts(None if result is None else result.heat, None if result is None else result.image_size)
        self.quality.set_result(result)
        self.save_button.setEnabled(result is not None)
        if result is None and self.file_camera is not None:
            self.results.setHtml(camera_html(self.file_camera, self.project.control_points.calibration))
            self._draw_chart()
            return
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
        except (GeorigInputError, OSError) as exc:  # an input's path, a full disk, a read-only folder
            self.context.show_error("Cannot save the calibration", exc)
            return
        if self.project.calibration.result != saved:
            self.context.push(SetSetting("calibration", "result", saved))
        self.link(saved)
        self.context.status.emit(f"saved the calibration to {saved}")

    # --- existing files, and the link to the rig camera ---------------------------------------------------
    def _choose_existing(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "An existing calibration", "",
                                              "Calibrations (*.json *.yml *.yaml *.xml);;All (*)")
        if path:
            self.use_existing(Path(path))

    def use_existing(self, path: Path) -> None:
        """Use an existing calibration for the selected camera (an OpenCV YAML is converted to Georig JSON
        beside the project; the original is left as it is)."""
        from core.calibration.formats import import_calibration
        from core.project.survey import camera_frame_size

        camera = self.project.calibration.camera or "camera"
        folder = self.project.path.parent if self.project.path else path.parent
        target = free_calibration_path(folder, camera)
        try:   # a YAML that states no image size describes this camera's frames: its videos say their size
            linked = import_calibration(path, target, camera_frame_size(self.project.export.videos, camera))
        except (GeorigInputError, OSError) as exc:
            self.context.show_error("Cannot use this calibration", exc)
            return
        self.result = None
        self._load_file_camera(linked)
        self.link(linked)

    def _load_file_camera(self, path: Path) -> None:
        from core.camera import CameraModel

        try:
            self.file_camera = CameraModel.load(path)
        except GeorigInputError as exc:
            self.file_camera = None
            self.context.show_error("Cannot read the calibration", exc)
        self._show_result()

    def link(self, path: Path) -> None:
        """Make `path` the calibration of the selected rig camera (written into the rig file) and of the
        control points."""
        from core.rig import Rig

        camera = self.project.calibration.camera
        if self.project.rig is not None and camera:
            try:
                rig = Rig.load(self.project.rig)
                rig.camera(camera).calibration = Path(path).resolve()
                rig.save(self.project.rig)
            except (GeorigInputError, OSError) as exc:
                self.context.show_error("Cannot link the calibration to the rig", exc)
            else:
                self.project.notify("rig")
        if self.project.control_points.calibration != path:
            self.context.push(SetSetting("control_points", "calibration", Path(path)))
        self._show_link()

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


# A click picks a bar within this many screen pixels: a long board video's 600 bars are under a pixel wide.
BAR_PICK_PX = 3.0


def bar_under_click(x: float, y: float, heights: list[float], units_per_px: float) -> int | None:
    """The bar of the per-view chart (bar i at x = i, 0.8 wide, `heights[i]` tall) a click at (x, y) in the plot's
    coordinates means: the nearest bar within BAR_PICK_PX pixels (or its own 0.45) that reaches the click's
    height, the taller of two as near, as a column of pixels shows the tallest of the bars it holds; None when no
    bar is there."""
    reach = max(0.45, BAR_PICK_PX * abs(units_per_px))
    near = [i for i in range(max(0, int(np.floor(x - reach))), min(len(heights), int(np.ceil(x + reach)) + 1))
            if abs(i - x) <= reach and heights[i] >= y]
    return min(near, key=lambda i: (abs(i - x), -heights[i])) if near else None


def free_calibration_path(folder: Path, camera: str) -> Path:
    """Where an imported calibration goes: `<camera>.calib.json`, or `<camera>.imported.calib.json`,
    `<camera>.imported_2.calib.json`, ... when that exists: an import replaced the camera's board calibration
    saved under the same name (its views and diagnostics lost)."""
    names = [f"{camera}.calib.json", f"{camera}.imported.calib.json"]
    names += [f"{camera}.imported_{n}.calib.json" for n in range(2, 1000)]
    return next(folder / name for name in names if not (folder / name).exists())


def middle_frame(video: Path, progress=None):
    """The middle frame of a clip (BGR), for the undistortion preview on the survey's own images."""
    from core.video.reader import iter_frames, probe

    index = probe(video).frame_count // 2
    for frame in iter_frames(video, keep=[index], progress=progress):
        return frame.image
    raise GeorigInputError("no frame could be decoded", video)


def camera_html(camera, path: Path | None) -> str:
    """An existing calibration file's camera (no board views to show)."""
    names = ["k1", "k2", "p1", "p2", "k3"] if camera.model == "pinhole" else ["k1", "k2", "k3", "k4"]
    rows = "".join(f"<tr><td>{n}</td><td align='right'>{v:.5f}</td></tr>" for n, v in zip(names, camera.dist))
    return (f"<h3 style='margin:0'>Calibration from a file</h3><p>{html.escape(str(path or ''))}<br>"
            f"<b>{camera.model}</b> {camera.image_size[0]}x{camera.image_size[1]}: fx {camera.fx:.2f}, fy "
            f"{camera.fy:.2f}, cx {camera.cx:.2f}, cy {camera.cy:.2f}</p><table cellspacing='4'>{rows}</table>"
            "<p>No board views: the file has no per-view corners. Check the lens on the survey's own frames in "
            "the undistortion preview.</p>")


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
