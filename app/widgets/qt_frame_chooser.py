"""Which exported frames to click: every Nth frame of an export, or those where at least K GCPs should be in view
by the exported poses (`app.models.control_points_data.choose_frames`)."""
from __future__ import annotations

from pathlib import Path

from PySide6.QtWidgets import (
    QDialog, QDialogButtonBox, QFileDialog, QFormLayout, QHBoxLayout, QLineEdit, QPushButton, QRadioButton,
    QSpinBox, QVBoxLayout)


class QtFrameChooser(QDialog):
    def __init__(self, export_dir: Path | None, parent=None):
        super().__init__(parent)
        self.setObjectName("georig_frame_chooser")
        self.setWindowTitle("Frames to click")
        self.folder_edit = QLineEdit(str(export_dir) if export_dir else "")
        self.folder_edit.setObjectName("frames_folder")
        self.folder_edit.setPlaceholderText("an export folder (with frames.csv)")
        browse = QPushButton("Folder...")
        browse.clicked.connect(self._browse)
        self.every = QRadioButton("every Nth frame")
        self.by_gcps = QRadioButton("frames where at least N GCPs should be in view (exported poses)")
        self.by_gcps.setChecked(True)
        self.step = QSpinBox(minimum=1, maximum=1000, value=4)
        self.min_points = QSpinBox(minimum=1, maximum=100, value=4)
        folder_row = QHBoxLayout()
        folder_row.addWidget(self.folder_edit, 1)
        folder_row.addWidget(browse)
        form = QFormLayout()
        form.addRow("export", folder_row)
        form.addRow(self.every, self.step)
        form.addRow(self.by_gcps, self.min_points)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel)
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        layout = QVBoxLayout(self)
        layout.addLayout(form)
        layout.addWidget(buttons)

    def _browse(self) -> None:
        folder = QFileDialog.getExistingDirectory(self, "Export folder")
        if folder:
            self.folder_edit.setText(folder)

    def folder(self) -> Path:
        return Path(self.folder_edit.text().strip())

    def mode(self) -> str:
        return "every" if self.every.isChecked() else "gcps"

    def count(self) -> int:
        return self.step.value() if self.every.isChecked() else self.min_points.value()
