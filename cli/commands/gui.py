"""`georig gui [PROJECT] [--demo] [--screenshots DIR]`: the desktop app."""
from __future__ import annotations


def register(subparsers) -> None:
    parser = subparsers.add_parser("gui", help="open the desktop app")
    parser.add_argument("project", nargs="?", help="a *.georig.json project to open")
    parser.add_argument("--demo", action="store_true", help="open the demo project (built on the fly)")
    parser.add_argument("--screenshots", metavar="DIR",
                        help="render every panel to DIR/<panel>.png and exit (works offscreen)")
    parser.set_defaults(run=run, outputs={"screenshots": ("folder", ())},  # <panel>.png only
                        default_signals=True)  # Qt's event loop: SIGTERM ends the app as before


GUI_MISSING = "the desktop app needs Qt, which is not installed: pip install 'georig[gui]'"


def run(args) -> int:
    import sys

    if not (_installed("PySide6") and _installed("pyqtgraph")):
        print(f"georig: error: {GUI_MISSING}", file=sys.stderr)
        return 2
    from app.main import run_gui  # Qt is imported only here

    return run_gui(project=args.project, demo=args.demo, screenshots=args.screenshots)


def _installed(name: str) -> bool:
    import importlib.util

    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):
        return False
