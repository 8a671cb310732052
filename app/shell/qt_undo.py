"""The Qt undo stack over the project's Qt-free edit commands (core/project/commands.py)."""
from __future__ import annotations

from PySide6.QtGui import QUndoCommand

from core.project import EditCommand, Project


class QtEditCommand(QUndoCommand):
    """Adapts one `EditCommand` on one `Project` to `QUndoStack`."""

    def __init__(self, project: Project, command: EditCommand):
        super().__init__(command.text)
        self.project, self.command = project, command

    def redo(self) -> None:
        self.command.redo(self.project)

    def undo(self) -> None:
        self.command.undo(self.project)
