"""GUI start time to first paint: Georig's main window against a bare QMainWindow, measured in the same run.

Each sample is a fresh Python process (imports included, as a user starts the app), timed from just before the
process is spawned to the first Paint event of its main window, on CLOCK_MONOTONIC (shared by the processes).
Runs offscreen unless QT_QPA_PLATFORM says otherwise. The window builds its first panel (calibration) before
it paints; the other panels are built when first shown. Prints the median of N runs of each, and the ratio.

    .venv/bin/python bench/gui_startup.py [--runs 5]
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

CHILD = r"""
import sys, time
from PySide6.QtCore import QEvent, QObject, QTimer
from PySide6.QtWidgets import QApplication, QMainWindow

class FirstPaint(QObject):
    def eventFilter(self, obj, event):
        if event.type() == QEvent.Type.Paint:
            print(f"{time.monotonic():.6f}", flush=True)
            QTimer.singleShot(0, QApplication.instance().quit)
            obj.removeEventFilter(self)
        return False

kind = sys.argv[1]
if kind == "bare":
    app = QApplication(sys.argv[:1])
    window = QMainWindow()
    window.resize(1440, 900)
else:
    from app.main import _application
    app = _application()
    from app.shell.qt_main_window import QtMainWindow
    window = QtMainWindow()
    window.resize(1440, 900)
watcher = FirstPaint()
window.installEventFilter(watcher)
window.show()
app.exec()
"""


def sample(kind: str, env: dict) -> float:
    start = time.monotonic()
    out = subprocess.run([sys.executable, "-c", CHILD, kind], capture_output=True, text=True, env=env, cwd=REPO,
                         timeout=120)
    if out.returncode != 0:
        raise SystemExit(f"{kind} run failed:\n{out.stderr}")
    painted = float(out.stdout.strip().splitlines()[-1])
    return painted - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    env = dict(os.environ)
    env.setdefault("QT_QPA_PLATFORM", "offscreen")
    env["GEORIG_CONFIG_DIR"] = tempfile.mkdtemp(prefix="georig-bench-config-")  # no saved geometry or recents
    sample("bare", env), sample("georig", env)  # warm the file cache once, not counted
    bare, georig = [], []
    for _ in range(args.runs):  # interleaved, so load changes on the machine hit both alike
        bare.append(sample("bare", env))
        georig.append(sample("georig", env))
    b, g = statistics.median(bare), statistics.median(georig)
    print(f"baseline: bare QMainWindow, process start to first paint: {1000 * b:.0f} ms (median of {args.runs})")
    print(f"georig:   main window with its first panel (the others are built when shown), process start to first paint: {1000 * g:.0f} ms "
          f"(median of {args.runs})")
    print(f"ratio georig / bare: {g / b:.2f}x  (platform {env['QT_QPA_PLATFORM']}, python {sys.version.split()[0]})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
