"""A read-only table model over rows that live elsewhere (the core's results, the project): no copy is kept.

`rows()` is called whenever the view asks, so the table always shows the current objects; `refresh()` tells
attached views that the rows changed. Columns are `Column(header, value(row), text format, tooltip)`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from PySide6.QtCore import QAbstractTableModel, QModelIndex, QPersistentModelIndex, Qt
from PySide6.QtGui import QBrush, QColor

STATUS_COLOURS = {"OK": QColor(220, 245, 220), "OUTLIER": QColor(255, 205, 205), "CHECK": QColor(255, 236, 190),
                  "REJECTED": QColor(255, 205, 205), "excluded": QColor(230, 230, 230),
                  "rejected": QColor(255, 220, 220), "used": QColor(220, 245, 220)}


@dataclass
class Column:
    header: str
    value: Callable[[Any], Any]
    fmt: str = "{}"
    tooltip: str = ""


class QtRecordTableModel(QAbstractTableModel):
    def __init__(self, columns: Sequence[Column], rows: Callable[[], Sequence[Any]],
                 status: Callable[[Any], str] | None = None, parent=None):
        super().__init__(parent)
        self.columns = list(columns)
        self._rows = rows
        self._status = status

    def refresh(self) -> None:
        self.beginResetModel()
        self.endResetModel()

    def row_object(self, row: int):
        rows = self._rows()
        return rows[row] if 0 <= row < len(rows) else None

    def rowCount(self, parent: QModelIndex | QPersistentModelIndex = QModelIndex()) -> int:
        return 0 if parent.isValid() else len(self._rows())

    def columnCount(self, parent: QModelIndex | QPersistentModelIndex = QModelIndex()) -> int:
        return 0 if parent.isValid() else len(self.columns)

    def data(self, index, role=Qt.ItemDataRole.DisplayRole):
        if not index.isValid():
            return None
        row = self.row_object(index.row())
        if row is None:
            return None
        column = self.columns[index.column()]
        if role == Qt.ItemDataRole.DisplayRole:
            value = column.value(row)
            if value is None or (isinstance(value, float) and math.isnan(value)):
                return ""
            return column.fmt.format(value)
        if role == Qt.ItemDataRole.UserRole:
            return column.value(row)
        if role == Qt.ItemDataRole.BackgroundRole and self._status is not None:
            colour = STATUS_COLOURS.get(self._status(row))
            return QBrush(colour) if colour is not None else None
        if role == Qt.ItemDataRole.TextAlignmentRole:
            value = column.value(row)
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                return int(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
        return None

    def headerData(self, section, orientation, role=Qt.ItemDataRole.DisplayRole):
        if orientation == Qt.Orientation.Horizontal and 0 <= section < len(self.columns):
            if role == Qt.ItemDataRole.DisplayRole:
                return self.columns[section].header
            if role == Qt.ItemDataRole.ToolTipRole and self.columns[section].tooltip:
                return self.columns[section].tooltip
        return None
