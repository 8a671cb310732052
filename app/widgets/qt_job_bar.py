"""The status-bar strip that shows the running job: its label, a progress bar and a Cancel button."""
from __future__ import annotations

from PySide6.QtWidgets import QHBoxLayout, QLabel, QProgressBar, QPushButton, QWidget

from app.jobs.qt_worker import JobRunner


class QtJobBar(QWidget):
    def __init__(self, jobs: JobRunner, parent: QWidget | None = None):
        super().__init__(parent)
        self.jobs = jobs
        layout = QHBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        self.label = QLabel("")
        self.bar = QProgressBar()
        self.bar.setFixedWidth(220)
        self.bar.setTextVisible(True)
        self.cancel_button = QPushButton("Cancel")
        self.cancel_button.setToolTip("Stop the running job; nothing half-written is left behind")
        self.cancel_button.clicked.connect(jobs.cancel)
        layout.addWidget(self.label)
        layout.addWidget(self.bar)
        layout.addWidget(self.cancel_button)
        jobs.started.connect(self._on_started)
        jobs.progress.connect(self._on_progress)
        jobs.idle.connect(self._on_idle)
        self._on_idle()

    def _on_started(self, label: str) -> None:
        self.label.setText(label)
        self.bar.setRange(0, 0)  # busy until the first progress report
        self.setVisible(True)
        self.cancel_button.setEnabled(True)

    def _on_progress(self, done: int, total: int, label: str) -> None:
        if label:
            self.label.setText(label)
        if total > 0:
            self.bar.setRange(0, total)
            self.bar.setValue(min(done, total))
        else:
            self.bar.setRange(0, 0)

    def _on_idle(self) -> None:
        self.setVisible(False)
