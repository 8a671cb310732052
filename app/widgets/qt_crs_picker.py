"""A CRS picker: type part of a name or a code ("UTM zone 17N", "32617"), choose from pyproj's EPSG database
(`core.geo.crs.crs_choices`); a suggested CRS (the trajectory's UTM zone) is listed first."""
from __future__ import annotations

from functools import lru_cache

from PySide6.QtCore import QSortFilterProxyModel, QStringListModel, Qt
from PySide6.QtWidgets import QDialog, QDialogButtonBox, QLabel, QLineEdit, QListView, QVBoxLayout


@lru_cache(maxsize=1)
def _choices() -> tuple[tuple[str, str], ...]:
    from core.geo.crs import crs_choices

    return tuple(crs_choices())


class QtCrsPicker(QDialog):
    """`chosen_code()` is the EPSG code ("EPSG:32617") of the selected row after the dialog is accepted."""

    def __init__(self, title: str, note: str, current: str = "", suggested: str = "", parent=None):
        super().__init__(parent)
        self.setObjectName("georig_crs_picker")
        self.setWindowTitle(title)
        choices = list(_choices())
        self._code_of = {label: code for code, label in choices}
        labels = [label for _, label in choices]
        first = [label for code, label in choices if code in (suggested, current) and code]
        self.labels = first + [label for label in labels if label not in first]
        self.source = QStringListModel(self.labels, self)
        self.proxy = QSortFilterProxyModel(self)
        self.proxy.setSourceModel(self.source)
        self.proxy.setFilterCaseSensitivity(Qt.CaseSensitivity.CaseInsensitive)
        self.filter = QLineEdit()
        self.filter.setObjectName("crs_filter")
        self.filter.setPlaceholderText("type a name or a code: UTM zone 17N, 32617, RGF93, NAD83 / Ohio ...")
        self.filter.textChanged.connect(self._on_filter)
        self.list = QListView()
        self.list.setObjectName("crs_list")
        self.list.setModel(self.proxy)
        self.list.doubleClicked.connect(lambda _: self.accept())
        text = QLabel(note + (f"<br>Suggested: <b>{suggested}</b> (the UTM zone of the trajectory)." if suggested
                              else ""))
        text.setWordWrap(True)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel)
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        layout = QVBoxLayout(self)
        layout.addWidget(text)
        layout.addWidget(self.filter)
        layout.addWidget(self.list, 1)
        layout.addWidget(buttons)
        self.resize(560, 480)
        preselect = current or suggested
        if preselect:
            self.select_code(preselect)
        else:
            self.list.setCurrentIndex(self.proxy.index(0, 0))

    def _on_filter(self, text: str) -> None:
        self.proxy.setFilterFixedString(text.strip())
        if self.proxy.rowCount() and not self.list.currentIndex().isValid():
            self.list.setCurrentIndex(self.proxy.index(0, 0))

    def select_code(self, code: str) -> bool:
        for row in range(self.proxy.rowCount()):
            index = self.proxy.index(row, 0)
            if self._code_of.get(index.data()) == code:
                self.list.setCurrentIndex(index)
                self.list.scrollTo(index)
                return True
        return False

    def chosen_code(self) -> str:
        index = self.list.currentIndex()
        return self._code_of.get(index.data(), "") if index.isValid() else ""
