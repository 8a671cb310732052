"""The repository stands on its own: no file reads or links the workspace folder that sits beside the development
checkout (a user's clone has no such folder), and every real test file is inside the repository."""
from __future__ import annotations

import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
# Spelled in two pieces so that this file does not match its own search.
FORBIDDEN = ".." + "/shared"
SKIPPED_DIRS = {".git", ".venv", "__pycache__", ".pytest_cache", ".hypothesis", "build", "dist"}


def _project_files():
    """Every file and link below the repository (links to folders included: os.walk lists them as folders)."""
    for folder, dirs, files in os.walk(REPO):
        dirs[:] = [d for d in dirs if d not in SKIPPED_DIRS and not d.endswith(".egg-info")]
        for name in files + [d for d in dirs if (Path(folder) / d).is_symlink()]:
            yield Path(folder) / name


def test_no_file_reads_or_links_the_folder_beside_the_checkout():
    offenders = []
    for path in _project_files():
        if path.is_symlink() and ("/shared" in os.readlink(path) or not path.resolve().is_relative_to(REPO)):
            offenders.append(f"{path.relative_to(REPO)} (link)")
            continue
        if path.is_dir():
            continue
        try:
            text = path.read_bytes()
        except OSError:
            continue
        if FORBIDDEN.encode() in text or (FORBIDDEN + "/").replace("/", "\\").encode() in text:
            offenders.append(str(path.relative_to(REPO)))
    assert not offenders, offenders


def test_real_data_is_in_the_repository_with_its_licences(real_data):
    assert real_data.is_relative_to(REPO) and real_data.is_dir()
    readme = (real_data / "README.md").read_text()
    for folder in sorted(p for p in real_data.iterdir() if p.is_dir()):
        assert f"`{folder.name}/`" in readme, f"tests/data/{folder.name} has no row in tests/data/README.md"
        assert any(f.is_file() for f in folder.iterdir())
