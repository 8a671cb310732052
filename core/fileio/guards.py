"""The rule for a command's outputs, checked before any work: an output never replaces an input, and an output
that cannot be written is refused at once (not after an hour of calibration).

`check_outputs(inputs, outputs)` is called by the CLI for every command (cli/main.py collects the paths) and by
the app before it starts a job. Each problem is a `GeorigOutputError` (one line naming the path, exit 2).
"""
from __future__ import annotations

import errno
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

from core.errors import GeorigOutputError

FILE = "file"
FOLDER = "folder"


@dataclass(frozen=True)
class Output:
    """A path a command will write: a file, or a folder it writes files into. `label` names the option.

    A folder with `writes` (the names of the files it receives, e.g. a report) may hold inputs of other names;
    a folder without (an export: names made from the data) must not hold any input.
    """

    path: Path
    kind: str = FILE
    label: str = "output"
    writes: tuple[str, ...] | None = None


def check_outputs(inputs: Iterable[str | Path], outputs: Iterable[Output]) -> None:
    """Refuse (GeorigOutputError) any output that is an input, that holds an input, or that cannot be written."""
    inputs = [Path(p) for p in inputs if p is not None and str(p) != ""]
    outputs = list(outputs)
    for number, output in enumerate(outputs):
        check_name_lengths(output.path)
        _check_not_an_input(output, inputs)
        for other in outputs[:number]:
            if _same_path(output.path, other.path):
                raise GeorigOutputError(f"given as both {other.label} and {output.label}: two outputs cannot "
                                        "share one path", output.path)
        check_writable(output.path, output.kind)


def _same_path(a: Path, b: Path) -> bool:
    """Same file after resolving links, or the same inode (hard links)."""
    try:
        if a.exists() and b.exists() and os.path.samefile(a, b):
            return True
    except OSError:
        pass
    return _resolved(a) == _resolved(b)


def _resolved(path: Path) -> Path:
    try:
        return path.resolve()
    except (OSError, RuntimeError):
        return path.absolute()


def _check_not_an_input(output: Output, inputs: list[Path]) -> None:
    for given in inputs:
        if _same_path(output.path, given):
            raise GeorigOutputError(f"{output.label} names an input of this command ({given}); writing it would "
                                    "replace the input: choose another path", output.path)
        if output.kind == FOLDER and output.writes is not None:
            for name in output.writes:
                if _same_path(output.path / name, given):
                    raise GeorigOutputError(f"{output.label} would replace an input of this command ({given}) by "
                                            f"its {name}: choose another folder", output.path)
        elif output.kind == FOLDER and given.exists() and output.path.exists():
            folder = _resolved(output.path)
            if folder in _resolved(given).parents:
                raise GeorigOutputError(f"{output.label} holds an input of this command ({given}): write the "
                                        "output to a folder of its own", output.path)


def _nearest_existing(path: Path) -> Path:
    probe = _resolved(path) if not path.is_absolute() else path
    while not probe.exists() and probe != probe.parent:
        if probe.is_symlink():  # a dangling link: the folder it names does not exist
            break
        probe = probe.parent
    return probe


def check_writable(path: str | Path, kind: str = FILE) -> None:
    """Refuse a path that cannot be written: a file where a folder is needed on the way, a folder where a file
    is expected (or the reverse), a name longer than the filesystem allows, a read-only or forbidden folder."""
    path = Path(path).absolute()
    check_name_lengths(path)
    if path.exists():
        if kind == FILE and path.is_dir():
            raise GeorigOutputError("is a folder, expected a file name", path)
        if kind == FOLDER and not path.is_dir():
            raise GeorigOutputError("exists and is not a folder", path)
    ancestor = _nearest_existing(path.parent if kind == FILE or path.exists() else path)
    if ancestor.exists() and not ancestor.is_dir():
        raise GeorigOutputError(f"cannot be created: {ancestor} is a file, not a folder", path)
    target = path if path.exists() and kind == FOLDER else ancestor
    if not os.access(target, os.W_OK | os.X_OK):
        raise GeorigOutputError(f"cannot write in {target}: {_why_not_writable(target)}", path)


def check_name_lengths(path: str | Path) -> None:
    """Refuse a path with a name longer than its filesystem allows (ENAMETOOLONG), before anything touches it."""
    path = Path(path).absolute()
    probe = path.parent
    while True:
        try:
            if probe.exists() or probe == probe.parent:
                break
        except OSError:
            pass
        probe = probe.parent
    try:
        name_max = os.pathconf(probe, "PC_NAME_MAX")
    except (OSError, ValueError):
        name_max = 255
    for part in path.parts:
        if len(os.fsencode(part)) > name_max:
            raise GeorigOutputError(f"a name in this path is {len(os.fsencode(part))} bytes long; the "
                                    f"filesystem allows {name_max}", path)


def _why_not_writable(folder: Path) -> str:
    try:
        if os.statvfs(folder).f_flag & os.ST_RDONLY:
            return os.strerror(errno.EROFS)
    except OSError:
        pass
    return os.strerror(errno.EACCES)
