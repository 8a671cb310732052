"""Export panel: the export wizard embedded in the window; beside it the frames of the last export (a table
over its `FrameRecord`s: time, camera centre, angles, accuracy) and the selected JPEG."""
from __future__ import annotations

import cv2
from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QAbstractItemView, QHeaderView, QLabel, QSplitter, QTableView, QTextBrowser, QVBoxLayout, QWidget)

from app.panels.qt_export_wizard import QtExportWizard
from app.widgets.qt_image_view import QtImageView
from app.panels.qt_panel import QtPanel
from app.models.qt_table_model import Column, QtRecordTableModel
from core.timing.utc import iso_utc_ms


class QtExportPanel(QtPanel):
    name = "export"
    title = "Export"

    def __init__(self, context, parent=None):
        super().__init__(context, parent)
        self.last_result = None
        self.wizard = QtExportWizard(context, self, on_finished=self._on_finished)
        self.wizard.setWindowFlags(Qt.WindowType.Widget)  # a page of the window, not a separate dialog
        self.frames_model = QtRecordTableModel([
            Column("image", lambda r: r.image), Column("UTC", lambda r: iso_utc_ms(r.utc_s)[11:]),
            Column("E (m)", lambda r: r.easting, "{:.3f}"), Column("N (m)", lambda r: r.northing, "{:.3f}"),
            Column("h (m)", lambda r: r.height_m, "{:.3f}"), Column("heading", lambda r: r.heading_deg, "{:.2f}"),
            Column("omega", lambda r: r.omega_deg, "{:.3f}"), Column("phi", lambda r: r.phi_deg, "{:.3f}"),
            Column("kappa", lambda r: r.kappa_deg, "{:.3f}"),
            Column("sigma h (cm)", lambda r: 100 * r.sigma_h_m, "{:.1f}"), Column("Q", lambda r: r.gnss_q)],
            lambda: self.last_result.written if self.last_result is not None else [])
        self.frames_table = QTableView()
        self.frames_table.setObjectName("export_frames")
        self.frames_table.setModel(self.frames_model)
        self.frames_table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self.frames_table.setSelectionMode(QAbstractItemView.SelectionMode.SingleSelection)
        self.frames_table.verticalHeader().setVisible(False)
        self.frames_table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.ResizeToContents)
        self.frames_table.selectionModel().currentRowChanged.connect(lambda current, _: self.show_frame(current.row()))
        self.preview = QtImageView()
        self.preview.setMinimumHeight(260)
        self.caption = QTextBrowser()
        self.caption.setObjectName("export_last_result")
        self.caption.setMaximumHeight(70)
        right = QSplitter(Qt.Orientation.Vertical)
        right.addWidget(self.caption)
        right.addWidget(self.frames_table)
        right.addWidget(self.preview)
        right.setSizes([60, 330, 420])
        box = QWidget()
        box_layout = QVBoxLayout(box)
        box_layout.setContentsMargins(0, 0, 0, 0)
        box_layout.addWidget(QLabel("<b>Last export</b>: the frames written and their geotags"))
        box_layout.addWidget(right, 1)
        splitter = QSplitter(Qt.Orientation.Horizontal)
        splitter.addWidget(self.wizard)
        splitter.addWidget(box)
        splitter.setSizes([640, 740])
        layout = QVBoxLayout(self)
        layout.addWidget(splitter)
        self._show_last()

    def on_project_replaced(self) -> None:
        self.last_result = None
        self._show_last()
        self.wizard.restart()

    def _on_finished(self, result) -> None:
        self.last_result = result
        self._show_last()
        self.context.changed.emit("export.done")   # points measured from the frames of an earlier export go stale
        if result.written:
            row = len(result.written) // 2
            self.frames_table.selectRow(row)
            self.frames_table.scrollTo(self.frames_model.index(row, 0), QAbstractItemView.ScrollHint.PositionAtCenter)

    def _show_last(self) -> None:
        self.frames_model.refresh()
        if self.last_result is None:
            self.preview.set_image(None)
            self.caption.setHtml("<p>No export in this session yet. Walk through the steps on the left: videos "
                                 "and rig camera, time source, rate, CRS and folder, then run.</p>")
        else:
            self.caption.setHtml(f"<p>{self.last_result.summary()}</p>")

    def show_frame(self, row: int) -> None:
        record = self.frames_model.row_object(row)
        if record is None or self.last_result is None:
            return
        image = cv2.imread(str(self.last_result.outdir / record.image), cv2.IMREAD_COLOR)
        self.preview.set_image(image)
        self.preview.fit()

    def prepare_screenshot(self) -> None:
        """Run the project's export through the wizard's pages, so the screenshot shows its summary."""
        from app.shell.screenshots import wait_for_jobs

        self.wizard.restart()
        while self.wizard.currentPage() is not self.wizard.run_page:
            page = self.wizard.currentPage()
            self.wizard.next()
            if self.wizard.currentPage() is page:
                return  # the page is incomplete or refused: show it as it is
        wait_for_jobs(self.window())
        if self.wizard.run_page.state == "done":
            self.wizard.next()
