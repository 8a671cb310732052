"""Start the desktop app: `georig gui [PROJECT] [--demo] [--screenshots DIR]` and the `georig-gui` script."""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path


def _choose_platform(screenshots: bool) -> None:
    """Without a screen (no DISPLAY / WAYLAND_DISPLAY) and no QT_QPA_PLATFORM set, render offscreen: screenshots
    need no screen, and the app itself then runs invisibly, which is said on stderr instead of Qt's plugin
    failure."""
    if os.environ.get("QT_QPA_PLATFORM") or os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return
    os.environ["QT_QPA_PLATFORM"] = "offscreen"
    if not screenshots:
        print("georig: warning: no screen (DISPLAY is not set): the app runs offscreen, invisibly; run it on a "
              "desktop or under Xvfb (xvfb-run georig gui), or render the panels with --screenshots DIR",
              file=sys.stderr)


def _application():
    from PySide6.QtWidgets import QApplication

    app = QApplication.instance()
    if app is None:
        app = QApplication(sys.argv[:1])
    app.setApplicationName("Georig")
    app.setOrganizationName("Georig")
    app.setStyle("Fusion")
    import pyqtgraph
    from pyqtgraph.util.garbage_collector import GarbageCollector

    # Python's cyclic garbage collector runs in whichever thread happens to allocate; when a job thread collects
    # a cycle holding Qt wrappers while the GUI thread is inside Qt, the two deadlock (seen in the test suite: the
    # GUI thread in QTableView.setModel, a job thread in json.loads). pyqtgraph's collector turns automatic
    # collection off and collects on a GUI-thread timer instead.
    if getattr(app, "georig_garbage_collector", None) is None:
        app.georig_garbage_collector = GarbageCollector(interval=0.5)

    pyqtgraph.setConfigOptions(antialias=True, background="w", foreground="k")
    return app


def run_gui(project: str | Path | None = None, demo: bool = False, screenshots: str | Path | None = None) -> int:
    """Open the main window (on `project`, or on the demo project); with `screenshots`, render every panel to
    `screenshots/<panel>.png` and return instead of running the event loop. Returns the exit status."""
    _choose_platform(screenshots is not None)
    app = _application()
    from app.shell.qt_main_window import QtMainWindow
    from core.project import load_project

    window = QtMainWindow()
    if screenshots is not None:
        from app.shell.screenshots import write_screenshots

        if demo:
            from app.shell.demo import build_demo_project
            from cli.terminal import terminal_progress

            with terminal_progress() as progress:
                window.context.set_project(build_demo_project(progress=progress))
        elif project is not None:
            window.context.set_project(load_project(project))  # a bad file: GeorigInputError, exit status 2
        written = write_screenshots(window, Path(screenshots))
        print(f"wrote {len(written)} screenshots to {screenshots}", flush=True)
        window.close()
        return 0
    from app.shell.qt_errors import install_error_hook

    install_error_hook(window.context)
    window.show()
    if project is not None:
        window.open_project(Path(project))
    elif demo:
        window.open_demo()
    return app.exec()


def main(argv: list[str] | None = None) -> int:
    """The `georig-gui` entry point (same options as `georig gui`)."""
    parser = argparse.ArgumentParser(prog="georig-gui", description="Georig desktop app")
    parser.add_argument("project", nargs="?")
    parser.add_argument("--demo", action="store_true")
    parser.add_argument("--screenshots", metavar="DIR")
    args = parser.parse_args(argv)
    from app.availability import GUI_MISSING, qt_available
    from core.errors import GeorigInputError

    if not qt_available():
        print(f"georig-gui: error: {GUI_MISSING}", file=sys.stderr)
        return 2
    try:
        return run_gui(project=args.project, demo=args.demo, screenshots=args.screenshots)
    except GeorigInputError as exc:
        print(f"georig-gui: error: {exc.one_line()}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
