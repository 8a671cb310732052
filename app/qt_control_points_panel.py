"""Control-point panel: click GCPs in a frame (zoom and pan for pixel precision), the pose solved live, residual
vectors on the image, the GCP table, the paper's health table (Fig. 3) and a per-frame table; outliers in red.

Select a GCP in the table, click the image to place its mark (the selection then moves to the next unmarked
GCP); drag a mark to move it; select it and press Delete to remove it. Every edit goes through the undo stack.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from PySide6.QtCore import QPointF, QRectF, Qt
from PySide6.QtGui import QBrush, QColor, QFont, QKeySequence, QPainter, QPen, QShortcut
from PySide6.QtWidgets import (
    QAbstractItemView, QFileDialog, QGraphicsItem, QGraphicsLineItem, QGraphicsSimpleTextItem, QHBoxLayout,
    QHeaderView, QLabel, QListWidget, QPushButton, QSplitter, QTableView, QTabWidget, QVBoxLayout, QWidget)

from app.control_points_data import ControlPointBook, marks_from_csv
from app.qt_image_view import QtImageView, pixel_from_scene, scene_from_pixel
from app.qt_panel import QtPanel
from app.qt_table_model import Column, QtRecordTableModel
from core.errors import GeorigInputError
from core.pose.pnp import STATUS_OUTLIER
from core.project import DeleteMark, Mark, ReplaceMarks, SetMark, SetSetting

RESIDUAL_SCALE = 20.0  # residual vectors are drawn this many times longer than they are
OK_COLOUR = QColor(0, 200, 0)
OUTLIER_COLOUR = QColor(255, 40, 40)
UNSOLVED_COLOUR = QColor(0, 170, 255)
PREDICTED_COLOUR = QColor(255, 210, 0)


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
        self._image_cache: tuple[Path, np.ndarray] | None = None
        self._overlay = []

        self.image_list = QListWidget()
        self.image_list.setObjectName("cp_images")
        self.image_list.setMinimumWidth(140)
        self.image_list.setMaximumWidth(190)
        self.image_list.currentTextChanged.connect(self._on_image_chosen)
        self.view = QtImageView()
        self.view.pixel_clicked.connect(self.place_mark)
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
            Column("GCP", lambda r: r["id"]), Column("E (m)", lambda r: r["E"], "{:.3f}"),
            Column("N (m)", lambda r: r["N"], "{:.3f}"), Column("h (m)", lambda r: r["h"], "{:.3f}"),
            Column("u (px)", lambda r: r["u"], "{:.2f}"), Column("v (px)", lambda r: r["v"], "{:.2f}"),
            Column("residual (px)", lambda r: r["residual"], "{:.2f}",
                   "distance between the mark and the GCP reprojected by the pose (leave-one-out for outliers)"),
            Column("status", lambda r: r["status"])], self._gcp_rows, status=lambda r: r["status"])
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

        import_gcps = QPushButton("GCPs...")
        import_gcps.setToolTip("Import control points: id,easting,northing,height or id,lat,lon,height")
        import_gcps.clicked.connect(self._choose_gcps)
        import_marks = QPushButton("Import marks...")
        import_marks.clicked.connect(self._choose_marks)
        export_marks = QPushButton("Export marks...")
        export_marks.clicked.connect(self._export_marks)
        self.rig_button = QPushButton("Solve rig...")
        self.rig_button.setToolTip("Boresight, lever arm and clock offset from marks in exported frames")
        self.rig_button.clicked.connect(self.solve_rig)
        buttons = QHBoxLayout()
        for button in (import_gcps, import_marks, export_marks, self.rig_button):
            buttons.addWidget(button)
        buttons.addStretch(1)

        left = QWidget()
        left_layout = QVBoxLayout(left)
        left_layout.setContentsMargins(0, 0, 0, 0)
        left_layout.addWidget(QLabel("Frames"))
        left_layout.addWidget(self.image_list)
        centre = QWidget()
        centre_layout = QVBoxLayout(centre)
        centre_layout.setContentsMargins(0, 0, 0, 0)
        centre_layout.addWidget(self.view, 1)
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
        layout = QVBoxLayout(self)
        layout.addWidget(splitter)
        delete = QShortcut(QKeySequence.StandardKey.Delete, self.view)
        delete.activated.connect(self.delete_selected_mark)
        backspace = QShortcut(QKeySequence(Qt.Key.Key_Backspace), self.view)
        backspace.activated.connect(self.delete_selected_mark)

    def _add_accuracy_tab(self) -> None:
        """The measured points (issue 7's `app.qt_accuracy_panel`) as a tab: the marked GCPs intersected from the
        exported frames' poses and assessed against their surveyed coordinates."""
        from app.qt_accuracy_panel import QtAccuracyPanel

        self.accuracy_panel = QtAccuracyPanel()
        measure = QPushButton("Measure the marked points")
        measure.setToolTip("Intersect each marked GCP's rays from the exported frames and compare with the survey")
        measure.clicked.connect(self.measure_points)
        tab = QWidget()
        tab_layout = QVBoxLayout(tab)
        tab_layout.setContentsMargins(0, 0, 0, 0)
        tab_layout.addWidget(measure, 0, Qt.AlignmentFlag.AlignLeft)
        tab_layout.addWidget(self.accuracy_panel, 1)
        self.tabs.addTab(tab, "Measured points")

    def _accuracy_folder(self) -> Path:
        base = self.project.path.parent if self.project.path else Path.cwd()
        return base / "accuracy"

    def measure_points(self) -> None:
        from app.measure_job import measure_marked_points

        cp = self.project.control_points
        if cp.calibration is None:
            self.context.show_error("Cannot measure", GeorigInputError("the project has no calibration"))
            return
        folder = self._accuracy_folder()
        self.context.jobs.start("Measuring the marked points", measure_marked_points, list(cp.images),
                                cp.calibration, list(cp.marks), folder / "points.csv", key="measure",
                                on_done=lambda path: self.accuracy_panel.load(path, cp.gcps, folder))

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
        self.book = ControlPointBook.from_project(self.project)
        self._image_cache = None
        self.image_list.blockSignals(True)
        self.image_list.clear()
        self.image_list.addItems(self.book.names)
        self.image_list.blockSignals(False)
        self.messages.setText("; ".join(self.book.load_errors))
        self.current_image = None
        if self.book.names:
            self.select_image(self._best_first_image())
        else:
            self._refresh()

    def on_project_changed(self, topic: str) -> None:
        if topic == "marks":
            if self.current_image is not None:
                self.book.solve(self.project, self.current_image)
                # an undo may touch another image than the one on screen: keep every pose current
                for name in self.book.names:
                    if name != self.current_image:
                        self.book.solve(self.project, name)
            self._refresh()
        elif topic.startswith("control_points."):
            self.on_project_replaced()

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
        if row is not None:
            self.active_gcp = row["id"]

    def _choose_gcps(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Import control points", "", "CSV (*.csv *.txt);;All (*)")
        if path:
            self.context.push(SetSetting("control_points", "gcps", Path(path)))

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
            from core.records.marks import write_marks

            write_marks(path, self.project.control_points.marks)
            self.context.status.emit(f"wrote {len(self.project.control_points.marks)} marks to {path}")

    def solve_rig(self) -> None:
        from app.rig_solve_job import start_rig_solve

        start_rig_solve(self.context)

    # --- drawing ------------------------------------------------------------------------------------------
    def _gcp_rows(self) -> list[dict]:
        if self.book.gcps is None:
            return []
        state = self.book.images.get(self.current_image) if self.current_image else None
        results = {p.id: p for p in state.pose.points} if state and state.pose else {}
        rows = []
        for gcp_id, (e, n, h) in self.book.gcps.points.items():
            mark = self.project.find_mark(self.current_image, gcp_id) if self.current_image else None
            result = results.get(gcp_id)
            rows.append({"id": gcp_id, "E": float(e), "N": float(n), "h": float(h),
                         "u": mark.u if mark else None, "v": mark.v if mark else None,
                         "residual": result.residual_px if result else None,
                         "status": result.status if result else ("marked" if mark else "")})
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
            return "No frames: import GCPs and marks, or add frames to the project."
        state = self.book.images[self.current_image]
        if state.pose is None:
            return f"<b>{self.current_image}</b>: no pose ({state.problem})"
        pose = state.pose
        omega, phi, kappa = pose.opk_deg
        e, n, h = pose.position
        s = pose.std
        outliers = ", ".join(p.id for p in pose.outliers) or "none"
        return (f"<b>{self.current_image}</b>: pose from {pose.n_used} points, RMSE <b>{pose.rmse_px:.2f} px</b>; "
                f"centre E {e:.3f} N {n:.3f} h {h:.3f} m (1-sigma {100 * s['E_m']:.1f} / {100 * s['N_m']:.1f} / "
                f"{100 * s['H_m']:.1f} cm); omega/phi/kappa {omega:.3f} / {phi:.3f} / {kappa:.3f} deg; "
                f"outliers: <span style='color:#c00'>{outliers}</span>")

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
        for mark in self.project.marks_in(self.current_image):
            marked.add(mark.point_id)
            result = results.get(mark.point_id)
            colour = UNSOLVED_COLOUR if result is None else OUTLIER_COLOUR if result.status == STATUS_OUTLIER \
                else OK_COLOUR
            item = QtMarkItem(self, mark, colour)
            scene.addItem(item)
            self._overlay.append(item)
            label = QGraphicsSimpleTextItem(mark.point_id if result is None else
                                            f"{mark.point_id}  {result.residual_px:.1f} px")
            label.setFont(font)
            label.setBrush(QBrush(colour))
            label.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIgnoresTransformations)
            label.setPos(scene_from_pixel(mark.u, mark.v) + QPointF(0, 0))
            label.setTransform(label.transform().translate(12, -22))
            label.setZValue(11)
            scene.addItem(label)
            self._overlay.append(label)
            if result is not None and np.all(np.isfinite(result.residual_uv)):
                du, dv = result.residual_uv
                # an outlier's vector is drawn at its true length: magnified it would cross the frame
                scale = 1.0 if result.status == STATUS_OUTLIER else RESIDUAL_SCALE
                start = scene_from_pixel(mark.u, mark.v)
                line = QGraphicsLineItem(start.x(), start.y(), start.x() + scale * du, start.y() + scale * dv)
                pen = QPen(colour, 2.0)
                pen.setCosmetic(True)
                line.setPen(pen)
                line.setZValue(9)
                scene.addItem(line)
                self._overlay.append(line)
        for gcp_id, uv in self.book.predicted_pixels(self.current_image).items():
            if gcp_id in marked:
                continue
            item = QGraphicsSimpleTextItem(f"+ {gcp_id}?")
            item.setBrush(QBrush(PREDICTED_COLOUR))
            item.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIgnoresTransformations)
            item.setPos(scene_from_pixel(*uv))
            item.setTransform(item.transform().translate(-4, -9))
            item.setToolTip(f"{gcp_id} should be here by the current pose")
            item.setZValue(8)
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
