"""Writing files without ever leaving a half-written one, and refusing to clobber the user's folders.

Every output Georig writes goes through `atomic_write_*`: the bytes go to a temporary file in the same folder,
which is then renamed over the target. A crash or a cancel leaves the previous version whole.
"""
from __future__ import annotations

import contextlib
import json
import os
import tempfile
import threading
from pathlib import Path
from typing import Any

import numpy as np

from core.errors import GeorigInputError, GeorigOutputError


TEMPORARY_SUFFIX = ".part"  # `.<name>.<random>.part`: what `remove_temporaries` removes

# Renames held back by `written_together` in this thread: [(temporary, target), ...], or None outside one.
_held = threading.local()


@contextlib.contextmanager
def written_together():
    """Files written in this block (this thread's `atomic_write_*`) appear together at its end, or none of
    them: a command's several outputs (a calibration and its OpenCV/COLMAP copies) are never half-replaced by a
    run that fails on the third one. The final renames need no space."""
    outer = getattr(_held, "renames", None)
    _held.renames = []
    try:
        yield
        renames = _held.renames
    except BaseException:
        for temporary, _target in _held.renames:
            Path(temporary).unlink(missing_ok=True)
        raise
    finally:
        pending, _held.renames = _held.renames, outer
    if outer is not None:  # nested: the outer block decides
        outer.extend(pending)
        return
    for temporary, target in renames:
        try:
            os.replace(temporary, target)
        except OSError as exc:
            raise GeorigOutputError.from_os_error(exc, target) from None


def current_umask() -> int:
    """The process's umask, read without changing it where the system allows (Linux: /proc/self/status)."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)  # elsewhere: set and restore (not atomic, but only another thread could notice)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write `data` to `path` through a temporary file in the same folder and a rename.

    The file gets the mode a plain `open()` would give it (0666 less the user's umask; `mkstemp` alone gives
    0600). An OSError (full disk, read-only filesystem, ...) is a `GeorigOutputError` naming `path`.
    """
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TEMPORARY_SUFFIX, dir=path.parent)
        with os.fdopen(fd, "wb") as handle:
            os.fchmod(handle.fileno(), 0o666 & ~current_umask())
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        held = getattr(_held, "renames", None)
        if held is None:
            os.replace(tmp, path)
        else:
            held.append((tmp, path))
    except OSError as exc:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
        raise GeorigOutputError.from_os_error(exc, path) from None
    except BaseException:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
        raise
    return path


def remove_temporaries(folder: str | Path) -> int:
    """Remove the `.<name>.*.part` files an interrupted earlier run left in `folder`; returns how many."""
    removed = 0
    folder = Path(folder)
    if not folder.is_dir():
        return 0
    for entry in folder.iterdir():
        if entry.name.startswith(".") and entry.name.endswith(TEMPORARY_SUFFIX) and entry.is_file():
            entry.unlink(missing_ok=True)
            removed += 1
    return removed


def atomic_write_text(path: str | Path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def to_json_text(document: Any) -> str:
    """JSON with sorted keys and numpy support, so saves diff cleanly."""
    return json.dumps(document, indent=2, sort_keys=True, default=_json_default, allow_nan=True) + "\n"


def atomic_write_json(path: str | Path, document: Any) -> Path:
    return atomic_write_text(path, to_json_text(document))


def read_text(path: str | Path, what: str = "text") -> str:
    """A UTF-8 text file (a BOM is dropped), or a `GeorigInputError` naming the file and the line of the first
    byte that is not UTF-8 (a Latin-1 or UTF-16 export of a spreadsheet)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise GeorigInputError("file not found", path) from None
    except OSError as exc:
        raise GeorigInputError(f"cannot read: {exc.strerror or exc}", path) from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise GeorigInputError(f"not UTF-8 {what} (byte 0x{data[exc.start]:02x}); save it as UTF-8", path,
                               line=line) from None


class _DuplicateKey(ValueError):
    def __init__(self, key: str):
        super().__init__(key)
        self.key = key


def _refuse_duplicate_keys(pairs: list) -> dict:
    document = {}
    for key, value in pairs:
        if key in document:
            raise _DuplicateKey(key)
        document[key] = value
    return document


def _line_of_second(text: str, key: str) -> int | None:
    needle = json.dumps(key)
    first = text.find(needle)
    second = text.find(needle, first + 1) if first >= 0 else -1
    return text.count("\n", 0, second) + 1 if second >= 0 else None


def read_json(path: str | Path, expected_format: str | None = None, max_version: int | None = None,
              schema=None) -> dict:
    """Read a Georig JSON file; check its `format` and `version` when given, and its keys and values against
    `schema` (a `core.schema.Spec`) when given.

    A file without `format` is accepted (hand-written files); a file of another format, of a newer version than
    this program knows, that is not valid JSON or breaks its schema is a `GeorigInputError` naming the file.
    """
    path = Path(path)
    text = read_text(path, "JSON")
    try:
        document = json.loads(text, object_pairs_hook=_refuse_duplicate_keys)
    except _DuplicateKey as exc:
        raise GeorigInputError(f"the key {exc.key!r} appears twice in one object (which one counts?)", path,
                               line=_line_of_second(text, exc.key)) from None
    except json.JSONDecodeError as exc:
        raise GeorigInputError(f"not valid JSON ({exc.msg})", path, line=exc.lineno) from None
    except RecursionError:
        raise GeorigInputError("not valid JSON (nested too deeply)", path) from None
    if not isinstance(document, dict):
        raise GeorigInputError("expected a JSON object at the top level", path)
    fmt = document.get("format")
    if expected_format is not None and fmt is not None and fmt != expected_format:
        raise GeorigInputError(f"is a {fmt!r} file, expected {expected_format!r}", path)
    version = document.get("version")
    if max_version is not None and version is not None:
        if not isinstance(version, int) or version > max_version:
            raise GeorigInputError(
                f"was written by a newer Georig (version {version}; this one reads up to {max_version})", path)
    if schema is not None:
        from core.schema import validate

        validate(document, schema, path, text)
    return document


def prepare_output_dir(path: str | Path, overwrite: bool, create: bool = True) -> Path:
    """Create the output folder (when `create`), refusing a non-empty one unless `overwrite` is set.

    Nothing is deleted. Temporary `.part` files of an interrupted run do not make a folder "not empty".
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise GeorigInputError("exists and is not a folder", path)
    if path.is_dir() and not overwrite and any(not _is_temporary(p) for p in path.iterdir()):
        raise GeorigInputError("output folder is not empty; use --overwrite to write into it", path)
    if create:
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise GeorigOutputError.from_os_error(exc, path) from None
    return path


def _is_temporary(path: Path) -> bool:
    return path.name.startswith(".") and path.name.endswith(TEMPORARY_SUFFIX)
