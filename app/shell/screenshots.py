"""`--screenshots DIR`: render each panel of the main window to DIR/<panel>.png (works offscreen)."""
from __future__ import annotations

import time
from pathlib import Path

from PySide6.QtCore import QBuffer, QByteArray, QIODevice
from PySide6.QtWidgets import QApplication

from core.fileio import atomic_write_bytes

SCREENSHOT_SIZE = (1366, 768)  # a common laptop screen: what must fit
JOB_TIMEOUT_S = 300.0


def wait_for_jobs(window, timeout_s: float = JOB_TIMEOUT_S) -> None:
    """Process events until the window's job runner is idle (a panel may start a solve when shown)."""
    deadline = time.monotonic() + timeout_s
    jobs = window.context.jobs
    while True:
        QApplication.processEvents()
        if not jobs.busy:
            break
        if time.monotonic() > deadline:
            jobs.cancel()
            break
        jobs.wait(50)
    for _ in range(5):
        QApplication.processEvents()


def png_bytes(image) -> bytes:
    data = QByteArray()
    buffer = QBuffer(data)
    buffer.open(QIODevice.OpenModeFlag.WriteOnly)
    if not image.save(buffer, "PNG"):
        raise OSError("could not encode the screenshot as PNG")
    return bytes(data.data())


def write_screenshots(window, folder: Path) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    window.resize(*SCREENSHOT_SIZE)
    window.show()
    wait_for_jobs(window)
    written = []
    for panel in window.panels:
        window.show_panel(panel.name)
        QApplication.processEvents()
        panel.prepare_screenshot()
        wait_for_jobs(window)
        written.append(atomic_write_bytes(folder / f"{panel.name}.png", png_bytes(window.grab().toImage())))
    return written
