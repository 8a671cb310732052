"""A CRS picker: type part of a name or a code ("UTM zone 17N", "32617"), choose from pyproj's EPSG database
(`core.geo.crs.crs_choices`); a suggested CRS (the trajectory's UTM zone) is listed first. For a file of surveyed
points it also asks the vertical datum of the heights (`heights=`), which the core converts to ellipsoidal."""
from __future__ import annotations

from functools import lru_cache

from PySide6.QtCore import QSortFilterProxyModel, QStringListModel, Qt
from PySide6.QtWidgets import (QComboBox, QDialog, QDialogButtonBox, QFormLayout, QLabel, QLineEdit, QListView,
                               QVBoxLayout)

# (label, project value): the project's `gcp_datum` ("" is the ellipsoid).
HEIGHT_DATUMS = (("WGS84 ellipsoidal heights", ""), ("orthometric, EGM96 geoid", "egm96"),
                 ("orthometric, EGM2008 geoid (georig[egm2008])", "egm2008"))


@lru_cache(maxsize=1)
def _choices() -> tuple[tuple[str, str], ...]:
    from core.geo.crs import crs_choices

    return tuple(crs_choices())


class QtCrsPicker(QDialog):
    """`chosen_code()` is the EPSG code ("EPSG:32617") of the selected row after the dialog is accepted;
    `chosen_datum()` the heights' datum when `heights` (the current one) was given."""

    def __init__(self, title: str, note: str, current: str = "", suggested: str = "", parent=None,
                 heights: str | None = None):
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
        self.heights = None
        if heights is not None:
            self.heights = QComboBox()
            self.heights.setObjectName("height_datum")
            for label, value in HEIGHT_DATUMS:
                self.heights.addItem(label, value)
            self.heights.setCurrentIndex(max(0, self.heights.findData(heights)))
            self.heights.setToolTip("The datum of the file's height column (rows with a vertical_datum column "
                                    "say their own). Geoid heights are converted to ellipsoidal, the trajectory's.")
            form = QFormLayout()
            form.addRow("Heights in the file:", self.heights)
            layout.addLayout(form)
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

    def chosen_datum(self) -> str:
        return self.heights.currentData() if self.heights is not None else ""

    def chosen_code(self) -> str:
        index = self.list.currentIndex()
        return self._code_of.get(index.data(), "") if index.isValid() else ""
