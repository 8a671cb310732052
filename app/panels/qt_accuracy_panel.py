"""The accuracy tab: measured points with their error ellipses, check-point residual vectors, the tables, the report.

Self-contained (PySide6 + pyqtgraph over `core.measure` / `core.accuracy`): `QtAccuracyPanel.load(points_csv=...,
truth_csv=..., report_dir=...)`. The plan view draws each point's 95 % horizontal error ellipse and the residual
vector (measured - truth) of each check point, both magnified by the "exaggeration" factor (centimetres on a
plot tens of metres wide would be invisible); the factor is written on the plot.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt, QUrl
from PySide6.QtGui import QDesktopServices
from PySide6.QtWidgets import (QHBoxLayout, QHeaderView, QLabel, QPushButton, QSpinBox, QSplitter, QTableWidget,
                               QTableWidgetItem, QTabWidget, QVBoxLayout, QWidget)

from core.accuracy import assess, read_checkpoints_csv, write_report
from core.fileio.guards import FOLDER, Output, check_outputs
from core.accuracy.report import REPORT_FILES, REPORT_HTML
from core.measure import read_points_csv
from core.measure.ellipse import ELLIPSE_95_SCALE, horizontal_ellipse

DEFAULT_EXAGGERATION = 50
_ELLIPSE_SEGMENTS = 48
_STATUS_COLORS = {"OK": (30, 120, 220), "NARROW_ANGLE": (230, 150, 20), "SINGLE_RAY": (140, 80, 200),
                  "INCONSISTENT": (220, 40, 40)}


def ellipse_outline(cov_en: np.ndarray, scale: float, segments: int = _ELLIPSE_SEGMENTS) -> np.ndarray:
    """(segments + 1, 2) points of the ellipse x^T cov^-1 x = scale^2 (E, N offsets, m), closed."""
    values, vectors = np.linalg.eigh(0.5 * (cov_en + cov_en.T))
    angles = np.linspace(0.0, 2.0 * math.pi, segments + 1)
    circle = np.column_stack([np.cos(angles), np.sin(angles)]) * np.sqrt(np.clip(values, 0.0, None)) * scale
    return circle @ vectors.T


NARROW_PX = 900   # narrower than this, the plan goes above the statement and tables


class QtAccuracyPanel(QWidget):
    """Plan view + tables of measured points and their check-point assessment, and a button for the report."""

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.points = []
        self.assessment = None
        self.report_path: Path | None = None
        self._ellipse_items: list[pg.PlotCurveItem] = []
        self._vector_item: pg.PlotCurveItem | None = None

        self.plot = pg.PlotWidget()
        self.plot.setAspectLocked(True)
        self.plot.showGrid(x=True, y=True, alpha=0.3)
        self.plot.setLabel("bottom", "E (m, from the first point)")
        self.plot.setLabel("left", "N (m)")
        self.scatter = pg.ScatterPlotItem(size=7)
        self.plot.addItem(self.scatter)
        self.scale_text = pg.TextItem(anchor=(0, 1), color=(80, 80, 80))
        self.plot.addItem(self.scale_text)

        self.exaggeration = QSpinBox()
        self.exaggeration.setRange(1, 10000)
        self.exaggeration.setValue(DEFAULT_EXAGGERATION)
        self.exaggeration.setSuffix(" x")
        self.exaggeration.setToolTip("magnification of error ellipses and residual vectors on the plan")
        self.exaggeration.valueChanged.connect(self._draw)
        self.open_report_button = QPushButton("Open report")
        self.open_report_button.setEnabled(False)
        self.open_report_button.clicked.connect(self.open_report)
        self.summary = QLabel("No points loaded.")
        self.summary.setWordWrap(True)
        self.summary.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)

        self.points_table = self._table(["id", "status", "E (m)", "N (m)", "h (m)", "major 1σ (cm)",
                                         "minor 1σ (cm)", "azimuth (°)", "σU (cm)", "rays", "spread (°)", "notes"])
        self.residuals_table = self._table(["id", "status", "dE (cm)", "dN (cm)", "dU (cm)", "2D (cm)", "3D (cm)",
                                            "NEES"])
        self.stats_table = self._table(["component", "mean (cm)", "std (cm)", "RMSE (cm)", "min (cm)", "max (cm)"])
        tabs = QTabWidget()
        tabs.addTab(self.points_table, "Measured points")
        tabs.addTab(self.residuals_table, "Check points")
        tabs.addTab(self.stats_table, "Statistics")

        controls = QHBoxLayout()
        controls.addWidget(QLabel("Exaggeration"))
        controls.addWidget(self.exaggeration)
        controls.addStretch(1)
        controls.addWidget(self.open_report_button)
        right = QWidget()
        right_layout = QVBoxLayout(right)
        right_layout.setContentsMargins(0, 0, 0, 0)
        right_layout.addWidget(self.summary)
        right_layout.addWidget(tabs, 1)
        splitter = QSplitter()
        self.splitter = splitter
        splitter.addWidget(self.plot)
        splitter.addWidget(right)
        splitter.setStretchFactor(0, 3)
        splitter.setStretchFactor(1, 2)
        layout = QVBoxLayout(self)
        layout.addLayout(controls)
        layout.addWidget(splitter, 1)

    def resizeEvent(self, event) -> None:
        """Plan beside the numbers where there is room, above them where there is not (a tab at 1366 px)."""
        super().resizeEvent(event)
        wanted = Qt.Orientation.Horizontal if self.width() >= NARROW_PX else Qt.Orientation.Vertical
        if self.splitter.orientation() != wanted:
            self.splitter.setOrientation(wanted)
            if wanted == Qt.Orientation.Vertical:   # the statement and the tables need most of the height
                self.splitter.setSizes([int(0.4 * self.height()), int(0.6 * self.height())])

    @staticmethod
    def _table(header: list[str]) -> QTableWidget:
        table = QTableWidget(0, len(header))
        table.setHorizontalHeaderLabels(header)
        table.setEditTriggers(QTableWidget.EditTrigger.NoEditTriggers)
        table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.ResizeToContents)
        table.verticalHeader().setVisible(False)
        return table

    # --- loading ------------------------------------------------------------------------------------------------
    def load(self, points_csv: str | Path, truth_csv: str | Path | None = None,
             report_dir: str | Path | None = None, only: set[str] | None = None,
             replace_report: bool = False) -> None:
        """Show a POINTS.csv; with check points, assess it (only the ids in `only` when given: the project's
        check points); with a report folder, write the report there if it has none yet (or always, with
        `replace_report`: a new measurement), and let the button open it. Raises `GeorigInputError` on bad
        files (the shell shows it)."""
        self.points = read_points_csv(points_csv)
        self.assessment = None
        if truth_csv is not None:
            crs = next((p.crs for p in self.points if p.crs), None)
            truth = read_checkpoints_csv(truth_csv, crs or "EPSG:4326")
            if only:
                truth = {k: v for k, v in truth.items() if k in only}
            self.assessment = assess(self.points, truth)
        self.report_path = None
        if report_dir is not None:
            report = Path(report_dir) / REPORT_HTML
            if (replace_report or not report.is_file()) and self.assessment is not None:
                check_outputs([points_csv, truth_csv],
                              [Output(Path(report_dir), FOLDER, "the report folder", REPORT_FILES)])
                write_report(self.assessment, report_dir)
            self.report_path = report if report.is_file() else None
        self.open_report_button.setEnabled(self.report_path is not None)
        self.set_stale(False)
        self._fill_tables()
        self._draw()

    def clear(self) -> None:
        """Nothing measured (a new or another project)."""
        self.points, self.assessment, self.report_path = [], None, None
        self.open_report_button.setEnabled(False)
        self._fill_tables()
        self._draw()
        self.summary.setText("No points measured yet.")

    def set_stale(self, stale: bool) -> None:
        """Grey the numbers out when the rig or the export changed since they were measured."""
        self.stale = stale
        self.summary.setStyleSheet("color: #888;" if stale else "")

    def open_report(self) -> bool:
        if self.report_path is None:
            return False
        return QDesktopServices.openUrl(QUrl.fromLocalFile(str(self.report_path)))

    # --- views --------------------------------------------------------------------------------------------------
    def _fill_tables(self) -> None:
        def cm(v: float) -> str:
            return "" if not math.isfinite(v) else f"{100 * v:.1f}"

        rows = []
        for p in self.points:
            major, minor, azimuth = horizontal_ellipse(p.cov)
            sigma_u = math.sqrt(p.cov[2, 2]) if math.isfinite(p.cov[2, 2]) and p.cov[2, 2] >= 0 else math.nan
            rows.append([p.point_id, p.status, f"{p.X[0]:.3f}", f"{p.X[1]:.3f}", f"{p.X[2]:.3f}", cm(major), cm(minor),
                         "" if not math.isfinite(azimuth) else f"{azimuth:.0f}", cm(sigma_u), str(p.n_rays),
                         "" if not math.isfinite(p.angle_spread_deg) else f"{p.angle_spread_deg:.1f}", p.notes])
        self._set_rows(self.points_table, rows)
        a = self.assessment
        if a is None:
            self._set_rows(self.residuals_table, [])
            self._set_rows(self.stats_table, [])
            n_ok = sum(p.status == "OK" for p in self.points)
            self.summary.setText(f"{len(self.points)} measured point(s), {n_ok} OK. Load check points to assess them.")
            return
        self._set_rows(self.residuals_table, [
            [r.point_id, r.status, cm(r.d[0]), cm(r.d[1]), cm(r.d[2]), cm(r.d2), cm(r.d3),
             "" if not math.isfinite(r.nees) else f"{r.nees:.2f}"] for r in a.residuals])
        self._set_rows(self.stats_table, [[name, cm(s.mean), cm(s.std), cm(s.rmse), cm(s.min), cm(s.max)]
                                          for name, s in a.stats.items()])
        nees = (f" NEES mean {a.nees.mean:.2f} over {a.nees.n} (expect 3): {a.nees.verdict}." if a.nees.n else "")
        self.summary.setText(" ".join(a.statements()) + nees)

    @staticmethod
    def _set_rows(table: QTableWidget, rows: list[list[str]]) -> None:
        table.setRowCount(len(rows))
        for i, row in enumerate(rows):
            for j, text in enumerate(row):
                item = QTableWidgetItem(text)
                if j > 1:
                    item.setTextAlignment(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
                table.setItem(i, j, item)

    def _draw(self) -> None:
        for item in self._ellipse_items:
            self.plot.removeItem(item)
        self._ellipse_items = []
        if self._vector_item is not None:
            self.plot.removeItem(self._vector_item)
            self._vector_item = None
        placed = [p for p in self.points if p.has_position]
        if not placed:
            self.scatter.setData([], [])
            return
        origin = placed[0].X[:2]
        k = float(self.exaggeration.value())
        spots = []
        for p in placed:
            x, y = p.X[:2] - origin
            color = _STATUS_COLORS.get(p.status, (100, 100, 100))
            spots.append({"pos": (x, y), "brush": pg.mkBrush(*color), "data": p.point_id})
            if np.all(np.isfinite(p.cov[:2, :2])):
                outline = ellipse_outline(p.cov[:2, :2], ELLIPSE_95_SCALE * k) + [x, y]
                curve = pg.PlotCurveItem(outline[:, 0], outline[:, 1], pen=pg.mkPen(*color, width=1.5))
                self.plot.addItem(curve)
                self._ellipse_items.append(curve)
        self.scatter.setData(spots)
        if self.assessment is not None and self.assessment.residuals:
            pairs = []
            for r in self.assessment.residuals:
                start = r.truth[:2] - origin
                pairs += [start, start + k * r.d[:2]]
            pairs = np.array(pairs)
            self._vector_item = pg.PlotCurveItem(pairs[:, 0], pairs[:, 1], connect="pairs",
                                                 pen=pg.mkPen(220, 40, 40, width=2))
            self.plot.addItem(self._vector_item)
        xs = [s["pos"][0] for s in spots]
        ys = [s["pos"][1] for s in spots]
        self.scale_text.setText(f"ellipses (95 %) and residuals (red) x {k:g}")
        self.scale_text.setPos(min(xs), min(ys))

    @property
    def ellipse_count(self) -> int:
        return len(self._ellipse_items)
