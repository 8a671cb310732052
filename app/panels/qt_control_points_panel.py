"""Control-point panel: click GCPs in a frame (zoom and pan for pixel precision), the pose solved live, residual
vectors on the image, the GCP table, the paper's health table (Fig. 3) and a per-frame table; outliers in red.

Select a GCP in the table, click the image to place its mark (the selection then moves to the next unmarked
GCP); drag a mark to move it; select it and press Delete to remove it. Every edit goes through the undo stack.
"""
from __future__ import annotations

import html
from pathlib import Path

import cv2
import numpy as np
from PySide6.QtCore import QPointF, QRectF, QSize, Qt
from PySide6.QtGui import QBrush, QColor, QFont, QFontMetricsF, QIcon, QKeySequence, QPainter, QPen, QPixmap, QShortcut
from PySide6.QtWidgets import (
    QAbstractItemView, QCheckBox, QFileDialog, QGraphicsItem, QGraphicsLineItem, QGraphicsRectItem, QGraphicsSimpleTextItem, QHBoxLayout,
    QHeaderView, QLabel, QListWidget, QListWidgetItem, QPushButton, QSplitter, QTableView, QTabWidget, QVBoxLayout, QWidget)

from app.models.control_points_data import ControlPointBook, choose_frames, gcp_strip, marks_from_csv
from app.models.label_layout import place_labels
from app.widgets.qt_image_view import QtImageView, pixel_from_scene, scene_from_pixel
from app.panels.qt_panel import QtPanel
from app.models.qt_table_model import Column, QtRecordTableModel
from core.errors import GeorigInputError
from core.pose.pnp import STATUS_OUTLIER
from core.project import DeleteMark, Mark, Project, ReplaceMarks, SetMark, SetSetting

RESIDUAL_SCALE = 20.0  # residual vectors are drawn this many times longer than they are
OK_COLOUR = QColor(0, 200, 0)
OUTLIER_COLOUR = QColor(255, 40, 40)
UNSOLVED_COLOUR = QColor(0, 170, 255)
PREDICTED_COLOUR = QColor(255, 210, 0)
STRIP_ICON_PX = 96
STRIP_KEY = "gcp strip"
BOOK_KEY = "control points"


class QtMarkItem(QGraphicsItem):
    """A mark: a cross in a circle of constant screen size, draggable; reports its move when released."""

    RADIUS = 9.0

    def __init__(self, panel: "QtControlPointsPanel", mark: Mark, colour: QColor):
        super().__init__()
        self.panel, self.mark, self.colour = panel, mark, colour
        self.setFlags(QGraphicsItem.GraphicsItemFlag.ItemIsMovable | QGraphicsItem.GraphicsItemFlag.ItemIsSelectable
                      | QGraphicsItem.GraphicsItemFlag.ItemIgnoresTransformations)
        self.setPos(scene_from_pixel(mark.u, mark.v))
        self.setZValue(10)
        self.setCursor(Qt.CursorShape.SizeAllCursor)
        self.setToolTip(f"{mark.point_id} at ({mark.u:.2f}, {mark.v:.2f}) px")

    def boundingRect(self) -> QRectF:
        r = self.RADIUS + 2
        return QRectF(-r, -r, 2 * r, 2 * r)

    def paint(self, painter: QPainter, option, widget=None) -> None:
        pen = QPen(QColor(255, 255, 255) if self.isSelected() else self.colour, 2.0)
        painter.setPen(pen)
        painter.setBrush(Qt.BrushStyle.NoBrush)
        r = self.RADIUS
        painter.drawEllipse(QPointF(0, 0), r, r)
        painter.drawLine(QPointF(-r, 0), QPointF(-2, 0))
        painter.drawLine(QPointF(2, 0), QPointF(r, 0))
        painter.drawLine(QPointF(0, -r), QPointF(0, -2))
        painter.drawLine(QPointF(0, 2), QPointF(0, r))

    def mouseReleaseEvent(self, event) -> None:
        super().mouseReleaseEvent(event)
        u, v = pixel_from_scene(self.pos())
        if abs(u - self.mark.u) > 1e-6 or abs(v - self.mark.v) > 1e-6:
            self.panel.move_mark(self.mark, u, v)


class QtControlPointsPanel(QtPanel):
    name = "control_points"
    title = "Control points"

    def __init__(self, context, parent=None):
        super().__init__(context, parent)
        self.book = ControlPointBook()
        self.current_image: str | None = None
        self.active_gcp: str | None = None
        self._strip_gcp: str | None = None
        self.strip_frames: list = []
        self.measured_from = None   # core.measure.provenance.Provenance of the points shown in the accuracy tab
        self._image_cache: tuple[Path, np.ndarray] | None = None
        self._overlay = []

        self.image_list = QListWidget()
        self.image_list.setObjectName("cp_images")
        self.image_list.setMinimumWidth(140)
        self.image_list.setMaximumWidth(190)
        self.image_list.currentTextChanged.connect(self._on_image_chosen)
        self.view = QtImageView()
        self.view.pixel_clicked.connect(self.place_mark)
        self.view.zoomed.connect(lambda _: self._draw_overlay())   # labels are laid out at the screen's scale
        self.view.pixel_hovered.connect(lambda u, v: self.cursor_label.setText(f"u {u:8.2f}  v {v:8.2f} px"))
        self.pose_label = QLabel("")
        self.pose_label.setWordWrap(True)
        self.pose_label.setObjectName("cp_pose")
        self.cursor_label = QLabel("")
        self.cursor_label.setStyleSheet("font-family: monospace;")
        self.messages = QLabel("")
        self.messages.setWordWrap(True)
        self.messages.setStyleSheet("color: #b00;")

        self.gcp_model = QtRecordTableModel([
            Column("GCP", lambda r: r["id"]), Column("role", lambda r: r["role"],
                                                     tooltip="control: used for the pose; check: only assessed"),
            Column("res (px)", lambda r: r["residual"], "{:.2f}",
                   "distance between the mark and the GCP reprojected by the pose (leave-one-out for outliers; "
                   "for a check point the independent reprojection error)"),
            Column("res (m)", lambda r: r["residual_m"], "{:.3f}",
                   "the pixel residual as metres across the line of sight at the GCP's distance"),
            Column("status", lambda r: r["status"]),
            Column("u (px)", lambda r: r["u"], "{:.2f}"), Column("v (px)", lambda r: r["v"], "{:.2f}"),
            Column("E (m)", lambda r: r["E"], "{:.3f}"), Column("N (m)", lambda r: r["N"], "{:.3f}"),
            Column("h (m)", lambda r: r["h"], "{:.3f}")], self._gcp_rows, status=lambda r: r["status"])
        self.health_model = QtRecordTableModel([
            Column("point", lambda r: r["id"]), Column("observations", lambda r: r["observations"]),
            Column("mean error (px)", lambda r: r["mean_error_px"], "{:.2f}"),
            Column("RMS error (px)", lambda r: r["rms_error_px"], "{:.2f}"),
            Column("outliers", lambda r: r["outliers"]), Column("status", lambda r: r["status"])],
            lambda: self._health, status=lambda r: r["status"])
        self.frames_model = QtRecordTableModel([
            Column("image", lambda s: s.name), Column("marks", lambda s: len(self.project.marks_in(s.name))),
            Column("used", lambda s: s.pose.n_used if s.pose else None),
            Column("RMSE (px)", lambda s: s.pose.rmse_px if s.pose else None, "{:.2f}"),
            Column("sigma E/N/H (cm)", lambda s: self._sigma_text(s)),
            Column("omega/phi/kappa (deg)", lambda s: self._opk_text(s)),
            Column("status", lambda s: (s.pose.status if s.pose else "") or s.problem),
            Column("problem", lambda s: s.problem)],
            lambda: list(self.book.images.values()),
            status=lambda s: "OK" if s.pose is not None and not s.problem else "REJECTED" if s.problem else "")
        self._health: list[dict] = []

        self.gcp_table = self._table(self.gcp_model, "cp_gcp_table")
        self.gcp_table.selectionModel().currentRowChanged.connect(self._on_gcp_selected)
        self.health_table = self._table(self.health_model, "cp_health_table")
        self.frames_table = self._table(self.frames_model, "cp_frames_table")
        self.frames_table.doubleClicked.connect(
            lambda index: self.select_image(self.frames_model.row_object(index.row()).name))
        tabs = QTabWidget()
        tabs.addTab(self.gcp_table, "This frame")
        tabs.addTab(self.health_table, "Point health")
        tabs.addTab(self.frames_table, "Frames")
        self.tabs = tabs
        self._add_accuracy_tab()
        from app.panels.qt_mark_proposals import QtMarkProposals  # "Find in other frames" (core.marks)

        self.proposals = QtMarkProposals(self)
        self.tabs.addTab(self.proposals, "Find in other frames")

        import_gcps = QPushButton("GCPs...")
        import_gcps.setToolTip("Import control points: id,easting,northing,height or id,lat,lon,height")
        import_gcps.clicked.connect(self._choose_gcps)
        self.role_button = QPushButton("Control / check")
        self.role_button.setObjectName("cp_role")
        self.role_button.setToolTip("Switch the selected GCP between control (used for poses and the rig) and "
                                    "check (only assessed, in the accuracy report)")
        self.role_button.clicked.connect(self.toggle_role)
        frames_button = QPushButton("Frames...")
        frames_button.setObjectName("cp_frames_button")
        frames_button.setToolTip("Frames of an export to click: every Nth, or where the GCPs should be in view")
        frames_button.clicked.connect(self._choose_frames)
        import_marks = QPushButton("Import marks...")
        import_marks.clicked.connect(self._choose_marks)
        export_marks = QPushButton("Export marks...")
        export_marks.clicked.connect(self._export_marks)
        self.rig_button = QPushButton("Solve rig...")
        self.rig_button.setToolTip("Boresight, lever arm and clock offset from marks in exported frames")
        self.rig_button.clicked.connect(self.solve_rig)
        self.fix_lever = QCheckBox("fix lever arm")
        self.fix_lever.setObjectName("cp_fix_lever")
        self.fix_lever.setToolTip("Keep the rig's measured lever arm; solve the boresight and the clock offset only "
                                  "(georig rig solve --fix-lever)")
        buttons = QVBoxLayout()
        for group in ((import_gcps, self.role_button, frames_button),
                      (import_marks, export_marks, self.rig_button, self.fix_lever)):
            row = QHBoxLayout()
            for button in group:
                row.addWidget(button)
            row.addStretch(1)
            buttons.addLayout(row)

        left = QWidget()
        left_layout = QVBoxLayout(left)
        left_layout.setContentsMargins(0, 0, 0, 0)
        left_layout.addWidget(QLabel("Frames"))
        left_layout.addWidget(self.image_list)
        centre = QWidget()
        centre_layout = QVBoxLayout(centre)
        centre_layout.setContentsMargins(0, 0, 0, 0)
        centre_layout.addWidget(self.view, 1)
        self.strip_label = QLabel("")
        self.strip_label.setObjectName("cp_strip_label")
        self.strip_label.setWordWrap(True)
        self.strip = QListWidget()
        self.strip.setObjectName("cp_strip")
        self.strip.setViewMode(QListWidget.ViewMode.IconMode)
        self.strip.setFlow(QListWidget.Flow.LeftToRight)
        self.strip.setWrapping(False)
        self.strip.setIconSize(QSize(STRIP_ICON_PX, STRIP_ICON_PX))
        self.strip.setFixedHeight(STRIP_ICON_PX + 40)
        self.strip.itemClicked.connect(lambda item: self.select_image(item.data(Qt.ItemDataRole.UserRole)))
        centre_layout.addWidget(self.strip_label)
        centre_layout.addWidget(self.strip)
        hint = QLabel("Click: place the selected GCP. Drag: move. Delete: remove. Wheel: zoom. Right drag: pan. "
                      f"Residual vectors x{RESIDUAL_SCALE:.0f} (outliers x1).")
        hint.setStyleSheet("color: #555;")
        hint.setWordWrap(True)
        row = QHBoxLayout()
        row.addWidget(hint, 1)
        row.addWidget(self.cursor_label)
        centre_layout.addLayout(row)
        right = QWidget()
        right_layout = QVBoxLayout(right)
        right_layout.setContentsMargins(0, 0, 0, 0)
        right_layout.addLayout(buttons)
        right_layout.addWidget(self.pose_label)
        right_layout.addWidget(tabs, 1)
        right_layout.addWidget(self.messages)
        splitter = QSplitter(Qt.Orientation.Horizontal)
        splitter.addWidget(left)
        splitter.addWidget(centre)
        splitter.addWidget(right)
        splitter.setSizes([170, 760, 510])
        self.splitter = splitter
        # the measured points (plan, statement, tables) need room: the image gives some up while they show
        tabs.currentChanged.connect(lambda index: splitter.setSizes(
            [150, 520, 700] if tabs.widget(index) is tabs.widget(tabs.count() - 1) else [170, 760, 510]))
        layout = QVBoxLayout(self)
        layout.addWidget(splitter)
        delete = QShortcut(QKeySequence.StandardKey.Delete, self.view)
        delete.activated.connect(self.delete_selected_mark)
        backspace = QShortcut(QKeySequence(Qt.Key.Key_Backspace), self.view)
        backspace.activated.connect(self.delete_selected_mark)

    def _add_accuracy_tab(self) -> None:
        """The measured points (`app.panels.qt_accuracy_panel`) as a tab: the marked GCPs intersected from the
        exported frames' poses and assessed against their surveyed coordinates (the check points, when the
        project has some); a banner says when the rig or the export changed since (the points are stale)."""
        from app.panels.qt_accuracy_panel import QtAccuracyPanel

        self.accuracy_panel = QtAccuracyPanel()
        self.measure_button = QPushButton("Measure the marked points")
        self.measure_button.setObjectName("cp_measure")
        self.measure_button.setToolTip("Intersect each marked GCP's rays from the exported frames and compare "
                                       "with the survey")
        self.measure_button.clicked.connect(self.measure_points)
        self.stale_label = QLabel("")
        self.stale_label.setObjectName("cp_stale")
        self.stale_label.setWordWrap(True)
        tab = QWidget()
        tab_layout = QVBoxLayout(tab)
        tab_layout.setContentsMargins(0, 0, 0, 0)
        row = QHBoxLayout()
        row.addWidget(self.measure_button)
        row.addWidget(self.stale_label, 1)
        tab_layout.addLayout(row)
        tab_layout.addWidget(self.accuracy_panel, 1)
        self.tabs.addTab(tab, "Measured points")

    def _accuracy_folder(self) -> Path:
        base = self.project.path.parent if self.project.path else Path.cwd()
        return base / "accuracy"

    def _provenance_now(self):
        from app.jobs.measure_job import frames_csv_for
        from core.measure.provenance import Provenance

        try:
            frames_csv = frames_csv_for(self.project.control_points.images)
        except GeorigInputError:
            frames_csv = None
        return Provenance.of(self.project.rig, frames_csv)

    def measure_points(self) -> None:
        from app.jobs.measure_job import measure_marked_points

        cp = self.project.control_points
        if cp.calibration is None:
            self.context.show_error("Cannot measure", GeorigInputError("the project has no calibration"))
            return
        folder = self._accuracy_folder()
        provenance = self._provenance_now()
        checks = set(cp.check_ids) or None

        def measured(path: Path) -> None:
            self.measured_from = provenance
            self.accuracy_panel.load(path, cp.gcps, folder, only=checks, replace_report=True)
            self._show_staleness()

        self.context.jobs.start("Measuring the marked points", measure_marked_points, list(cp.images),
                                cp.calibration, list(cp.marks), folder / "points.csv", key="measure",
                                on_done=measured)

    def _show_staleness(self) -> None:
        """Say whether the measured points still match the rig and the export the frames come from."""
        from core.measure.provenance import stale_reasons

        if self.measured_from is None:
            self.stale_label.setText("")
            self.accuracy_panel.set_stale(False)
            return
        reasons = stale_reasons(self.measured_from, self._provenance_now())
        self.accuracy_panel.set_stale(bool(reasons))
        if reasons:
            self.stale_label.setText("<b style='color:#c00'>STALE</b>: " + html.escape("; ".join(reasons))
                                     + ". Export again with the current rig, then measure again.")
        else:
            self.stale_label.setText("<span style='color:#0a8a0a'>current: measured from this export and rig"
                                     "</span>")

    @staticmethod
    def _table(model, name: str) -> QTableView:
        table = QTableView()
        table.setObjectName(name)
        table.setModel(model)
        table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        table.setSelectionMode(QAbstractItemView.SelectionMode.SingleSelection)
        table.verticalHeader().setVisible(False)
        table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.ResizeToContents)
        table.horizontalHeader().setStretchLastSection(True)
        table.setAlternatingRowColors(False)
        return table

    @staticmethod
    def _sigma_text(state) -> str:
        if state.pose is None:
            return ""
        s = state.pose.std
        return f"{100 * s['E_m']:.1f} / {100 * s['N_m']:.1f} / {100 * s['H_m']:.1f}"

    @staticmethod
    def _opk_text(state) -> str:
        if state.pose is None:
            return ""
        return " / ".join(f"{a:.3f}" for a in state.pose.opk_deg)

    # --- project ------------------------------------------------------------------------------------------
    def on_project_replaced(self) -> None:
        """Load the calibration and GCPs and solve every frame in a job (the panel shows nothing meanwhile)."""
        import copy

        self.book = ControlPointBook()
        self._image_cache = None
        self.current_image = None
        self.image_list.clear()
        self.strip.clear()
        self.strip_label.setText("")
        self.view.set_image(None)
        self.accuracy_panel.clear()
        self.measured_from = None
        self._show_staleness()
        self._refresh()
        snapshot = Project(control_points=copy.deepcopy(self.project.control_points),
                           trajectory=copy.deepcopy(self.project.trajectory))   # to check the GCPs' CRS
        self.context.jobs.start("Loading the control points", load_book, snapshot, key=BOOK_KEY,
                                on_done=self._book_loaded)

    def _book_loaded(self, book: ControlPointBook) -> None:
        self.book = book
        self.book.solve_changed(self.project)   # marks edited while the job ran
        self.image_list.blockSignals(True)
        self.image_list.clear()
        self.image_list.addItems(self.book.names)
        self.image_list.blockSignals(False)
        self.messages.setText("; ".join(self.book.load_errors))
        if self.book.gcps is not None and self.book.names:
            self.strip_label.setText("Select a GCP in the table: the frames that should see it show here.")
        self.current_image = None
        if self.book.names:
            self.select_image(self._best_first_image())
        else:
            self.view.set_image(None)
            self._refresh()

    def on_project_changed(self, topic: str) -> None:
        if topic == "marks":
            self.book.solve_changed(self.project)  # only the frames the edit (or undo) touched
            self._refresh()
        elif topic == "control_points.check_ids":
            self.book.check_ids = set(self.project.control_points.check_ids)
            self.book.solve_all(self.project)
            self._refresh()
        elif topic.startswith("control_points.") or topic in ("trajectory.path", "trajectory.gnss_time"):
            self.on_project_replaced()
        elif topic in ("rig", "export.done"):
            self._show_staleness()

    def _best_first_image(self) -> str:
        solved = [s.name for s in self.book.images.values() if s.pose is not None]
        return solved[0] if solved else self.book.names[0]

    def select_image(self, name: str) -> None:
        items = self.image_list.findItems(name, Qt.MatchFlag.MatchExactly)
        if items:
            self.image_list.setCurrentItem(items[0])
        self._on_image_chosen(name)

    def _on_image_chosen(self, name: str) -> None:
        if not name or name == self.current_image:
            return
        self.current_image = name
        state = self.book.images.get(name)
        image = self._load_pixels(state.path if state else None)
        self.view.set_image(image)
        self.view.fit()
        self._refresh()

    def _load_pixels(self, path: Path | None):
        if path is None:
            return None
        if self._image_cache is not None and self._image_cache[0] == path:
            return self._image_cache[1]
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)  # read-only; None if unreadable
        if image is None:
            self.messages.setText(f"{path}: cannot read the image")
            return None
        self._image_cache = (path, image)
        return image

    # --- edits (all through the undo stack) ---------------------------------------------------------------
    def place_mark(self, u: float, v: float) -> None:
        if self.current_image is None:
            return
        if self.active_gcp is None:
            self.context.status.emit("select a GCP in the table first, then click where it is in the image")
            return
        self.context.push(SetMark(Mark(self.current_image, self.active_gcp, float(u), float(v))))
        self._select_next_unmarked()

    def move_mark(self, mark: Mark, u: float, v: float) -> None:
        self.context.push(SetMark(Mark(mark.image, mark.point_id, float(u), float(v))))

    def delete_selected_mark(self) -> None:
        for item in self.view.scene().selectedItems():
            if isinstance(item, QtMarkItem):
                self.context.push(DeleteMark(item.mark.image, item.mark.point_id))
                return

    def _select_next_unmarked(self) -> None:
        marked = {m.point_id for m in self.project.marks_in(self.current_image)}
        ids = self.book.gcp_ids()
        start = ids.index(self.active_gcp) + 1 if self.active_gcp in ids else 0
        for gcp_id in ids[start:] + ids[:start]:
            if gcp_id not in marked:
                self.set_active_gcp(gcp_id)
                return

    def set_active_gcp(self, gcp_id: str) -> None:
        self.active_gcp = gcp_id
        ids = [r["id"] for r in self._gcp_rows()]
        if gcp_id in ids:
            self.gcp_table.selectRow(ids.index(gcp_id))

    def _on_gcp_selected(self, current, previous) -> None:
        row = self.gcp_model.row_object(current.row())
        if row is not None and row["id"] != self._strip_gcp:
            self.active_gcp = row["id"]
            self.show_strip(row["id"])
        elif row is not None:
            self.active_gcp = row["id"]

    # --- the strip of frames that should see the selected GCP ------------------------------------------------
    def show_strip(self, gcp_id: str) -> None:
        """Fill the strip (a job) with the frames where `gcp_id` should appear by the exported poses."""
        cp = self.project.control_points
        self._strip_gcp = gcp_id
        if cp.calibration is None or cp.gcps is None or not cp.images:
            self.strip.clear()
            self.strip_label.setText("")
            return
        self.strip_label.setText(f"Frames that should see <b>{gcp_id}</b>: looking...")
        self.context.jobs.start("Frames that should see the GCP", gcp_strip, list(cp.images), cp.calibration,
                                cp.gcps, cp.crs, cp.gcp_datum, gcp_id, key=STRIP_KEY,
                                on_done=lambda frames: self._fill_strip(gcp_id, frames))

    def _fill_strip(self, gcp_id: str, frames) -> None:
        from app.widgets.qt_image_view import qimage_from_array

        self.strip.clear()
        self.strip_frames = frames
        for frame in frames:
            marked = self.project.find_mark(frame.image, gcp_id) is not None
            item = QListWidgetItem(f"{frame.image}{' (marked)' if marked else ''}")
            if frame.crop is not None:
                item.setIcon(QIcon(QPixmap.fromImage(qimage_from_array(frame.crop))))
            item.setData(Qt.ItemDataRole.UserRole, frame.image)
            item.setToolTip(f"{gcp_id} predicted at ({frame.uv[0]:.0f}, {frame.uv[1]:.0f}) px in {frame.image}")
            self.strip.addItem(item)
        self.strip_label.setText(f"<b>{gcp_id}</b> should be in {len(frames)} of the frames (predicted position "
                                 "from the exported pose, centre of each crop); click one to open it")

    def _choose_gcps(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Import control points", "", "CSV (*.csv *.txt);;All (*)")
        if path:
            self.import_gcps(Path(path))

    def import_gcps(self, path: Path) -> None:
        """Set the GCP file, after asking its CRS (projected coordinates) or the CRS to project it into
        (lat/lon): a picker over pyproj's EPSG database, the trajectory's UTM zone suggested."""
        from app.widgets.qt_crs_picker import QtCrsPicker

        picker = QtCrsPicker("CRS of the control points",
                             f"{path.name}: the CRS of its easting/northing columns (or, for latitude/longitude, the "
                             "projected CRS to work in), and the datum of its heights.",
                             current=self.project.control_points.crs, suggested=self._suggested_crs(), parent=self,
                             heights=self.project.control_points.gcp_datum)
        self.crs_picker = picker

        def chosen() -> None:
            code = picker.chosen_code()
            if code and code != self.project.control_points.crs:
                self.context.push(SetSetting("control_points", "crs", code))
            if picker.chosen_datum() != self.project.control_points.gcp_datum:
                self.context.push(SetSetting("control_points", "gcp_datum", picker.chosen_datum()))
            if self.project.control_points.gcps != path:
                self.context.push(SetSetting("control_points", "gcps", path))

        picker.accepted.connect(chosen)
        picker.open()

    def _suggested_crs(self) -> str:
        """The export's CRS, else the UTM zone of the last export's frames (read from its frames.csv)."""
        if self.project.export.crs:
            return self.project.export.crs
        folder = self.project.export.output_dir
        if folder is not None and (folder / "frames.csv").is_file():
            import csv

            with open(folder / "frames.csv", newline="", encoding="utf-8") as handle:
                row = next(csv.DictReader(handle), None)
            if row and row.get("crs"):
                return row["crs"]
        return ""

    def toggle_role(self) -> None:
        """Switch the selected GCP between control and check (undoable)."""
        if self.active_gcp is None:
            self.context.status.emit("select a GCP in the table first")
            return
        checks = set(self.project.control_points.check_ids)
        checks ^= {self.active_gcp}
        self.context.push(SetSetting("control_points", "check_ids", sorted(checks)))

    def _choose_frames(self) -> None:
        from app.widgets.qt_frame_chooser import QtFrameChooser

        chooser = QtFrameChooser(self.project.export.output_dir, self)
        self.frame_chooser = chooser
        chooser.accepted.connect(lambda: self.take_frames(chooser.folder(), chooser.mode(), chooser.count()))
        chooser.open()

    def take_frames(self, folder: Path, mode: str, count: int) -> None:
        """Make the frames to click those of export `folder`: every `count`-th (mode "every"), or those where
        at least `count` GCPs should be in view (mode "gcps")."""
        cp = self.project.control_points
        self.context.jobs.start("Choosing frames to click", choose_frames, folder, mode, count, cp.calibration,
                                cp.gcps, cp.crs, cp.gcp_datum, key="choose frames",
                                on_done=lambda paths: self.context.push(SetSetting("control_points", "images",
                                                                                   paths)))

    def _choose_marks(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Import marks (image,id,u,v)", "", "CSV (*.csv);;All (*)")
        if path:
            self.import_marks(Path(path))

    def import_marks(self, path: Path) -> None:
        try:
            marks = marks_from_csv(path)
        except GeorigInputError as exc:
            self.context.show_error("Cannot import the marks", exc)
            return
        self.context.push(ReplaceMarks(marks))

    def _export_marks(self) -> None:
        path, _ = QFileDialog.getSaveFileName(self, "Export marks", "marks.csv", "CSV (*.csv)")
        if path:
            self.export_marks(Path(path))

    def export_marks(self, path: Path) -> bool:
        """Write the marks as CSV; never over the GCP file or a marked image (a dialog says why)."""
        from core.fileio.guards import Output, check_outputs
        from core.records.marks import write_marks

        cp = self.project.control_points
        try:
            check_outputs([p for p in (cp.gcps, cp.calibration, *cp.images) if p], [Output(path, label="the marks")])
            write_marks(path, cp.marks)
        except (GeorigInputError, OSError) as exc:
            self.context.show_error("Cannot export the marks", exc)
            return False
        self.context.status.emit(f"wrote {len(cp.marks)} marks to {path}")
        return True

    def solve_rig(self) -> None:
        from app.jobs.rig_solve_job import start_rig_solve

        start_rig_solve(self.context, fix_lever=self.fix_lever.isChecked())

    # --- drawing ------------------------------------------------------------------------------------------
    def _gcp_rows(self) -> list[dict]:
        if self.book.gcps is None:
            return []
        state = self.book.images.get(self.current_image) if self.current_image else None
        results = {p.id: p for p in state.pose.points} if state and state.pose else {}
        checks = self.book.check_residuals.get(self.current_image, {}) if self.current_image else {}
        rows = []
        for gcp_id, (e, n, h) in self.book.gcps.points.items():
            mark = self.project.find_mark(self.current_image, gcp_id) if self.current_image else None
            result = results.get(gcp_id)
            is_check = gcp_id in self.book.check_ids
            residual = result.residual_px if result else (
                float(np.hypot(*checks[gcp_id])) if gcp_id in checks else None)
            status = result.status if result else ("CHECK" if gcp_id in checks else "marked" if mark else "")
            rows.append({"id": gcp_id, "role": "check" if is_check else "control", "E": float(e), "N": float(n),
                         "h": float(h), "u": mark.u if mark else None, "v": mark.v if mark else None,
                         "residual": residual,
                         "residual_m": self.book.residual_m(self.current_image, gcp_id, residual),
                         "status": status})
        return rows

    def _colour_image_list(self) -> None:
        """Frames in green when their pose solved, red when it was refused, grey without enough marks."""
        for row in range(self.image_list.count()):
            item = self.image_list.item(row)
            state = self.book.images.get(item.text())
            if state is None:
                continue
            if state.pose is not None and not state.problem:
                item.setForeground(QBrush(QColor(0, 130, 0)))
                item.setToolTip(f"pose from {state.pose.n_used} points, RMSE {state.pose.rmse_px:.2f} px")
            else:
                refused = state.pose is not None or "marks" not in state.problem
                item.setForeground(QBrush(QColor(200, 0, 0) if refused else QColor(120, 120, 120)))
                item.setToolTip(state.problem)

    def _refresh(self) -> None:
        self._colour_image_list()
        self._health = self.book.health()
        for model in (self.gcp_model, self.health_model, self.frames_model):
            model.refresh()
        if self.active_gcp is not None:
            self.set_active_gcp(self.active_gcp)
        self._draw_overlay()
        self.pose_label.setText(self._pose_text())

    def _pose_text(self) -> str:
        if self.current_image is None:
            return ("No frames to click yet: export the survey's frames (Export step), then <b>Frames...</b> takes "
                    "every Nth of them or those where the GCPs should be in view; import the GCPs with <b>GCPs...</b>.")
        state = self.book.images[self.current_image]
        if state.pose is None:
            return f"<b>{self.current_image}</b>: no pose ({state.problem})"
        pose = state.pose
        omega, phi, kappa = pose.opk_deg
        e, n, h = pose.position
        s = pose.std
        outliers = (f"<span style='color:#c00'>{html.escape(', '.join(p.id for p in pose.outliers))}</span>"
                    if pose.outliers else "none")   # red only for a real outlier, not for "none"
        return (f"<b>{self.current_image}</b>: pose from {pose.n_used} points, RMSE <b>{pose.rmse_px:.2f} px</b>; "
                f"centre E {e:.3f} N {n:.3f} h {h:.3f} m (1-sigma {100 * s['E_m']:.1f} / {100 * s['N_m']:.1f} / "
                f"{100 * s['H_m']:.1f} cm); omega/phi/kappa {omega:.3f} / {phi:.3f} / {kappa:.3f} deg; "
                f"outliers: {outliers}")

    def _draw_overlay(self) -> None:
        scene = self.view.scene()
        for item in self._overlay:
            scene.removeItem(item)
        self._overlay = []
        if self.current_image is None:
            return
        state = self.book.images[self.current_image]
        results = {p.id: p for p in state.pose.points} if state.pose else {}
        font = QFont()
        font.setBold(True)
        marked = set()
        labels: list[tuple[QPointF, str, QColor, str | None]] = []   # (anchor, text, colour, tooltip)
        for mark in self.project.marks_in(self.current_image):
            marked.add(mark.point_id)
            result = results.get(mark.point_id)
            colour = UNSOLVED_COLOUR if result is None else OUTLIER_COLOUR if result.status == STATUS_OUTLIER \
                else OK_COLOUR
            item = QtMarkItem(self, mark, colour)
            scene.addItem(item)
            self._overlay.append(item)
            text = mark.point_id if result is None else f"{mark.point_id}  {result.residual_px:.1f} px"
            labels.append((scene_from_pixel(mark.u, mark.v), text, colour, None))
            if result is not None and np.all(np.isfinite(result.residual_uv)):
                du, dv = result.residual_uv
                # an outlier's vector is drawn at its true length: magnified it would cross the frame
                scale = 1.0 if result.status == STATUS_OUTLIER else RESIDUAL_SCALE
                start = scene_from_pixel(mark.u, mark.v)
                self._overlay_line(scene, start, QPointF(start.x() + scale * du, start.y() + scale * dv), colour,
                                   width=2.0, z=9)
        for gcp_id, uv in self.book.predicted_pixels(self.current_image).items():
            if gcp_id in marked:
                continue
            anchor = scene_from_pixel(*uv)
            cross = QGraphicsSimpleTextItem("+")
            cross.setBrush(QBrush(PREDICTED_COLOUR))
            cross.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIgnoresTransformations)
            cross.setPos(anchor)
            cross.setTransform(cross.transform().translate(-4, -9))
            cross.setZValue(8)
            scene.addItem(cross)
            self._overlay.append(cross)
            labels.append((anchor, f"{gcp_id}?", PREDICTED_COLOUR, f"{gcp_id} should be here by the current pose"))
        self._place_labels(scene, labels, font)

    def _overlay_line(self, scene, start: QPointF, end: QPointF, colour, width: float, z: float) -> None:
        """A line of the frame's overlay (scene pixels), drawn `width` screen pixels wide whatever the zoom."""
        line = QGraphicsLineItem(start.x(), start.y(), end.x(), end.y())
        pen = QPen(colour, width)
        pen.setCosmetic(True)
        line.setPen(pen)
        line.setZValue(z)
        scene.addItem(line)
        self._overlay.append(line)

    def _place_labels(self, scene, labels, font: QFont) -> None:
        """Labels that neither pile up nor leave the image (`app.models.label_layout`), in screen-sized text."""
        scale = self.view.transform().m11() or 1.0
        metrics = QFontMetricsF(font)
        sizes = [((metrics.horizontalAdvance(text) + 4) / scale, (metrics.height() + 2) / scale)
                 for _, text, _, _ in labels]
        w, h = self.view.image_size()
        corners = place_labels([(a.x(), a.y()) for a, _, _, _ in labels], sizes, (w, h),
                               clearance=(QtMarkItem.RADIUS + 2) / scale)
        for (anchor, text, colour, tooltip), (x, y), (w_label, h_label) in zip(labels, corners, sizes):
            centre = QPointF(x + w_label / 2, y + h_label / 2)
            if abs(centre.y() - anchor.y()) > 1.5 * h_label:   # moved off its point: a leader line shows whose
                near_x = x if centre.x() > anchor.x() else x + w_label
                self._overlay_line(scene, anchor, QPointF(near_x, centre.y()), colour, width=1.0, z=8)
            backing = QGraphicsRectItem(QRectF(x, y, w_label, h_label))
            backing.setBrush(QBrush(QColor(0, 0, 0, 120)))   # readable on sky and asphalt alike
            backing.setPen(QPen(Qt.PenStyle.NoPen))
            backing.setZValue(10.5)
            scene.addItem(backing)
            self._overlay.append(backing)
            item = QGraphicsSimpleTextItem(text)
            item.setFont(font)
            item.setBrush(QBrush(colour))
            item.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIgnoresTransformations)
            item.setPos(QPointF(x + 2 / scale, y + 1 / scale))
            item.setZValue(11)
            if tooltip:
                item.setToolTip(tooltip)
            scene.addItem(item)
            self._overlay.append(item)

    def prepare_screenshot(self) -> None:
        """Zoom on the marks of the frame with the most of them."""
        if not self.book.names:
            return
        best = max(self.book.names, key=lambda name: len(self.project.marks_in(name)))
        self.select_image(best)
        marks = self.project.marks_in(best)
        if marks:
            u = np.array([m.u for m in marks])
            v = np.array([m.v for m in marks])
            rect = QRectF(u.min() - 80, v.min() - 80, np.ptp(u) + 160, np.ptp(v) + 160)
            self.view.fitInView(rect, Qt.AspectRatioMode.KeepAspectRatio)
            self.view._fitted = False


def load_book(project: Project, progress=None) -> ControlPointBook:
    """The job behind opening a project: read the calibration and GCPs and solve every frame."""
    from core.progress import ensure_progress

    ensure_progress(progress).start(None, "solving the frames' poses")
    return ControlPointBook.from_project(project)
