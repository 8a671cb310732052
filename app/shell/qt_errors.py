"""Errors as a readable dialog: the core's one-line message for bad input, the traceback only under Details."""
from __future__ import annotations

from PySide6.QtWidgets import QMessageBox, QWidget

from core.errors import GeorigError, GeorigInputError


def error_text(exc: BaseException) -> str:
    """The one line a user reads: what is wrong with which file, or the unexpected error's type and text."""
    if isinstance(exc, GeorigInputError):
        return exc.one_line()
    if isinstance(exc, GeorigError):
        return str(exc)
    if isinstance(exc, OSError) and exc.filename:
        return f"{exc.filename}: {exc.strerror or exc}"
    return f"Unexpected error ({type(exc).__name__}): {exc}"


def show_error(parent: QWidget | None, title: str, exc: BaseException, details: str = "") -> QMessageBox:
    """Show a non-blocking message box (open(), so tests and the event loop keep running) and return it."""
    box = QMessageBox(QMessageBox.Icon.Warning if isinstance(exc, GeorigError) else QMessageBox.Icon.Critical,
                      title, error_text(exc), QMessageBox.StandardButton.Ok, parent)
    box.setObjectName("georig_error_dialog")
    if details and not isinstance(exc, GeorigInputError):
        box.setDetailedText(details)
    box.open()
    return box
