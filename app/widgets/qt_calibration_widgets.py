"""Small views of the calibration panel: the thumbnail list model, the 3x3 coverage grid and the heat map."""
from __future__ import annotations

import numpy as np
from PySide6.QtCore import QAbstractListModel, QModelIndex, QRectF, QSize, Qt
from PySide6.QtGui import QBrush, QColor, QFont, QIcon, QPainter, QPen, QPixmap
from PySide6.QtWidgets import QSizePolicy, QWidget

from app.widgets.qt_image_view import qimage_from_array

VIEW_STATUS_COLOURS = {"used": QColor(210, 240, 210), "excluded": QColor(225, 225, 225),
                       "rejected": QColor(250, 215, 215), "dropped": QColor(250, 225, 190),
                       "not selected": QColor(235, 240, 250)}


class QtViewListModel(QAbstractListModel):
    """One row per candidate frame of the current `CalibrationResult` (read from it, never copied): thumbnail,
    label and status (used with its RMSE, rejected and why, excluded, not selected)."""

    def __init__(self, panel, parent=None):
        super().__init__(parent)
        self.panel = panel
        self._icons: dict[str, QIcon] = {}

    def refresh(self) -> None:
        self.beginResetModel()
        self.endResetModel()

    def set_thumbnails(self, thumbnails) -> None:
        self._icons = {t.label: QIcon(QPixmap.fromImage(qimage_from_array(t.image))) for t in thumbnails}
        self.refresh()

    def _views(self):
        result = self.panel.result
        return result.views if result is not None else []

    def rowCount(self, parent=QModelIndex()) -> int:
        return 0 if parent.isValid() else len(self._views())

    def label(self, row: int) -> str:
        return self._views()[row].label

    def data(self, index, role=Qt.ItemDataRole.DisplayRole):
        views = self._views()
        if not index.isValid() or index.row() >= len(views):
            return None
        view = views[index.row()]
        if role == Qt.ItemDataRole.DisplayRole:
            if view.status == "used" and view.rmse_px is not None:
                status = f"used {view.rmse_px:.2f} px"
            elif view.status in ("rejected", "dropped") and view.reason:
                status = f"{view.status}: {view.reason[:28]}"
            else:
                status = view.status
            name = view.label.split("/")[-1]
            if "#" in name:  # a video frame: "clip.mp4#123"
                name = f"frame {name.rsplit('#', 1)[1]}"
            return f"{name}\n{status}"
        if role == Qt.ItemDataRole.DecorationRole:
            return self._icons.get(view.label)
        if role == Qt.ItemDataRole.ToolTipRole:
            return f"{view.label}: {view.status}" + (f" ({view.reason})" if view.reason else "")
        if role == Qt.ItemDataRole.BackgroundRole:
            colour = VIEW_STATUS_COLOURS.get(view.status)
            return QBrush(colour) if colour else None
        if role == Qt.ItemDataRole.UserRole:
            return view.status
        return None


def _heat_colour(fraction: float) -> QColor:
    """White to deep blue (no data is white: gaps in coverage stand out)."""
    f = float(np.clip(fraction, 0.0, 1.0))
    return QColor(int(255 - 225 * f), int(255 - 165 * f), int(255 - 40 * f))


class QtCoverageGrid(QWidget):
    """The paper's 3x3 zones with the number of used corners in each (Fig. 2b), drawn in the image's aspect."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.counts: np.ndarray | None = None
        self.aspect = 4 / 3
        self.title = "3x3 coverage"
        self.setMinimumSize(QSize(180, 140))
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)

    def set_counts(self, counts: np.ndarray | None, image_size=None) -> None:
        self.counts = None if counts is None else np.asarray(counts)
        if image_size is not None:
            self.aspect = image_size[0] / image_size[1]
        self.update()

    def _frame(self) -> QRectF:
        w, h = self.width() - 8, self.height() - 24
        if w / h > self.aspect:
            w = h * self.aspect
        else:
            h = w / self.aspect
        return QRectF(4, 20, w, h)

    def paintEvent(self, event) -> None:
        painter = QPainter(self)
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        painter.drawText(4, 14, self.title)
        if self.counts is None:
            return
        frame = self._frame()
        rows, cols = self.counts.shape
        peak = max(1, int(self.counts.max()))
        font = QFont()
        font.setBold(True)
        painter.setFont(font)
        for r in range(rows):
            for c in range(cols):
                cell = QRectF(frame.x() + c * frame.width() / cols, frame.y() + r * frame.height() / rows,
                              frame.width() / cols, frame.height() / rows)
                count = int(self.counts[r, c])
                painter.fillRect(cell, QColor(255, 220, 220) if count == 0 else _heat_colour(count / peak))
                painter.setPen(QPen(QColor(90, 90, 90), 1))
                painter.drawRect(cell)
                painter.setPen(QColor(0, 0, 0) if count < 0.6 * peak else QColor(255, 255, 255))
                painter.drawText(cell, Qt.AlignmentFlag.AlignCenter, str(count))


class QtHeatMap(QtCoverageGrid):
    """The finer corner-density map of the used views, with the 3x3 zone lines over it."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.title = "corner density"

    def paintEvent(self, event) -> None:
        painter = QPainter(self)
        painter.drawText(4, 14, self.title)
        if self.counts is None:
            return
        frame = self._frame()
        rows, cols = self.counts.shape
        peak = max(1.0, float(self.counts.max()))
        for r in range(rows):
            for c in range(cols):
                cell = QRectF(frame.x() + c * frame.width() / cols, frame.y() + r * frame.height() / rows,
                              frame.width() / cols + 0.5, frame.height() / rows + 0.5)
                painter.fillRect(cell, _heat_colour(float(self.counts[r, c]) / peak))
        painter.setPen(QPen(QColor(60, 60, 60), 1, Qt.PenStyle.DashLine))
        for k in (1, 2):
            x = frame.x() + k * frame.width() / 3
            y = frame.y() + k * frame.height() / 3
            painter.drawLine(int(x), int(frame.top()), int(x), int(frame.bottom()))
            painter.drawLine(int(frame.left()), int(y), int(frame.right()), int(y))
        painter.setPen(QPen(QColor(60, 60, 60), 1))
        painter.drawRect(frame)
