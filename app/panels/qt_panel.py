"""The base of the four workflow panels: each gets the shared context and redraws from the project."""
from __future__ import annotations

from PySide6.QtWidgets import QWidget

from app.shell.qt_context import QtAppContext


class QtPanel(QWidget):
    """A workflow step. `name` is the screenshot file name, `title` what the sidebar shows."""

    name = "panel"
    title = "Panel"

    def __init__(self, context: QtAppContext, parent: QWidget | None = None):
        super().__init__(parent)
        self.context = context
        context.project_replaced.connect(self.on_project_replaced)
        context.changed.connect(self.on_project_changed)

    @property
    def project(self):
        return self.context.project

    def on_project_replaced(self) -> None:
        """Another project was opened: reload everything shown."""

    def on_project_changed(self, topic: str) -> None:
        """Part of the project changed (`topic`, see core/project/model.py)."""

    def prepare_screenshot(self) -> None:
        """Bring the panel to a state worth showing (called by --screenshots after the project is open)."""
