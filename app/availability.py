"""Whether the app can run here: `pip install georig` has no Qt, `georig[gui]` adds PySide6 and pyqtgraph.
Importable without Qt (nothing here imports it)."""
from __future__ import annotations

import importlib.util

GUI_MISSING = "the desktop app needs Qt, which is not installed: pip install 'georig[gui]'"


def qt_available() -> bool:
    """PySide6 and pyqtgraph can be imported (found, not imported: asking costs nothing)."""
    for name in ("PySide6", "pyqtgraph"):
        try:
            if importlib.util.find_spec(name) is None:
                return False
        except (ImportError, ValueError):
            return False
    return True
