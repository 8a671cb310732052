"""Settings shared by the whole suite: Qt offscreen, the real data folder (tests/data), no user config touched."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

REPO = Path(__file__).resolve().parents[1]
REAL_DATA = REPO / "tests" / "data"


@pytest.fixture(scope="session")
def real_data() -> Path:
    """`tests/data`: real third-party files kept in the repository, each folder with its origin and licence
    (tests/data/README.md)."""
    return REAL_DATA


@pytest.fixture(autouse=True)
def _isolated_settings(tmp_path_factory, monkeypatch):
    """No test reads or writes the developer's own config (QSettings, recent projects)."""
    home = tmp_path_factory.mktemp("home")
    monkeypatch.setenv("XDG_CONFIG_HOME", str(home / "config"))
    monkeypatch.setenv("GEORIG_CONFIG_DIR", str(home / "georig"))
