"""The quick demo survey of `core.demo` (640x480, an 8 s drive) for the GUI tests, built once per session, and
a main window opened on a fresh copy of its project for each test.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from app_waits import wait_for_jobs


@pytest.fixture(scope="session")
def small_demo(tmp_path_factory):
    """A `core.demo.DemoDataset` at the QUICK scale: calibration video, drive, nominal rig, GCPs, export, marks."""
    from core.demo import QUICK, ensure_demo_dataset

    return ensure_demo_dataset(tmp_path_factory.mktemp("small_demo"), scale=QUICK)


@pytest.fixture
def demo_project_file(small_demo, tmp_path) -> Path:
    """A fresh project file over the small demo, in this test's folder (its export goes there too)."""
    from app.shell.demo import project_for_dataset

    return project_for_dataset(small_demo, tmp_path, export_fps=2.0).path


@pytest.fixture
def window(qtbot, demo_project_file, monkeypatch):
    """The main window on the small demo project, with every loading job finished."""
    from app.main import _application
    from app.shell.qt_main_window import QtMainWindow

    _application()
    main_window = QtMainWindow()
    # qtbot closes the window before this fixture's teardown: no Save / Discard / Cancel question then
    # (tests/app/test_own_project.py answers the real one)
    monkeypatch.setattr(main_window, "confirm_unsaved", lambda action: True)
    qtbot.addWidget(main_window)
    main_window.resize(1440, 900)
    main_window.show()
    assert main_window.open_project(demo_project_file)
    assert len(main_window.panels) == 5  # build every panel (each is built when first shown)
    wait_for_jobs(qtbot, main_window)
    yield main_window
    main_window.context.jobs.cancel()
    assert main_window.context.jobs.wait(30000), "a job did not stop"
    main_window.context.jobs.shutdown()
