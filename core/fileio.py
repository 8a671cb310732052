"""Writing files without ever leaving a half-written one, and refusing to clobber the user's folders.

Every output Georig writes goes through `atomic_write_*`: the bytes go to a temporary file in the same folder,
which is then renamed over the target. A crash or a cancel leaves the previous version whole.
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from core.errors import GeorigInputError


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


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


def read_json(path: str | Path, expected_format: str | None = None, max_version: int | None = None) -> dict:
    """Read a Georig JSON file; check its `format` and `version` when given.

    A file without `format` is accepted (hand-written files); a file of another format, of a newer version than
    this program knows, or that is not valid JSON is a `GeorigInputError` naming the file.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise GeorigInputError("file not found", path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise GeorigInputError(f"cannot read: {exc}", path) from None
    try:
        document = json.loads(text)
    except json.JSONDecodeError as exc:
        raise GeorigInputError(f"not valid JSON ({exc.msg})", path, line=exc.lineno) from None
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
    return document


def prepare_output_dir(path: str | Path, overwrite: bool) -> Path:
    """Create the output folder, refusing a non-empty one unless `overwrite` is set. Nothing is deleted."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise GeorigInputError("exists and is not a folder", path)
    if path.is_dir() and any(path.iterdir()) and not overwrite:
        raise GeorigInputError("output folder is not empty; use --overwrite to write into it", path)
    path.mkdir(parents=True, exist_ok=True)
    return path
