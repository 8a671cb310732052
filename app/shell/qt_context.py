"""What every panel shares: the open project, its undo stack, the job runner and the error dialog.

`QtAppContext.changed(topic)` re-emits the project's plain-Python change notifications as a Qt signal, and
`project_replaced` fires when another project is opened; panels read the project, never a copy of it.
"""
from __future__ import annotations

from PySide6.QtCore import QObject, Signal
from PySide6.QtGui import QUndoStack
from PySide6.QtWidgets import QWidget

from app.shell.qt_errors import show_error
from app.shell.qt_undo import QtEditCommand
from app.jobs.qt_worker import JobRunner
from core.project import EditCommand, Project


class QtAppContext(QObject):
    changed = Signal(str)            # a project topic ("marks", "export.fps", ...)
    project_replaced = Signal()
    status = Signal(str)             # a message for the status bar

    def __init__(self, parent: QObject | None = None):
        super().__init__(parent)
        self.project = Project()
        self.project.subscribe(self.changed.emit)
        self.undo_stack = QUndoStack(self)
        self.jobs = JobRunner(self)
        self.dialog_parent: QWidget | None = None
        self.last_error_dialog = None
        self.last_info_dialog = None
        self.jobs.failed.connect(lambda label, exc, text: self.show_error(f"{label} failed", exc, text))
        self.jobs.cancelled.connect(lambda label: self.status.emit(f"{label}: cancelled"))
        self.jobs.succeeded.connect(lambda label: self.status.emit(f"{label}: done"))
        self.jobs.warning.connect(lambda text: self.status.emit(f"warning: {text}"))

    def set_project(self, project: Project) -> None:
        """Make `project` the open one (its undo history starts empty)."""
        self.jobs.cancel()
        self.project.unsubscribe(self.changed.emit)
        self.project = project
        project.subscribe(self.changed.emit)
        self.undo_stack.clear()
        self.undo_stack.setClean()
        self.project_replaced.emit()

    def push(self, command: EditCommand) -> None:
        """Apply a user's edit through the undo stack."""
        self.undo_stack.push(QtEditCommand(self.project, command))

    def show_error(self, title: str, exc: BaseException, details: str = ""):
        self.last_error_dialog = show_error(self.dialog_parent, title, exc, details)
        self.status.emit(f"{title}: {self.last_error_dialog.text()}")
        return self.last_error_dialog
