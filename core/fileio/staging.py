"""A folder of outputs that appears whole or not at all.

`StagedFolder(target)` writes into a hidden sibling `.<target>.georig-staging-<pid>` (same filesystem, so the
final moves are renames). `commit()` moves every staged file into `target` (replacing files of the same name,
keeping the others); leaving the `with` block without a commit (an error, a full disk, a cancel, a signal)
removes the staging folder, so `target` is exactly as it was before the run. Staging folders of runs that were
killed outright (their process is gone) are removed by the next run. An existing target whose parent cannot be
written (a card's root folder, a share) is staged inside itself, in a hidden `.georig-staging-<pid>`.

Resumable work (an export's complete clips): with `keep_when_interrupted(path) -> bool`, a run stopped by a
cancel or a signal (`Cancelled`, KeyboardInterrupt) keeps its staging folder when the callable says it holds
work worth keeping (`target` is still as it was); the next run with `resume=True` adopts it (renamed to its
own), any other run removes it.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Callable

from core.errors import Cancelled, GeorigOutputError

STAGING_MARK = ".georig-staging-"


class StagedFolder:
    def __init__(self, target: str | Path, resume: bool = False,
                 keep_when_interrupted: Callable[[Path], bool] | None = None):
        self.target = Path(target).absolute()
        beside = not self.target.is_dir() or os.access(self.target.parent, os.W_OK | os.X_OK)
        self.path = (self.target.parent / f".{self.target.name}{STAGING_MARK}{os.getpid()}" if beside
                     else self.target / f"{STAGING_MARK}{os.getpid()}")
        self.committed = False
        self.resume = resume
        self.keep_when_interrupted = keep_when_interrupted

    def __enter__(self) -> "StagedFolder":
        self._created = []  # folders above the target this run creates (removed again if it fails)
        missing = self.target.parent
        while not missing.exists() and missing != missing.parent:
            self._created.append(missing)
            missing = missing.parent
        try:
            self.target.parent.mkdir(parents=True, exist_ok=True)
            if self.resume and not self.path.exists():
                earlier = find_staging(self.target)
                if earlier:
                    os.replace(earlier[0], self.path)  # the interrupted run's work, continued under this pid
            remove_stale_staging(self.target, keep=self.path if self.resume else None)
            self.path.mkdir(exist_ok=True)
        except OSError as exc:
            raise GeorigOutputError.from_os_error(exc, self.target) from None
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self.committed:
            return
        interrupted = exc_type is not None and issubclass(exc_type, (Cancelled, KeyboardInterrupt))
        if interrupted and self.keep_when_interrupted is not None and self.keep_when_interrupted(self.path):
            return
        shutil.rmtree(self.path, ignore_errors=True)
        for folder in self._created:  # innermost first; only while empty
            try:
                folder.rmdir()
            except OSError:
                break

    def bytes_written(self) -> int:
        """Bytes in the staging folder so far (what a failed run had written)."""
        total = 0
        for root, _dirs, files in os.walk(self.path):
            for name in files:
                try:
                    total += os.lstat(os.path.join(root, name)).st_size
                except OSError:
                    pass
        return total

    def commit(self) -> None:
        """Move the staged files into the target folder (renames only: no space needed, nothing half-moved)."""
        try:
            if not self.target.exists():
                os.replace(self.path, self.target)
            else:
                for root, _dirs, files in os.walk(self.path):
                    relative = Path(root).relative_to(self.path)
                    (self.target / relative).mkdir(parents=True, exist_ok=True)
                    for name in files:
                        os.replace(Path(root) / name, self.target / relative / name)
                shutil.rmtree(self.path, ignore_errors=True)
        except OSError as exc:
            raise GeorigOutputError.from_os_error(exc, self.target) from None
        self.committed = True


def _staging_places(target: Path) -> list[tuple[Path, str]]:
    """Where staging folders of `target` can be: (folder, name prefix) beside it, and inside it (a target whose
    parent cannot be written)."""
    return [(folder, prefix) for folder, prefix in ((target.parent, f".{target.name}{STAGING_MARK}"),
                                                    (target, STAGING_MARK)) if folder.is_dir()]


def find_staging(target: str | Path) -> list[Path]:
    """Staging folders of `target` whose process is gone (or is this one), newest first."""
    target = Path(target).absolute()
    found = []
    for folder, prefix in _staging_places(target):
        for entry in folder.iterdir():
            pid = entry.name[len(prefix):] if entry.name.startswith(prefix) else ""
            if pid.isdigit() and entry.is_dir() and (int(pid) == os.getpid() or not _process_alive(int(pid))):
                found.append(entry)
    return sorted(found, key=lambda p: p.stat().st_mtime, reverse=True)


def remove_stale_staging(target: str | Path, keep: Path | None = None) -> int:
    """Remove staging folders of `target` (beside it or inside it) left by runs whose process no longer exists
    (and this process's own, unless it is `keep`); returns how many."""
    target = Path(target).absolute()
    removed = 0
    for folder, prefix in _staging_places(target):
        for entry in list(folder.iterdir()):
            if not entry.name.startswith(prefix) or not entry.is_dir() or entry == keep:
                continue
            pid = entry.name[len(prefix):]
            if pid.isdigit() and int(pid) != os.getpid() and _process_alive(int(pid)):
                continue
            shutil.rmtree(entry, ignore_errors=True)
            removed += 1
    return removed


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
