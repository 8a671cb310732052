"""A folder of outputs that appears whole or not at all.

`StagedFolder(target)` writes into a hidden sibling `.<target>.georig-staging-<pid>` (same filesystem, so the
final moves are renames). `commit()` moves every staged file into `target` (replacing files of the same name,
keeping the others); leaving the `with` block without a commit (an error, a full disk, a cancel, a signal)
removes the staging folder, so `target` is exactly as it was before the run. Staging folders of runs that were
killed outright (their process is gone) are removed by the next run.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path

from core.errors import GeorigOutputError

STAGING_MARK = ".georig-staging-"


class StagedFolder:
    def __init__(self, target: str | Path):
        self.target = Path(target).absolute()
        self.path = self.target.parent / f".{self.target.name}{STAGING_MARK}{os.getpid()}"
        self.committed = False

    def __enter__(self) -> "StagedFolder":
        self._created = []  # folders above the target this run creates (removed again if it fails)
        missing = self.target.parent
        while not missing.exists() and missing != missing.parent:
            self._created.append(missing)
            missing = missing.parent
        remove_stale_staging(self.target)
        try:
            self.target.parent.mkdir(parents=True, exist_ok=True)
            if self.path.exists():
                shutil.rmtree(self.path)
            self.path.mkdir()
        except OSError as exc:
            raise GeorigOutputError.from_os_error(exc, self.target) from None
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if not self.committed:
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


def remove_stale_staging(target: str | Path) -> int:
    """Remove staging folders beside `target` left by runs whose process no longer exists; returns how many."""
    target = Path(target).absolute()
    removed = 0
    if not target.parent.is_dir():
        return 0
    prefix = f".{target.name}{STAGING_MARK}"
    for entry in target.parent.iterdir():
        if not entry.name.startswith(prefix) or not entry.is_dir():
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
