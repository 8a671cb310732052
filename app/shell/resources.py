"""Where the app's resources (icon, .desktop file) are: `resources/` beside the package, or in a frozen build."""
from __future__ import annotations

import sys
from pathlib import Path


def resources_dir() -> Path:
    frozen = getattr(sys, "_MEIPASS", None)  # PyInstaller one-folder build
    if frozen:
        return Path(frozen) / "resources"
    return Path(__file__).resolve().parents[2] / "resources"


def icon_path() -> Path:
    """The application icon: the PNG if it was rendered, else the SVG."""
    png = resources_dir() / "georig.png"
    return png if png.exists() else resources_dir() / "georig.svg"
