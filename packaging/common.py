"""What every platform's PyInstaller spec shares: the entry script, hidden imports, data files.

The CLI finds its subcommands with importlib (cli/main.py), and core modules import heavy packages inside
functions, so PyInstaller's static analysis misses them: they are listed here.
"""
from pathlib import Path

from PyInstaller.utils.hooks import collect_data_files, collect_submodules


def analysis_inputs(repo: Path) -> dict:
    hidden = (collect_submodules("cli") + collect_submodules("core") + collect_submodules("app")
              + ["pyexiv2", "scipy.optimize", "scipy.stats", "scipy.interpolate"])  # pyqtgraph: its own hook
    datas = [(str(repo / "resources"), "resources")]
    datas += [(str(p), str(p.parent.relative_to(repo))) for p in (repo / "core").rglob("*.proto")]
    datas += [(str(p), str(p.parent.relative_to(repo))) for p in (repo / "core").rglob("*.npz")]  # geoid grid
    datas += collect_data_files("pyproj")
    datas += collect_data_files("pyexiv2")  # libexiv2 and its binding, which pyexiv2 loads by path
    return {
        "scripts": [str(repo / "packaging" / "georig_entry.py")],
        "pathex": [str(repo)],
        "hiddenimports": hidden,
        "datas": datas,
        # the full PySide6 modules Georig does not use
        "excludes": ["tkinter", "PySide6.QtWebEngineCore", "PySide6.QtQml", "PySide6.QtQuick", "PySide6.Qt3DCore",
                     "matplotlib.backends.backend_tkagg"],
    }
