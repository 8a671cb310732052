"""User settings kept by Qt: window geometry and the recent-projects list, nothing else (napari's split).

`GEORIG_CONFIG_DIR` moves the settings file (tests point it at a temporary folder), otherwise Qt's per-user
location is used.
"""
from __future__ import annotations

import os
from pathlib import Path

from PySide6.QtCore import QSettings

RECENT_KEY = "recent_projects"
GEOMETRY_KEY = "main_window/geometry"
STATE_KEY = "main_window/state"
MAX_RECENT = 8


def app_settings() -> QSettings:
    folder = os.environ.get("GEORIG_CONFIG_DIR")
    if folder:
        Path(folder).mkdir(parents=True, exist_ok=True)
        return QSettings(str(Path(folder) / "georig.ini"), QSettings.Format.IniFormat)
    return QSettings(QSettings.Format.IniFormat, QSettings.Scope.UserScope, "Georig", "Georig")


def recent_projects(settings: QSettings) -> list[Path]:
    value = settings.value(RECENT_KEY, [])
    if isinstance(value, str):  # QSettings returns a lone string for a one-element list
        value = [value]
    return [Path(v) for v in (value or []) if v]


def add_recent_project(settings: QSettings, path: Path) -> list[Path]:
    path = Path(path).resolve()
    recent = [p for p in recent_projects(settings) if p != path]
    recent.insert(0, path)
    recent = recent[:MAX_RECENT]
    settings.setValue(RECENT_KEY, [str(p) for p in recent])
    settings.sync()
    return recent
