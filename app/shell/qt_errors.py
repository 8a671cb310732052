"""Errors as a readable dialog: the core's one-line message for bad input, the traceback only under Details."""
from __future__ import annotations

import sys
import traceback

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


def install_error_hook(context) -> None:
    """A bug in a button's slot (any exception Qt hands to `sys.excepthook`) is a message in the window, with the
    traceback under Details and on stderr, instead of a traceback on a terminal the user may not see while the
    button seems to do nothing. Errors the core raises on purpose never get here: the panels show them."""
    previous = sys.excepthook

    def hook(kind, exc, tb) -> None:
        if not isinstance(exc, Exception):   # KeyboardInterrupt, SystemExit: as Python would
            previous(kind, exc, tb)
            return
        text = "".join(traceback.format_exception(kind, exc, tb))
        print(text, file=sys.stderr, flush=True)
        context.show_error("Something went wrong", exc, text)

    sys.excepthook = hook
