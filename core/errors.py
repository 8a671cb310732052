"""The project's own error types.

Every problem with the user's input is a `GeorigInputError`: one line that names the file (and the line or frame
where it helps) and what is wrong. The CLI prints it and exits with status 2; the app shows it in a dialog.
"""
from __future__ import annotations

from pathlib import Path


class GeorigError(Exception):
    """Base class of every error Georig raises on purpose."""


class GeorigInputError(GeorigError):
    """Bad input: a file that cannot be read, a value out of range, data that cannot support the computation.

    `path` names the file, `line` (1-based) or `frame` where it helps; `str(error)` is the one-line message.
    """

    def __init__(self, message: str, path: str | Path | None = None, line: int | None = None,
                 frame: int | None = None):
        self.message = message
        self.path = Path(path) if path is not None else None
        self.line = line
        self.frame = frame
        super().__init__(self.one_line())

    def one_line(self) -> str:
        where = ""
        if self.path is not None:
            where = str(self.path)
            if self.line is not None:
                where += f":{self.line}"
            if self.frame is not None:
                where += f" (frame {self.frame})"
            where += ": "
        return (where + self.message).replace("\n", " ")


class Cancelled(GeorigError):
    """The user cancelled a long operation. Not a failure: nothing is reported as an error."""


class GeorigOutputError(GeorigInputError):
    """An output that cannot be written (full disk, read-only filesystem, a name too long, a folder that is a
    file, ...): the same one line and exit status as bad input. `errno` keeps the system's code (ENOSPC...)."""

    def __init__(self, message: str, path: str | Path | None = None, errno: int | None = None):
        self.errno = errno
        super().__init__(message, path)

    @classmethod
    def from_os_error(cls, exc: OSError, path: str | Path) -> "GeorigOutputError":
        return cls(f"cannot write: {describe_os_error(exc)}", path, errno=exc.errno)


def describe_os_error(exc: OSError) -> str:
    """The system's words for an OSError ('No space left on device'), without the file name it may carry."""
    return exc.strerror or str(exc) or type(exc).__name__
