"""Progress reporting and cancellation shared by the CLI and the app.

A long core function takes `progress: Progress | None`. It calls `progress.start(total, label)`, then
`progress.advance()` per unit of work (which also raises `Cancelled` once the token is set), and
`progress.warn(text)` for problems that do not stop the work. The CLI adapts it to a terminal bar, the app to
queued Qt signals; neither the core nor this module knows about either.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Callable

from core.errors import Cancelled

UpdateCallback = Callable[[int, "int | None", str], None]
WarningCallback = Callable[[str], None]


class CancelToken:
    """Thread-safe flag that a GUI thread sets and a worker polls."""

    def __init__(self) -> None:
        self._event = threading.Event()

    def cancel(self) -> None:
        self._event.set()

    @property
    def cancelled(self) -> bool:
        return self._event.is_set()

    def raise_if_cancelled(self) -> None:
        if self._event.is_set():
            raise Cancelled("cancelled by the user")


@dataclass
class Progress:
    """What a long operation reports to whoever runs it.

    `on_update(done, total, label)` is called on every `start`/`advance`; `on_warning(text)` for every warning.
    Warnings are also collected in `warnings` so that callers can put them in a summary.
    """

    on_update: UpdateCallback | None = None
    on_warning: WarningCallback | None = None
    token: CancelToken = field(default_factory=CancelToken)
    done: int = 0
    total: int | None = None
    label: str = ""
    warnings: list[str] = field(default_factory=list)

    def start(self, total: int | None, label: str = "") -> None:
        self.check()
        self.done, self.total, self.label = 0, total, label
        self._emit()

    def advance(self, n: int = 1) -> None:
        self.done += n
        self._emit()
        self.check()

    def set_label(self, label: str) -> None:
        self.label = label
        self._emit()

    def warn(self, text: str) -> None:
        """Report a problem that does not stop the work; the same text twice is reported once (e.g. the
        leap-second table's validity, which every trajectory file of a command would repeat)."""
        if text in self.warnings:
            return
        self.warnings.append(text)
        if self.on_warning is not None:
            self.on_warning(text)

    def check(self) -> None:
        """Raise `Cancelled` if the user asked to stop."""
        self.token.raise_if_cancelled()

    def _emit(self) -> None:
        if self.on_update is not None:
            self.on_update(self.done, self.total, self.label)


def ensure_progress(progress: Progress | None) -> Progress:
    """The progress object to use inside a core function: the caller's, or a silent one."""
    return progress if progress is not None else Progress()


def check_cancel(progress: Progress | None) -> None:
    """Raise `Cancelled` when `progress` (or None: never) was asked to stop; for loops that may run without one."""
    if progress is not None:
        progress.check()
